//! `cosmetic style extract` (A, A* → `*.style.exr`) and `cosmetic style apply`
//! (styles → B*), with mix and match per region (paper §4) from flags or a TOML preset.

use super::parse_space;
use super::transfer::{provenance, InterpArg, IoArgs, LookArgs};
use crate::colour::ColourSpace;
use crate::error::{Error, Result};
use crate::image::AttrValue;
use crate::io;
use crate::masks::Region;
use crate::mesh::FaceMesh;
use crate::pipeline::{Face, Params};
use crate::preset::Preset;
use crate::style::{apply_mixed_boxed, ExtractOptions, RegionStyles, Style, DEFAULT_RESOLUTION};
use crate::transfer::MapParams;
use crate::warp::Interpolation;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct StyleArgs {
    #[command(subcommand)]
    pub command: StyleCommand,
}

#[derive(Subcommand, Debug)]
pub enum StyleCommand {
    /// Reduce a before/after pair to a style in canonical space (one multi-layer EXR).
    Extract(Box<ExtractArgs>),
    /// Put one or several styles (per region) on a target face.
    Apply(Box<ApplyArgs>),
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct ExtractArgs {
    /// A: the example face before make-up.
    #[arg(long)]
    pub before: PathBuf,
    /// A*: the same face after make-up.
    #[arg(long)]
    pub after: PathBuf,
    /// Landmarks of A (iBUG .pts or JSON, 68 points).
    #[arg(long)]
    pub before_landmarks: PathBuf,
    /// Landmarks of A* (default: A's).
    #[arg(long)]
    pub after_landmarks: Option<PathBuf>,
    /// The style file to write (by convention NAME.style.exr).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Side of the square canonical frame, pixels.
    #[arg(long, default_value_t = DEFAULT_RESOLUTION)]
    pub resolution: usize,
    /// Linear space the style's pixels are stored in.
    #[arg(long, value_parser = parse_space, default_value = "lin_rec709")]
    pub working_space: ColourSpace,
    /// Resampling of A and A* into canonical space.
    #[arg(long, value_enum, default_value = "bicubic")]
    pub interpolation: InterpArg,
    /// Input flags (--input-space, --landmark-origin, --fix-nonfinite, --max-pixels);
    /// output flags do not apply to style files (always 32-bit float, ZIP).
    #[command(flatten)]
    pub io: IoArgs,
}

/// Which styles go where: one for every region, per-region overrides, or a preset.
#[derive(Args, Debug, Clone, Default)]
pub struct StyleSelect {
    /// The style of every region (a .style.exr from `cosmetic style extract`).
    #[arg(long)]
    pub style: Option<PathBuf>,
    /// Style of the skin (foundation, blush) — mix and match.
    #[arg(long)]
    pub skin_style: Option<PathBuf>,
    /// Style of the eyes (shadow, liner).
    #[arg(long)]
    pub eyes_style: Option<PathBuf>,
    /// Style of the lips.
    #[arg(long)]
    pub lips_style: Option<PathBuf>,
    /// TOML preset naming styles and amount/texture/cover per region (README "Presets");
    /// command-line flags win over it.
    #[arg(long)]
    pub preset: Option<PathBuf>,
}

/// Styles loaded for each region, and the parameters.
pub struct Resolved {
    pub styles: Vec<Style>,
    pub paths: Vec<PathBuf>,
    /// Index into `styles` of skin, eyes, lips.
    pub index: [usize; 3],
    pub params: Params,
    pub preset: Option<PathBuf>,
}

impl Resolved {
    pub fn region_styles(&self) -> RegionStyles<'_> {
        RegionStyles {
            skin: &self.styles[self.index[0]],
            eyes: &self.styles[self.index[1]],
            lips: &self.styles[self.index[2]],
        }
    }

    /// Every file read (styles, preset), to refuse them as outputs.
    pub fn inputs(&self) -> Vec<&Path> {
        self.paths.iter().map(PathBuf::as_path).chain(self.preset.as_deref()).collect()
    }

    /// Provenance: the style of each region and the preset.
    pub fn provenance(&self) -> Vec<(String, AttrValue)> {
        let mut v = Vec::new();
        for (k, region) in Region::ALL.iter().enumerate() {
            let p = &self.paths[self.index[k]];
            v.push((
                format!("cosmetic/style/{}", region.name()),
                AttrValue::Text(super::transfer::provenance_path(p)),
            ));
        }
        if let Some(p) = &self.preset {
            v.push(("cosmetic/preset".to_string(), AttrValue::Text(super::transfer::provenance_path(p))));
        }
        v
    }
}

impl StyleSelect {
    /// Whether any style or preset was named.
    pub fn any(&self) -> bool {
        self.style.is_some()
            || self.skin_style.is_some()
            || self.eyes_style.is_some()
            || self.lips_style.is_some()
            || self.preset.is_some()
    }

    /// Reads the preset and styles; a command-line flag wins over the preset (region
    /// flag, then `--style`, then the preset's region, then its top-level style).
    pub fn resolve(&self, look: &LookArgs) -> Result<Resolved> {
        let preset = match &self.preset {
            Some(p) => {
                super::check_exists(p, "preset file")?;
                Some(Preset::read(p)?)
            }
            None => None,
        };
        let params = params_with_preset(look, preset.as_ref())?;
        let cli = [&self.skin_style, &self.eyes_style, &self.lips_style];
        let mut paths: Vec<PathBuf> = Vec::new();
        let mut styles: Vec<Style> = Vec::new();
        let mut index = [0usize; 3];
        for (k, region) in Region::ALL.iter().enumerate() {
            let from_flags = cli[k].clone().or_else(|| self.style.clone());
            let from_preset = from_flags.is_none();
            let path = from_flags
                .or_else(|| preset.as_ref().and_then(|p| p.style_for(*region)).map(Path::to_path_buf))
                .ok_or_else(|| {
                    Error::parameter(format!(
                        "no style for the {} region: give --style FILE (or --{}-style, or a --preset naming one)",
                        region.name(),
                        region.name()
                    ))
                })?;
            // One load per file (same file ⇒ same style ⇒ the single-style path, exactly).
            let key = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
            let found =
                paths.iter().position(|p| std::fs::canonicalize(p).unwrap_or_else(|_| p.clone()) == key);
            index[k] = match found {
                Some(i) => i,
                None => {
                    match (&self.preset, from_preset) {
                        (Some(p), true) => super::check_exists(
                            &path,
                            &format!(
                                "style file named by preset {} for the {} region",
                                p.display(),
                                region.name()
                            ),
                        )?,
                        _ => super::check_exists(&path, "style file")?,
                    }
                    styles.push(Style::read(&path)?);
                    paths.push(path);
                    styles.len() - 1
                }
            };
        }
        Ok(Resolved { styles, paths, index, params, preset: self.preset.clone() })
    }
}

/// Look flags over preset values: a flag (region or global) wins; then the preset's
/// region value, then its top-level value, then the built-in default.
pub fn params_with_preset(look: &LookArgs, preset: Option<&Preset>) -> Result<Params> {
    let Some(p) = preset else { return look.params() };
    let mut la = look.clone();
    let fill =
        |region: &mut Option<f32>, global: Option<f32>, from_region: Option<f32>, from_all: Option<f32>| {
            if region.is_none() && global.is_none() {
                *region = from_region.or(from_all);
            }
        };
    let (amount, texture, cover) = (look.amount, look.texture, look.cover);
    fill(&mut la.skin_amount, amount, p.skin.amount, p.all.amount);
    fill(&mut la.skin_texture, texture, p.skin.texture, p.all.texture);
    fill(&mut la.skin_cover, cover, p.skin.cover, p.all.cover);
    fill(&mut la.eyes_amount, amount, p.eyes.amount, p.all.amount);
    fill(&mut la.eyes_texture, texture, p.eyes.texture, p.all.texture);
    fill(&mut la.eyes_cover, cover, p.eyes.cover, p.all.cover);
    fill(&mut la.lips_amount, amount, p.lips.amount, p.all.amount);
    fill(&mut la.lips_texture, texture, p.lips.texture, p.all.texture);
    fill(&mut la.lips_cover, cover, p.lips.cover, p.all.cover);
    la.params()
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct ApplyArgs {
    #[command(flatten)]
    pub styles: StyleSelect,
    /// B: the face to put the make-up on.
    #[arg(long)]
    pub target: PathBuf,
    /// Landmarks of B (default: detected).
    #[arg(long)]
    pub target_landmarks: Option<PathBuf>,
    /// Output image (.exr, .png, .tif, .jpg).
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub look: LookArgs,
    #[command(flatten)]
    pub io: IoArgs,
}

pub fn run(args: &StyleArgs) -> Result<()> {
    match &args.command {
        StyleCommand::Extract(a) => extract(a),
        StyleCommand::Apply(a) => apply(a),
    }
}

fn extract(args: &ExtractArgs) -> Result<()> {
    let after_lm = args.after_landmarks.clone().unwrap_or_else(|| args.before_landmarks.clone());
    let inputs: Vec<&Path> = vec![&args.before, &args.after, &args.before_landmarks, &after_lm];
    io::check_output(&args.output, &inputs)?;
    let is_exr = args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if !is_exr {
        return Err(Error::parameter(format!(
            "{}: a style is a multi-layer EXR: name it NAME.style.exr",
            args.output.display()
        )));
    }
    // DESIGN.md "Styles": the map and the examples are kept at full precision.
    let io = &args.io;
    if io.half || io.output_space.is_some() || io.compression != io::ExrCompression::Zip || io.depth != 16 {
        return Err(Error::parameter(
            "a style is always written as 32-bit float, ZIP, in its working space (--working-space): \
             --half, --compression, --depth and --output-space do not apply to style extract",
        ));
    }
    let a = args.io.read(&args.before, "before image (A)")?;
    let a_star = args.io.read(&args.after, "after image (A*)")?;
    let la = args.io.read_landmarks(&args.before_landmarks, &a)?;
    let las = args.io.read_landmarks(&after_lm, &a_star)?;
    FaceMesh::new(&la, &args.before_landmarks)?;
    FaceMesh::new(&las, &after_lm)?;
    let options = ExtractOptions {
        resolution: args.resolution,
        working_space: args.working_space,
        interpolation: match args.interpolation {
            InterpArg::Bilinear => Interpolation::Bilinear,
            InterpArg::Bicubic => Interpolation::Bicubic,
        },
        map: MapParams::default(),
        prep: crate::prepare::PrepParams::default(),
    };
    let style = Style::extract(
        &Face { image: a, landmarks: la },
        &Face { image: a_star, landmarks: las },
        &options,
        [&args.before.display().to_string(), &args.after.display().to_string()],
    )?;
    style.write(&args.output)
}

fn apply(args: &ApplyArgs) -> Result<()> {
    let resolved = args.styles.resolve(&args.look)?;
    let mut inputs: Vec<&Path> = vec![&args.target];
    inputs.extend(args.target_landmarks.as_deref());
    inputs.extend(resolved.inputs());
    io::check_output(&args.output, &inputs)?;
    args.io.output_format(&args.output)?;
    let b = args.io.read(&args.target, "target image (B)")?;
    let lb = super::landmarks::resolve_checked(&args.io, args.target_landmarks.as_deref(), &b, &args.target)?;
    // γ = 0 everywhere leaves B unchanged bit for bit (DESIGN.md "Tests": γ = 0 ⇒ B
    // unchanged): only read and write, as the I/O side of the benchmark measures.
    let image = if resolved.params.is_identity() {
        b
    } else {
        apply_mixed_boxed(&resolved.region_styles(), Face { image: b, landmarks: lb }, &resolved.params)?
    };
    let mut prov = provenance(&resolved.params, &[("target", &args.target)]);
    prov.extend(resolved.provenance());
    args.io.write(&args.output, &image, &inputs, prov)
}
