//! `cosmetic sheet`: one face in many styles, a labelled grid (DESIGN.md "Styles").

use super::transfer::{provenance, IoArgs, LookArgs};
use crate::error::Result;
use crate::image::AttrValue;
use crate::io::{self, Format};
use crate::mesh::FaceMesh;
use crate::pipeline::Face;
use crate::sheet::{contact_sheet, label_of, SheetOptions};
use crate::style::Style;
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct SheetArgs {
    /// B: the face to show in every style.
    #[arg(long)]
    pub target: PathBuf,
    /// Landmarks of B (default: detected).
    #[arg(long)]
    pub target_landmarks: Option<PathBuf>,
    /// A style to show (repeat: one tile each, labelled with the file name).
    #[arg(long = "style", required = true)]
    pub styles: Vec<PathBuf>,
    /// The sheet (PNG for clients: sRGB; EXR/TIFF also work).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Side of each square tile, pixels.
    #[arg(long, default_value_t = 256)]
    pub cell: usize,
    /// Tiles per row (default: about square).
    #[arg(long)]
    pub columns: Option<usize>,
    /// Leave out the first tile (B without make-up).
    #[arg(long)]
    pub no_original: bool,
    #[command(flatten)]
    pub look: LookArgs,
    #[command(flatten)]
    pub io: IoArgs,
}

pub fn run(args: &SheetArgs) -> Result<()> {
    let params = args.look.params()?;
    let mut inputs: Vec<&Path> = vec![&args.target];
    inputs.extend(args.target_landmarks.as_deref());
    inputs.extend(args.styles.iter().map(PathBuf::as_path));
    io::check_not_input(&args.output, &inputs)?;
    Format::from_path(&args.output)?;
    let b = args.io.read(&args.target, "target image (B)")?;
    let lb = super::landmarks::resolve(&args.io, args.target_landmarks.as_deref(), &b, &args.target)?;
    FaceMesh::new(&lb, args.target_landmarks.as_deref().unwrap_or(&args.target))?;
    let mut styles = Vec::new();
    for p in &args.styles {
        super::check_exists(p, "style file")?;
        styles.push((label_of(p), Style::read(p)?));
    }
    let refs: Vec<(String, &Style)> = styles.iter().map(|(l, s)| (l.clone(), s)).collect();
    let options =
        SheetOptions { cell: args.cell, columns: args.columns, include_original: !args.no_original };
    let sheet = contact_sheet(&Face { image: b, landmarks: lb }, &refs, &params, &options)?;
    let mut prov = provenance(&params, &[("target", &args.target)]);
    let names: Vec<String> = args.styles.iter().map(|p| p.display().to_string()).collect();
    prov.push(("cosmetic/styles".to_string(), AttrValue::TextList(names)));
    args.io.write(&args.output, &sheet, &inputs, prov)
}
