//! `cosmetic transfer`: A, A*, B (+ landmarks) → B*.

use super::landmarks::{detected_with_mesh, resolve_checked};
use super::{check_exists, parse_finite, parse_origin, parse_space};
use crate::colour::ColourSpace;
use crate::error::{Error, Result};
use crate::image::{AttrValue, Image};
use crate::io::{self, ExrCompression, Format, ReadOptions, WriteOptions};
use crate::landmarks::{read_landmarks, Landmarks, Origin};
use crate::pipeline::{self, Appearance, Face, Params};
use crate::poisson::Solver;
use crate::transfer::{MapParams, RegionParams};
use crate::warp::Interpolation;
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SolverArg {
    /// Screened Poisson by multigrid (the result is defined by λ and β, not by the solver).
    Multigrid,
    /// The paper's Gauss–Seidel sweeps from the Eq. 1 image (needs --iterations).
    GaussSeidel,
    /// No appearance correction.
    Off,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum InterpArg {
    Bilinear,
    Bicubic,
}

/// Region-wise and global make-up controls, shared by every command that transfers.
#[derive(Args, Debug, Clone)]
pub struct LookArgs {
    /// Amount γ ∈ [0, 1] for every region (paper Eq. 1).
    #[arg(long, value_parser = parse_finite)]
    pub amount: Option<f32>,
    /// Texture β ≥ 0 for every region: 1 keeps B's texture, 0 takes A*'s (paper Eq. 2).
    #[arg(long, value_parser = parse_finite)]
    pub texture: Option<f32>,
    /// Cover ζ ∈ [0, 1] for every region: 1 paints A*'s colour (paper §5, corrected).
    #[arg(long, value_parser = parse_finite)]
    pub cover: Option<f32>,
    #[arg(long, value_parser = parse_finite)]
    pub skin_amount: Option<f32>,
    #[arg(long, value_parser = parse_finite)]
    pub skin_texture: Option<f32>,
    #[arg(long, value_parser = parse_finite)]
    pub skin_cover: Option<f32>,
    #[arg(long, value_parser = parse_finite)]
    pub eyes_amount: Option<f32>,
    #[arg(long, value_parser = parse_finite)]
    pub eyes_texture: Option<f32>,
    #[arg(long, value_parser = parse_finite)]
    pub eyes_cover: Option<f32>,
    #[arg(long, value_parser = parse_finite)]
    pub lips_amount: Option<f32>,
    #[arg(long, value_parser = parse_finite)]
    pub lips_texture: Option<f32>,
    #[arg(long, value_parser = parse_finite)]
    pub lips_cover: Option<f32>,
    /// Appearance-correction solver.
    #[arg(long, value_enum, default_value = "multigrid")]
    pub solver: SolverArg,
    /// Gauss–Seidel sweeps (with --solver gauss-seidel).
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Detail scale of the screened Poisson correction, in inter-ocular distances
    /// (λ = 1 / (scale · IOD)²).
    #[arg(long, value_parser = parse_finite, default_value_t = pipeline::DEFAULT_TEXTURE_SCALE)]
    pub texture_scale: f32,
    /// Relative residual the multigrid solver stops at.
    #[arg(long, value_parser = parse_finite, default_value_t = crate::poisson::DEFAULT_TOLERANCE)]
    pub tolerance: f32,
    /// ε of the cosmetic map, as a fraction of the face's median luminance.
    #[arg(long, value_parser = parse_finite, default_value_t = MapParams::default().epsilon)]
    pub epsilon: f32,
    /// The cosmetic map is clamped to [1/R, R].
    #[arg(long, value_parser = parse_finite, default_value_t = MapParams::default().range)]
    pub map_range: f32,
    /// σ of the low-pass taken of the cosmetic map on the skin, in inter-ocular
    /// distances (A's pores and fine lines are not make-up); 0 = off.
    #[arg(long, value_parser = parse_finite, default_value_t = MapParams::default().skin_smoothing)]
    pub map_smoothing: f32,
    /// Resampling of the warped examples.
    #[arg(long, value_enum, default_value = "bicubic")]
    pub interpolation: InterpArg,
    /// Working space (linear) all arithmetic happens in.
    #[arg(long, value_parser = parse_space, default_value = "lin_rec709")]
    pub working_space: ColourSpace,
    /// Specular masking before mapping (DESIGN.md "Pre-processing" 1).
    #[arg(long, value_enum, default_value = "auto")]
    pub specular: Switch,
    /// Sensitivity of the highlight test (higher flags weaker highlights).
    #[arg(long, value_parser = parse_finite, default_value_t = 0.5)]
    pub specular_sensitivity: f32,
    /// Brows and lashes matted out and B's composited back (paper §3.1, §3.4); off by
    /// default: measured to cost face ΔE on the synthetic cases (README).
    #[arg(long, value_enum, default_value = "off")]
    pub hair: Switch,
    /// Matting method for `--hair auto`: closed-form (Levin et al. 2008; measured more
    /// accurate and faster, src/matting) or bayesian (Chuang et al. 2001).
    #[arg(long, value_enum, default_value = "closed-form")]
    pub matting: MattingArg,
    /// A's inherent skin features (moles, freckles) kept out of the cosmetic map (paper
    /// §3.1): located in A and the map filled over them, so they never reach B.
    #[arg(long, value_enum, default_value = "auto")]
    pub features: Switch,
    /// Strength of B's own features (moles, freckles: compact dark spots of melanin) in
    /// B*: 1 keeps all of B's, 0 removes them (their spots filled from the skin around),
    /// in between the opacity of the feature layer, above 1 deeper; the rest of B's skin
    /// texture is always kept.
    #[arg(long, value_parser = parse_finite, default_value_t = 1.0)]
    pub keep_features: f32,
    /// A* brought to A's exposure and white balance before mapping.
    #[arg(long, value_enum, default_value = "auto")]
    pub match_exposure: Switch,
}

/// `--matting`: which method mattes the brows and lashes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MattingArg {
    ClosedForm,
    Bayesian,
}

/// A stage on (automatic) or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Switch {
    Auto,
    Off,
}

impl LookArgs {
    /// The pipeline parameters these flags describe (validated).
    pub fn params(&self) -> Result<Params> {
        let region = |a: Option<f32>, t: Option<f32>, c: Option<f32>| {
            let d = RegionParams::default();
            RegionParams {
                amount: a.or(self.amount).unwrap_or(d.amount),
                texture: t.or(self.texture).unwrap_or(d.texture),
                cover: c.or(self.cover).unwrap_or(d.cover),
            }
        };
        let appearance = match self.solver {
            SolverArg::Multigrid => Appearance::Screened {
                scale: self.texture_scale,
                solver: Solver::Multigrid { tolerance: self.tolerance, max_cycles: 100 },
            },
            SolverArg::GaussSeidel => Appearance::PaperGaussSeidel {
                iterations: self.iterations.ok_or_else(|| {
                    Error::parameter("--solver gauss-seidel needs --iterations N (the paper's sweep count)")
                })?,
            },
            SolverArg::Off => Appearance::Off,
        };
        if self.iterations.is_some() && !matches!(self.solver, SolverArg::GaussSeidel) {
            return Err(Error::parameter("--iterations only applies to --solver gauss-seidel"));
        }
        let textures = [self.texture, self.skin_texture, self.eyes_texture, self.lips_texture];
        if matches!(self.solver, SolverArg::Off) && textures.iter().flatten().any(|t| *t != 1.0) {
            return Err(Error::parameter(
                "--solver off skips the appearance correction (Eq. 2), where texture (β) acts: \
                 drop --texture / --REGION-texture, or use --solver multigrid",
            ));
        }
        let params = Params {
            skin: region(self.skin_amount, self.skin_texture, self.skin_cover),
            eyes: region(self.eyes_amount, self.eyes_texture, self.eyes_cover),
            lips: region(self.lips_amount, self.lips_texture, self.lips_cover),
            map: MapParams {
                epsilon: self.epsilon,
                range: self.map_range,
                skin_smoothing: self.map_smoothing,
            },
            appearance,
            interpolation: match self.interpolation {
                InterpArg::Bilinear => Interpolation::Bilinear,
                InterpArg::Bicubic => Interpolation::Bicubic,
            },
            working_space: self.working_space,
            prep: crate::prepare::PrepParams {
                specular: (self.specular == Switch::Auto).then_some(self.specular_sensitivity),
                hair: self.hair == Switch::Auto,
                matting: match self.matting {
                    MattingArg::ClosedForm => crate::matting::MattingMethod::ClosedForm,
                    MattingArg::Bayesian => crate::matting::MattingMethod::Bayesian,
                },
                remove_features: self.features == Switch::Auto,
                keep_features: self.keep_features,
                match_exposure: self.match_exposure == Switch::Auto,
            },
            ..Params::default()
        };
        params.validate()?;
        Ok(params)
    }
}

/// How inputs are read and outputs written.
#[derive(Args, Debug, Clone)]
pub struct IoArgs {
    /// Colour space of every input (default: from the file; PNG/JPEG/TIFF srgb, EXR lin_rec709
    /// or acescg/aces2065-1 by its chromaticities). With --ocio, any name, alias or role of the config.
    #[arg(long, value_parser = parse_space_name)]
    pub input_space: Option<String>,
    /// Colour space of the output (default: the target's space for EXR, srgb otherwise).
    #[arg(long, value_parser = parse_space_name)]
    pub output_space: Option<String>,
    /// Write EXR as half floats (default 32-bit float).
    #[arg(long)]
    pub half: bool,
    /// EXR compression: none, rle, zips, zip, piz, pxr24, b44, b44a (and dwaa, dwab through OpenImageIO).
    #[arg(long, default_value = "zip", value_parser = parse_compression)]
    pub compression: ExrCompression,
    /// Bits per channel of PNG/TIFF output (8 or 16; JPEG is 8).
    #[arg(long, default_value_t = 16, value_parser = parse_depth)]
    pub depth: u8,
    /// Landmark files are 0-based pixel centres (0, default) or classic 1-based iBUG (1).
    #[arg(long, default_value = "0", value_parser = parse_origin)]
    pub landmark_origin: Origin,
    /// Folder of the face models used when a landmark file is not given (default:
    /// $COSMETIC_MODELS, else ~/.cache/cosmetic/models; scripts/fetch-models.sh fills it).
    #[arg(long, value_name = "DIR")]
    pub models: Option<PathBuf>,
    /// Which detected face to use when a landmark file is not given: 0 = the largest
    /// (default; refused when another is nearly as large), 1 = the next, ...
    #[arg(long, value_name = "N")]
    pub face: Option<usize>,
    /// Replace NaN/Inf input pixels by 0 instead of refusing the file.
    #[arg(long)]
    pub fix_nonfinite: bool,
    /// Refuse images with more pixels than this.
    #[arg(long, default_value_t = crate::limits::DEFAULT_MAX_PIXELS)]
    pub max_pixels: usize,
    /// Refuse work whose estimated memory exceeds this many GiB (default: the machine's
    /// physical memory), before allocating it.
    #[arg(long, value_name = "GIB", value_parser = crate::limits::parse_gib)]
    pub max_memory: Option<u64>,
    /// Image library: auto (native for EXR/PNG/JPEG/TIFF, OpenImageIO for other formats
    /// and for --layer), native, or oiio (OpenImageIO for every file).
    #[cfg(feature = "oiio")]
    #[arg(long = "io", value_enum, default_value = "auto")]
    pub io: IoBackend,
    /// EXR part or channel layer to read (e.g. `diffuse` for diffuse.R/G/B), in every
    /// input that has layers; single-layer files are read as they are.
    #[cfg(feature = "oiio")]
    #[arg(long, value_name = "NAME")]
    pub layer: Option<String>,
    /// OpenColorIO config (default: $OCIO; neither: the built-in spaces). Colour-space
    /// names come from it and the working space is its scene_linear role.
    #[cfg(feature = "ocio")]
    #[arg(long, value_name = "CONFIG")]
    pub ocio: Option<PathBuf>,
}

/// `--io` values (the studio build only).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum IoBackend {
    Auto,
    Native,
    Oiio,
}

/// A colour-space flag: a built-in name, checked now; with the `ocio` feature any
/// name, checked against the config (or the built-ins) when a file is read.
fn parse_space_name(s: &str) -> std::result::Result<String, String> {
    if cfg!(feature = "ocio") {
        return if s.trim().is_empty() { Err("empty colour-space name".into()) } else { Ok(s.to_string()) };
    }
    parse_space(s).map(|_| s.to_string())
}

/// `--compression`: DWA is refused up front when no OpenImageIO is built in to write it.
fn parse_compression(s: &str) -> std::result::Result<ExrCompression, String> {
    let c = ExrCompression::from_name(s).map_err(|e| e.to_string())?;
    if !c.native() && !cfg!(feature = "oiio") {
        return Err(format!(
            "{s} compression is written only through OpenImageIO: build with --features oiio"
        ));
    }
    Ok(c)
}

fn parse_depth(s: &str) -> std::result::Result<u8, String> {
    match s {
        "8" => Ok(8),
        "16" => Ok(16),
        _ => Err(format!("depth must be 8 or 16, not '{s}'")),
    }
}

impl IoArgs {
    fn backend(&self) -> io::Backend {
        #[cfg(feature = "oiio")]
        return match self.io {
            IoBackend::Auto => io::Backend::Auto,
            IoBackend::Native => io::Backend::Native,
            IoBackend::Oiio => io::Backend::Oiio,
        };
        #[cfg(not(feature = "oiio"))]
        io::Backend::Native
    }

    /// The format of an output file, refusing output flags that do not apply to it
    /// (they would otherwise be ignored without a word): `--half` and `--compression`
    /// are EXR's, `--depth` is PNG's and TIFF's, and B44 compresses half samples only.
    pub fn output_format(&self, path: &Path) -> Result<Format> {
        let format = Format::from_path(path)?;
        let exr = format == Format::Exr;
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let refuse = |what: &str| Err(Error::parameter(format!("{}: {what}", path.display())));
        if self.half && !exr {
            return refuse("--half writes half-float EXR samples; this output is not an EXR");
        }
        if self.compression != ExrCompression::Zip && !exr {
            return refuse("--compression is EXR compression; this output is not an EXR");
        }
        if self.depth != 16 && (exr || matches!(ext.as_str(), "jpg" | "jpeg")) {
            return refuse(
                "--depth sets PNG/TIFF bits per channel; EXR is float (--half for 16-bit) and JPEG is 8-bit",
            );
        }
        if matches!(self.compression, ExrCompression::B44 | ExrCompression::B44a) && !self.half {
            return refuse("B44 compresses half samples only (float channels are stored raw): add --half, or choose zip/piz");
        }
        Ok(format)
    }

    /// The OCIO config in effect (`--ocio` > `$OCIO`), if any.
    #[cfg(feature = "ocio")]
    pub fn colour_config(&self) -> Result<Option<std::sync::Arc<crate::colour::ocio::OcioColour>>> {
        crate::colour::ocio::OcioColour::selected(self.ocio.as_deref())
    }

    fn layer_for(&self, path: &Path) -> Option<String> {
        #[cfg(feature = "oiio")]
        if Format::from_path(path).ok() == Some(Format::Exr) || self.io == IoBackend::Oiio {
            return self.layer.clone();
        }
        let _ = path;
        None
    }

    pub fn read(&self, path: &Path, what: &str) -> Result<Image> {
        crate::timings::stage("read image", || self.read_untimed(path, what))
    }

    fn read_untimed(&self, path: &Path, what: &str) -> Result<Image> {
        check_exists(path, what)?;
        #[cfg(feature = "ocio")]
        let config = self.colour_config()?;
        #[cfg(not(feature = "ocio"))]
        let config: Option<()> = None;
        // Built-in names are checked here; with a config, by the config below.
        let space = match (&self.input_space, &config) {
            (Some(s), None) => Some(ColourSpace::from_name(s)?),
            (Some(s), Some(_)) => Some(ColourSpace::from_name(s).unwrap_or(ColourSpace::LinRec709)),
            (None, _) => None,
        };
        let options = ReadOptions {
            space,
            max_pixels: Some(self.max_pixels),
            max_memory: self.max_memory,
            backend: self.backend(),
            layer: self.layer_for(path),
        };
        // Every image the CLI reads is then processed at its own size (B by the
        // transfer, A and A* by their pre-processing): refuse one too large for that
        // before reading it (src/limits.rs).
        let (w, h) = io::probe_size(path, &options)?;
        self.limits().check_image(
            path,
            w,
            h,
            crate::limits::PIPELINE_BYTES_PER_PIXEL,
            "processing this image",
        )?;
        let mut img = io::read_image(path, &options)?;
        if self.fix_nonfinite {
            let n = img.fix_nonfinite();
            if n > 0 {
                eprintln!("cosmetic: {}: replaced {n} NaN/Inf values by 0", path.display());
            }
        } else {
            crate::pipeline::check_pixels(&img, path)?;
        }
        #[cfg(feature = "ocio")]
        if let Some(cfg) = config {
            // Input edge (src/colour/ocio.rs): into the config's scene_linear.
            let src = match &self.input_space {
                Some(s) => s.clone(),
                None => cfg.name_of(img.space)?,
            };
            cfg.to_working(&mut img, &src)?;
            // Only an EXR target's space is the EXR output's default (as the built-in rule).
            if Format::from_path(path).ok() != Some(Format::Exr) {
                img.attributes.retain(|(k, _)| k != crate::colour::ocio::SPACE_ATTRIBUTE);
            }
        }
        #[cfg(not(feature = "ocio"))]
        let _ = config;
        Ok(img)
    }

    /// The limits of `--max-pixels` / `--max-memory`.
    pub fn limits(&self) -> crate::limits::Limits {
        crate::limits::Limits::with(Some(self.max_pixels), self.max_memory)
    }

    pub fn read_landmarks(&self, path: &Path, image: &Image) -> Result<Landmarks> {
        check_exists(path, "landmark file")?;
        read_landmarks(path, self.landmark_origin, Some(image.dimensions()))
    }

    /// Converts to the output space and writes atomically, refusing to overwrite inputs.
    pub fn write(
        &self,
        path: &Path,
        image: &Image,
        inputs: &[&Path],
        provenance: Vec<(String, AttrValue)>,
    ) -> Result<()> {
        crate::timings::stage("write image", || self.write_untimed(path, image, inputs, provenance))
    }

    fn write_untimed(
        &self,
        path: &Path,
        image: &Image,
        inputs: &[&Path],
        provenance: Vec<(String, AttrValue)>,
    ) -> Result<()> {
        io::check_not_input(path, inputs)?;
        let format = Format::from_path(path)?;
        let options = WriteOptions {
            half: self.half,
            compression: self.compression,
            eight_bit: self.depth == 8,
            extra_attributes: provenance,
            backend: self.backend(),
        };
        #[cfg(feature = "ocio")]
        if let Some(cfg) = self.colour_config()? {
            // Output edge (src/colour/ocio.rs): scene_linear → the output space.
            let dst = match (&self.output_space, format) {
                (Some(s), _) => s.clone(),
                (None, Format::Exr) => {
                    match image.attributes.iter().find(|(k, _)| k == crate::colour::ocio::SPACE_ATTRIBUTE) {
                        Some((_, AttrValue::Text(s))) => s.clone(),
                        _ => cfg.working_space().to_string(),
                    }
                }
                (None, _) => cfg.display_default()?,
            };
            let mut out = image.clone();
            cfg.from_working(&mut out, &dst)?;
            note_half_range(path, &out, &options, format);
            return io::write_image(path, &out, &options);
        }
        let space = match &self.output_space {
            Some(s) => ColourSpace::from_name(s)?,
            None => match format {
                Format::Exr if image.space.is_linear() => image.space,
                Format::Exr => ColourSpace::LinRec709,
                _ => ColourSpace::Srgb,
            },
        };
        // Already in the output space (the usual linear EXR): written as it is, no copy.
        let out = crate::colour::in_space(image, space);
        let mut options = options;
        if format == Format::Exr {
            // The space written in, over any tag the plate carried: an sRGB EXR is then not
            // taken for linear light when read back (io::read_image), and a linear one
            // does not keep a stale "srgb".
            let tag = AttrValue::Text(out.space.name().to_string());
            options.extra_attributes.retain(|(k, _)| k != crate::colour::SPACE_ATTRIBUTE);
            options.extra_attributes.push((crate::colour::SPACE_ATTRIBUTE.to_string(), tag));
        }
        note_half_range(path, &out, &options, format);
        io::write_image(path, &out, &options)
    }
}

/// Says when a half EXR clamps samples to the half range (`io::HALF_MAX`).
fn note_half_range(path: &Path, image: &Image, options: &WriteOptions, format: Format) {
    if options.half && format == Format::Exr {
        let n = io::beyond_half(image);
        if n > 0 {
            eprintln!(
                "cosmetic: {}: {n} samples beyond the half-float range written as ±{} (drop --half for 32-bit float)",
                path.display(),
                io::HALF_MAX
            );
        }
    }
}

/// What `transfer` and `inspect` read: the images, their landmarks and trimaps, and the
/// look and I/O flags.
#[derive(Args, Debug)]
pub struct TransferInputs {
    /// A: the example face before make-up.
    #[arg(long)]
    pub before: PathBuf,
    /// A*: the same face after make-up.
    #[arg(long)]
    pub after: PathBuf,
    /// B: the face to put the make-up on.
    #[arg(long)]
    pub target: PathBuf,
    /// Landmarks of A (iBUG .pts or JSON, 68 points; default: detected).
    #[arg(long)]
    pub before_landmarks: Option<PathBuf>,
    /// Landmarks of A* (default: A's).
    #[arg(long)]
    pub after_landmarks: Option<PathBuf>,
    /// Landmarks of B (default: detected).
    #[arg(long)]
    pub target_landmarks: Option<PathBuf>,
    /// Trimap of A's brows and lashes (grey image: 0 skin, 1 hair, 0.5 unknown; values
    /// as stored, no colour conversion), instead of the automatic one. Needs `--hair auto`.
    #[arg(long)]
    pub before_trimap: Option<PathBuf>,
    /// Trimap of A* (see `--before-trimap`).
    #[arg(long)]
    pub after_trimap: Option<PathBuf>,
    /// Trimap of B (see `--before-trimap`).
    #[arg(long)]
    pub target_trimap: Option<PathBuf>,
    /// What drives the warp A→B: `68` (the 68 landmarks, from files or detected) or
    /// `dense` (the detected 468-point face mesh; needs A and B without landmark files).
    #[arg(long, default_value = "68", value_parser = parse_mesh)]
    pub mesh: MeshKind,
    #[command(flatten)]
    pub look: LookArgs,
    #[command(flatten)]
    pub io: IoArgs,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct TransferArgs {
    #[command(flatten)]
    pub inputs: TransferInputs,
    /// Output image (.exr, .png, .tif, .jpg).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write inspection images into this folder (as `cosmetic inspect` does, without
    /// its pre-processing images in each face's own frame).
    #[arg(long)]
    pub inspect: Option<PathBuf>,
}

/// Provenance attributes written into outputs.
pub fn provenance(params: &Params, sources: &[(&str, &Path)]) -> Vec<(String, AttrValue)> {
    let mut v = vec![
        ("software".to_string(), AttrValue::Text(format!("cosmetic {}", env!("CARGO_PKG_VERSION")))),
        ("cosmetic/version".to_string(), AttrValue::Text(env!("CARGO_PKG_VERSION").to_string())),
        ("cosmetic/parameters".to_string(), AttrValue::Text(format!("{params:?}"))),
    ];
    for (k, p) in sources {
        v.push((format!("cosmetic/{k}"), AttrValue::Text(provenance_path(p))));
    }
    v
}

/// A path as provenance records it: absolute and canonical (so that `batch --verify` and
/// `--skip-existing` from another folder, or with the path spelled another way, find
/// the same value), through its folder when the file itself is gone, else as given.
pub fn provenance_path(p: &Path) -> String {
    let resolved = std::fs::canonicalize(p).ok().or_else(|| {
        let name = p.file_name()?;
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        Some(std::fs::canonicalize(dir).ok()?.join(name))
    });
    resolved.unwrap_or_else(|| p.to_path_buf()).display().to_string()
}

/// What drives the warp A→B (`--mesh`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshKind {
    /// The 68-point extended mesh (src/mesh.rs).
    Landmarks68,
    /// The detected 468-point mesh (src/dense_mesh).
    Dense,
}

fn parse_mesh(s: &str) -> std::result::Result<MeshKind, String> {
    match s {
        "68" => Ok(MeshKind::Landmarks68),
        "dense" => Ok(MeshKind::Dense),
        _ => Err(format!("unknown mesh {s:?}: use 68 or dense")),
    }
}

/// A transfer computed from its inputs, with what it was computed from.
pub struct Computed {
    pub params: Params,
    pub detailed: pipeline::Detailed,
    /// A, A*, B with their landmarks, as read (in their files' colour spaces).
    pub faces: [Face; 3],
    pub trimaps: crate::prepare::Trimaps,
}

impl TransferInputs {
    /// The files read: images, then the landmark files given.
    pub fn files(&self) -> Vec<&Path> {
        let mut inputs: Vec<&Path> = vec![&self.before, &self.after, &self.target];
        inputs.extend(
            [&self.before_landmarks, &self.after_landmarks, &self.target_landmarks]
                .into_iter()
                .flatten()
                .map(PathBuf::as_path),
        );
        inputs
    }
}

pub fn run(args: &TransferArgs) -> Result<()> {
    let inputs = args.inputs.files();
    // Refuse to overwrite inputs before any work.
    io::check_output(&args.output, &inputs)?;
    args.inputs.io.output_format(&args.output)?;
    if let Some(dir) = &args.inspect {
        super::inspect::check_folder(dir)?;
    }
    let c = compute(&args.inputs)?;
    let inspection = match &args.inspect {
        Some(dir) => Some((dir, super::inspect::DetailedInspection::checked(dir, &c.detailed, &inputs)?)),
        None => None,
    };
    let args_in = &args.inputs;
    let prov = provenance(
        &c.params,
        &[("before", &args_in.before), ("after", &args_in.after), ("target", &args_in.target)],
    );
    args_in.io.write(&args.output, &c.detailed.image, &inputs, prov)?;
    if let Some((dir, items)) = &inspection {
        items.write(dir, &inputs)?;
    }
    Ok(())
}

/// Reads the inputs and runs the transfer (printing the exposure gain and the notes).
pub fn compute(args: &TransferInputs) -> Result<Computed> {
    let params = args.look.params()?;
    let files = [&args.before_landmarks, &args.after_landmarks, &args.target_landmarks];
    if args.mesh == MeshKind::Dense && files.iter().any(|f| f.is_some()) {
        return Err(Error::parameter(
            "--mesh dense drives the warp with the detected 468-point mesh, which a landmark file does not have: \
             drop --before-landmarks/--after-landmarks/--target-landmarks, or use --mesh 68",
        ));
    }
    // The three reads are independent: in parallel, errors reported in A, A*, B order.
    let (a, (a_star, b)) = crate::timings::join(
        || args.io.read(&args.before, "before image (A)"),
        || {
            crate::timings::join(
                || args.io.read(&args.after, "after image (A*)"),
                || args.io.read(&args.target, "target image (B)"),
            )
        },
    );
    let (a, a_star, b) = (a?, a_star?, b?);
    if a.dimensions() != a_star.dimensions() {
        return Err(Error::pixels(
            &args.after,
            format!(
                "is {}x{} but the before image {} is {}x{}: A and A* must be the same photo size",
                a_star.width(),
                a_star.height(),
                args.before.display(),
                a.width(),
                a.height()
            ),
        ));
    }
    let (la, las, lb, dense) = if args.mesh == MeshKind::Dense {
        // The dense mesh exists only detected: A and B are detected, A* shares A's.
        let (la, da) = detected_with_mesh(&args.io, &a, &args.before)?;
        crate::mesh::FaceMesh::new(&la, &args.before)?;
        let (lb, db) = detected_with_mesh(&args.io, &b, &args.target)?;
        crate::mesh::FaceMesh::new(&lb, &args.target)?;
        let dense = crate::dense_mesh::DenseMeshes { before: da.clone(), after: da, target: db };
        (la.clone(), la, lb, Some(dense))
    } else {
        // Each mesh is checked here so that an error names the landmark file (or the image).
        let la = resolve_checked(&args.io, args.before_landmarks.as_deref(), &a, &args.before)?;
        // A* without its own file shares A's points (the same photo), as with a file.
        let las = match &args.after_landmarks {
            Some(f) => resolve_checked(&args.io, Some(f), &a_star, &args.after)?,
            None => la.clone(),
        };
        let lb = resolve_checked(&args.io, args.target_landmarks.as_deref(), &b, &args.target)?;
        (la, las, lb, None)
    };
    let trimaps = crate::prepare::Trimaps {
        before: read_trimap(args.before_trimap.as_deref(), &a, &params, &args.io.limits())?,
        after: read_trimap(args.after_trimap.as_deref(), &a_star, &params, &args.io.limits())?,
        target: read_trimap(args.target_trimap.as_deref(), &b, &params, &args.io.limits())?,
    };
    let (fa, fas, fb) = (
        Face { image: a, landmarks: la },
        Face { image: a_star, landmarks: las },
        Face { image: b, landmarks: lb },
    );
    let d = match &dense {
        Some(dense) => pipeline::transfer_dense(&fa, &fas, &fb, &params, &trimaps, dense)?,
        None => pipeline::transfer_with_trimaps(&fa, &fas, &fb, &params, &trimaps)?,
    };
    if params.prep.match_exposure {
        eprintln!(
            "cosmetic: exposure of A* relative to A: R {:.4} G {:.4} B {:.4} (removed before mapping)",
            d.gain[0], d.gain[1], d.gain[2]
        );
    }
    for n in &d.notes {
        eprintln!("cosmetic: {n}");
    }
    Ok(Computed { params, detailed: d, faces: [fa, fas, fb], trimaps })
}

/// Reads a user trimap (first channel, values as stored) that must match `image`.
fn read_trimap(
    path: Option<&Path>,
    image: &Image,
    params: &Params,
    max: &crate::limits::Limits,
) -> Result<Option<crate::image::Plane>> {
    let Some(path) = path else { return Ok(None) };
    if !params.prep.hair {
        return Err(Error::parameter(format!(
            "trimap {} given but brow/lash matting is off: add --hair auto",
            path.display()
        )));
    }
    check_exists(path, "trimap")?;
    let t = io::read_image(
        path,
        &ReadOptions {
            space: Some(ColourSpace::Raw),
            max_pixels: Some(max.max_pixels),
            max_memory: Some(max.max_memory),
            ..ReadOptions::default()
        },
    )?;
    if t.dimensions() != image.dimensions() {
        return Err(Error::pixels(
            path,
            format!(
                "trimap is {}x{} but its image is {}x{}: a trimap must match its image",
                t.width(),
                t.height(),
                image.width(),
                image.height()
            ),
        ));
    }
    let t = t.channel(0);
    if let Some(problem) = crate::matting::trimap_problem(&t) {
        return Err(Error::pixels(path, format!("trimap {problem}")));
    }
    Ok(Some(t))
}
