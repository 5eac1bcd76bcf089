//! The `cosmetic` command-line interface: argument parsing (clap), loading inputs with
//! file-naming errors, and one exit code per error category.

mod batch;
mod compare;
mod inspect;
mod interrupt;
mod landmarks;
mod sheet;
mod style;
mod transfer;
mod verify;
mod version;

use crate::colour::ColourSpace;
use crate::error::{Error, Result};
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::ffi::OsString;

/// Example-based cosmetic transfer in scene-linear light.
#[derive(Parser, Debug)]
#[command(name = "cosmetic", version, about, long_about = None)]
pub struct Cli {
    /// Print where the time went (wall time per stage: read, masks, pre-processing,
    /// warp, map, solve, write) to standard error at the end.
    #[arg(long, global = true)]
    pub timings: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Transfer the make-up of a before/after pair (A, A*) onto a target face B.
    Transfer(Box<transfer::TransferArgs>),
    /// Write what a transfer computed into a folder (same inputs as `transfer`): the
    /// cosmetic map, masks, highlights, mattes, de-haired images, melanin/hemoglobin,
    /// as EXR data with PNG previews.
    Inspect(Box<inspect::InspectArgs>),
    /// CIEDE2000 statistics of an image against a reference over the face.
    Compare(compare::CompareArgs),
    /// Styles: extract a before/after pair into canonical space, apply styles (mix and
    /// match per region) to a face.
    Style(style::StyleArgs),
    /// One look over an image sequence (####/%04d patterns, frame ranges, chunks).
    Batch(Box<batch::BatchArgs>),
    /// A contact sheet: one face in many styles, a labelled grid (sRGB PNG).
    Sheet(Box<sheet::SheetArgs>),
    /// Detect faces and their 68 landmarks (MediaPipe models; scripts/fetch-models.sh).
    Landmarks(Box<landmarks::LandmarksArgs>),
}

/// Runs the CLI on `args` and returns the process exit code.
pub fn run<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let parsed = Cli::command()
        .version(version::text())
        .try_get_matches_from(args)
        .and_then(|m| Cli::from_arg_matches(&m));
    let cli = match parsed {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    crate::timings::enable(cli.timings);
    let start = std::time::Instant::now();
    let result = match cli.command {
        Command::Transfer(a) => transfer::run(&a),
        Command::Inspect(a) => inspect::run(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Style(a) => style::run(&a),
        Command::Batch(a) => batch::run(&a),
        Command::Sheet(a) => sheet::run(&a),
        Command::Landmarks(a) => landmarks::run(&a),
    };
    if cli.timings {
        eprint!("{}", crate::timings::report(&crate::timings::take(), start.elapsed()));
    }
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("cosmetic: error: {e}");
            e.exit_code()
        }
    }
}

/// Parses a colour-space flag value.
pub(crate) fn parse_space(s: &str) -> std::result::Result<ColourSpace, String> {
    ColourSpace::from_name(s).map_err(|e| e.to_string())
}

/// A finite float for flag values.
pub(crate) fn parse_finite(s: &str) -> std::result::Result<f32, String> {
    let v: f32 = s.trim().parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("'{s}' is not a finite number"))
    }
}

/// Parses a 0/1-based landmark origin.
pub(crate) fn parse_origin(s: &str) -> std::result::Result<crate::landmarks::Origin, String> {
    match s {
        "0" => Ok(crate::landmarks::Origin::ZeroBased),
        "1" => Ok(crate::landmarks::Origin::OneBased),
        _ => {
            Err(format!("landmark origin must be 0 (pixel centres, default) or 1 (classic iBUG), not '{s}'"))
        }
    }
}

pub(crate) fn check_exists(path: &std::path::Path, what: &str) -> Result<()> {
    if !path.exists() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, format!("{what} not found (check the path)")),
        ));
    }
    Ok(())
}
