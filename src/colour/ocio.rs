//! Colour spaces from an OpenColorIO config (feature `ocio`; `--ocio CONFIG` or `$OCIO`),
//! through `cosmetic-ocio` CPU processors (all `unsafe` stays in that crate).
//!
//! # The seam: conversion at the edge, the pipeline untouched
//!
//! Without a config nothing changes: files are tagged with a built-in [`ColourSpace`]
//! and `pipeline` converts them with `colour::converted(img, params.working_space)`.
//! With a config, colour-space names (CLI flags, defaults) belong to the config, and
//! the working space is its `scene_linear` role (DESIGN.md "Pixels and colour";
//! STUDIO_INTEGRATION.md §4). OCIO spaces are not [`ColourSpace`] values, so instead
//! of teaching the pipeline a second kind of space, the CLI converts at the edge:
//!
//! 1. read: input → `scene_linear` with OCIO ([`OcioColour::to_working`]), and the
//!    image is tagged [`WORKING_TAG`] = [`ColourSpace::Raw`];
//! 2. the pipeline runs as always: `Conversion::new(raw, any)` is the identity
//!    (`colour::Conversion::new`: no decode, no encode, identity matrix when either side
//!    is `raw`), so its "to the working space" and "back to B's space" steps change
//!    nothing, whatever `--working-space` says (which is still validated);
//! 3. write: `scene_linear` → output space with OCIO ([`OcioColour::from_working`]),
//!    the result tagged with the built-in space of that name when there is one, so the
//!    EXR writers emit the right `chromaticities`.
//!
//! Why `raw` and not `params.working_space` as the tag: the I/O edge (`IoArgs::read`)
//! does not see the look parameters, and `raw` is the one built-in label whose
//! conversions to and from every space are the identity, so the tag cannot be wrong
//! for any `--working-space`. The name of the space the pixels were read from is kept
//! in the attribute [`SPACE_ATTRIBUTE`], which also tells the reader of an output file
//! which OCIO space its pixels are in.
//!
//! Conversions run in parallel with rayon over chunks of one shared CPU processor
//! (`CpuProcessor` is `Send + Sync`), made once per (source, destination) pair with
//! OCIO's LOSSLESS optimisation (cosmetic-ocio README "Accuracy": VERY_GOOD allows an
//! approximate `pow`).

use crate::colour::ColourSpace;
use crate::error::{Error, Result};
use crate::image::{AttrValue, Image};
use cosmetic_ocio as c;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

pub use cosmetic_ocio::Optimization;

/// The tag of images already in the config's `scene_linear` (see the module header).
pub const WORKING_TAG: ColourSpace = ColourSpace::Raw;

pub use super::SPACE_ATTRIBUTE;

/// Pixels per rayon task (16 Ki pixels = 192 KiB of RGB f32: large enough to amortise
/// a task, small enough to balance a 2K plate over many cores).
const CHUNK: usize = 16 * 1024;

/// A loaded config with its resolved working space and a processor cache.
pub struct OcioColour {
    config: c::Config,
    scene_linear: String,
    level: Optimization,
    processors: Mutex<HashMap<(String, String), Arc<c::CpuProcessor>>>,
}

impl std::fmt::Debug for OcioColour {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OcioColour")
            .field("config", &self.config.origin())
            .field("scene_linear", &self.scene_linear)
            .finish_non_exhaustive()
    }
}

/// "OpenColorIO X.Y.Z" of the linked library (`--version`).
pub fn library() -> String {
    format!("OpenColorIO {}", c::version())
}

/// `cosmetic_ocio::Error` → the core's categories (STUDIO_INTEGRATION.md §4), naming
/// the config.
fn map_error(e: c::Error, origin: &str) -> Error {
    match e {
        c::Error::InvalidArgument(m) => Error::parameter(m),
        c::Error::Config { .. } | c::Error::EnvNotSet => Error::colour(e.to_string()),
        other => Error::colour(format!(
            "OpenColorIO config {origin}: {other}; check the config (ociocheck) or choose another with --ocio"
        )),
    }
}

impl OcioColour {
    fn new(config: c::Config) -> Result<OcioColour> {
        let origin = config.origin().to_string();
        config.validate().map_err(|e| map_error(e, &origin))?;
        let scene_linear = config
            .resolve("scene_linear")
            .map_err(|_| {
                Error::colour(format!(
                    "OpenColorIO config {origin} has no scene_linear role: the working space of a transfer \
                     must be scene-linear; add `scene_linear: <space>` under `roles:`"
                ))
            })?
            .name;
        Ok(OcioColour { config, scene_linear, level: Optimization::Lossless, processors: Mutex::default() })
    }

    /// Loads and validates a config file.
    pub fn from_file(path: &Path) -> Result<OcioColour> {
        if !path.is_file() {
            return Err(Error::io(
                path,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "OpenColorIO config not found (check --ocio or $OCIO)",
                ),
            ));
        }
        let config = c::Config::from_file(path).map_err(|e| map_error(e, &path.display().to_string()))?;
        OcioColour::new(config)
    }

    /// The config of `$OCIO`, or `None` when it is unset or empty.
    pub fn from_env() -> Result<Option<OcioColour>> {
        match std::env::var_os("OCIO").filter(|v| !v.is_empty()) {
            None => Ok(None),
            Some(p) => OcioColour::from_file(Path::new(&p)).map(Some),
        }
    }

    /// The project's own config (`ocio/configs/cosmetic.ocio`, embedded).
    pub fn cosmetic() -> Result<OcioColour> {
        OcioColour::new(c::Config::cosmetic().map_err(|e| map_error(e, "cosmetic.ocio (built in)"))?)
    }

    /// `--ocio CONFIG` > `$OCIO` > none, loaded once per process and shared (a batch
    /// reads many frames through one config and one set of processors).
    pub fn selected(cli: Option<&Path>) -> Result<Option<Arc<OcioColour>>> {
        let key = match cli {
            Some(p) => p.to_path_buf(),
            None => match std::env::var_os("OCIO").filter(|v| !v.is_empty()) {
                Some(p) => p.into(),
                None => return Ok(None),
            },
        };
        static CACHE: OnceLock<Mutex<HashMap<std::path::PathBuf, Arc<OcioColour>>>> = OnceLock::new();
        let cache = CACHE.get_or_init(Mutex::default);
        if let Some(c) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
            return Ok(Some(c.clone()));
        }
        let loaded = Arc::new(OcioColour::from_file(&key)?);
        cache.lock().unwrap_or_else(|e| e.into_inner()).insert(key, loaded.clone());
        Ok(Some(loaded))
    }

    /// The same config with another optimisation level (tests compare NONE and LOSSLESS).
    pub fn with_optimization(mut self, level: Optimization) -> OcioColour {
        self.level = level;
        self.processors = Mutex::default();
        self
    }

    /// Where the config came from.
    pub fn origin(&self) -> &str {
        self.config.origin()
    }

    /// The config's `scene_linear` colour space: the working space.
    pub fn working_space(&self) -> &str {
        &self.scene_linear
    }

    /// A colour space's name in the config (names, aliases, roles), or an error naming
    /// the space and the config.
    pub fn resolve(&self, name: &str) -> Result<String> {
        match self.config.resolve(name) {
            Ok(info) => Ok(info.name),
            Err(c::Error::UnknownColourSpace(_)) => {
                let spaces = self.config.colour_spaces().unwrap_or_default().join(", ");
                Err(Error::colour(format!(
                    "unknown colour space '{name}' in OpenColorIO config {}: it has {spaces} (and its roles); \
                     use one of those names, or another config",
                    self.origin()
                )))
            }
            Err(e) => Err(map_error(e, self.origin())),
        }
    }

    /// The config's name for a built-in space: its own name, or for `aces2065-1` the
    /// `aces_interchange` role (OCIO 2's standard role for AP0), for `raw` the `data` role.
    pub fn name_of(&self, space: ColourSpace) -> Result<String> {
        let role = match space {
            ColourSpace::Aces2065_1 => Some("aces_interchange"),
            ColourSpace::Raw => Some("data"),
            _ => None,
        };
        match self.resolve(space.name()) {
            Ok(n) => Ok(n),
            Err(e) => role.and_then(|r| self.config.resolve(r).ok()).map(|i| i.name).ok_or(e),
        }
    }

    /// The shared CPU processor from `src` to `dst` (both resolved names).
    fn processor(&self, src: &str, dst: &str) -> Result<Arc<c::CpuProcessor>> {
        let key = (src.to_string(), dst.to_string());
        if let Some(p) = self.processors.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
            return Ok(p.clone());
        }
        let p = Arc::new(
            self.config.cpu_processor(src, dst, self.level).map_err(|e| map_error(e, self.origin()))?,
        );
        self.processors.lock().unwrap_or_else(|e| e.into_inner()).insert(key, p.clone());
        Ok(p)
    }

    /// Converts RGB pixels in place from `src` to `dst` (names, aliases or roles), in
    /// parallel; alpha is never touched.
    pub fn convert(&self, pixels: &mut [[f32; 3]], src: &str, dst: &str) -> Result<()> {
        let (src, dst) = (self.resolve(src)?, self.resolve(dst)?);
        let cpu = self.processor(&src, &dst)?;
        if src == dst || cpu.is_noop().unwrap_or(false) {
            return Ok(());
        }
        pixels
            .par_chunks_mut(CHUNK)
            .try_for_each(|chunk| cpu.apply_rgb(chunk))
            .map_err(|e| map_error(e, self.origin()))
    }

    /// Input edge: converts `img` from `src` to the working space, tags it
    /// [`WORKING_TAG`] and records `src` in [`SPACE_ATTRIBUTE`].
    pub fn to_working(&self, img: &mut Image, src: &str) -> Result<()> {
        let src = self.resolve(src)?;
        self.convert(img.pixels_mut(), &src, &self.scene_linear)?;
        img.space = WORKING_TAG;
        set_attribute(img, SPACE_ATTRIBUTE, AttrValue::Text(src));
        Ok(())
    }

    /// Output edge: converts `img` (in the working space when tagged [`WORKING_TAG`],
    /// else in its built-in space) to `dst`, tags it with the built-in space of that name
    /// if there is one (else `raw`: no chromaticities are claimed) and records `dst`.
    pub fn from_working(&self, img: &mut Image, dst: &str) -> Result<()> {
        let src = if img.space == WORKING_TAG { self.scene_linear.clone() } else { self.name_of(img.space)? };
        let dst = self.resolve(dst)?;
        self.convert(img.pixels_mut(), &src, &dst)?;
        img.space = ColourSpace::from_name(&dst).unwrap_or(ColourSpace::Raw);
        set_attribute(img, SPACE_ATTRIBUTE, AttrValue::Text(dst));
        Ok(())
    }

    /// The config's space for integer outputs (PNG/TIFF/JPEG) when `--output-space` is
    /// not given: sRGB by its usual names, else the `color_picking` role.
    pub fn display_default(&self) -> Result<String> {
        for n in ["srgb", "sRGB - Texture", "srgb_tx", "color_picking"] {
            if let Ok(info) = self.config.resolve(n) {
                return Ok(info.name);
            }
        }
        Err(Error::colour(format!(
            "OpenColorIO config {} has no sRGB space (srgb, sRGB - Texture) or color_picking role: \
             pass --output-space NAME",
            self.origin()
        )))
    }
}

fn set_attribute(img: &mut Image, name: &str, value: AttrValue) {
    match img.attributes.iter_mut().find(|(n, _)| n == name) {
        Some(slot) => slot.1 = value,
        None => img.attributes.push((name.to_string(), value)),
    }
}
