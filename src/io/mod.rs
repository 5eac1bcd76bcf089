//! Image files in and out (DESIGN.md "Interfaces", "Bad input").
//!
//! One backend per module: [`exr_file`] (the `exr` crate) for OpenEXR, [`raster`]
//! (the `image` crate) for PNG, JPEG and TIFF — together the "native" path, pure Rust —
//! and, with the `oiio` feature, `oiio` (OpenImageIO through `cosmetic-oiio`) for every
//! format OIIO reads (DPX, Cineon, HDR, TGA, multi-layer EXR, ...). [`Backend`] picks
//! one per file. Every write goes to a temporary file in the destination folder and is
//! renamed into place, so a reader never sees a partial file and a failed write leaves
//! nothing behind.

pub mod auto;
pub mod exr_file;
mod exr_zip;
#[cfg(feature = "oiio")]
pub mod oiio;
pub mod raster;

use crate::colour::ColourSpace;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::limits::Limits;
use std::path::{Path, PathBuf};

/// File formats the pure-Rust path reads and writes, plus [`Format::Other`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Exr,
    Png,
    Jpeg,
    Tiff,
    /// A format only OpenImageIO handles (DPX, Cineon, HDR, TGA, ...); produced by
    /// [`Format::from_path`] only when the crate is built with the `oiio` feature.
    Other,
}

/// Extensions of the formats OpenImageIO 2.4 reads beyond the native four (its
/// `--list-formats`, `oiiotool --help`); writing needs OIIO to have a writer for them.
#[cfg(feature = "oiio")]
pub const OIIO_EXTENSIONS: [&str; 14] =
    ["dpx", "cin", "hdr", "tga", "bmp", "sgi", "rgb", "jp2", "j2k", "webp", "psd", "fits", "pnm", "ppm"];

/// Which library reads or writes a file (`--io`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// The native path for the formats it handles (EXR, PNG, JPEG, TIFF) when no layer
    /// is asked for; OpenImageIO for everything else (when built with `oiio`), and for
    /// the EXR cases where it is faster ([`auto`]).
    #[default]
    Auto,
    /// Only the pure-Rust `exr` / `image` crates.
    Native,
    /// OpenImageIO for every file (needs the `oiio` feature).
    Oiio,
}

impl Backend {
    /// The backend that handles `format` (with `layer`, if any): `true` = OpenImageIO.
    fn use_oiio(self, path: &Path, format: Format, layer: Option<&str>) -> Result<bool> {
        let native_ok = format != Format::Other && layer.is_none();
        match self {
            Backend::Native if !native_ok => Err(Error::unsupported(
                path,
                if layer.is_some() {
                    "--layer needs OpenImageIO: pass --io oiio (or leave --io at its default)"
                } else {
                    "this format is read and written only through OpenImageIO: pass --io oiio"
                },
            )),
            Backend::Native => Ok(false),
            Backend::Auto => Ok(!native_ok),
            Backend::Oiio => Ok(true),
        }
        .and_then(|oiio| {
            if oiio && !cfg!(feature = "oiio") {
                Err(Error::unsupported(
                    path,
                    "needs OpenImageIO: rebuild with `cargo build --features oiio` (or studio)",
                ))
            } else {
                Ok(oiio)
            }
        })
    }
}

impl Format {
    /// The format named by a file's extension.
    pub fn from_path(path: &Path) -> Result<Format> {
        let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("exr") => Ok(Format::Exr),
            Some("png") => Ok(Format::Png),
            Some("jpg" | "jpeg") => Ok(Format::Jpeg),
            Some("tif" | "tiff") => Ok(Format::Tiff),
            #[cfg(feature = "oiio")]
            Some(e) if OIIO_EXTENSIONS.contains(&e) => Ok(Format::Other),
            #[cfg(feature = "oiio")]
            _ => Err(Error::unsupported(
                path,
                format!(
                    "unknown image format: use a .exr, .png, .jpg/.jpeg or .tif/.tiff file name, or one \
                     OpenImageIO handles (.{})",
                    OIIO_EXTENSIONS.join(", .")
                ),
            )),
            #[cfg(not(feature = "oiio"))]
            _ => Err(Error::unsupported(
                path,
                "unknown image format: use a .exr, .png, .jpg/.jpeg or .tif/.tiff file name",
            )),
        }
    }

    /// The colour space a file of this format is taken to be in when nothing says
    /// otherwise (DESIGN.md "Pixels and colour": integer formats are sRGB, EXR linear).
    pub fn default_space(self) -> ColourSpace {
        match self {
            Format::Exr => ColourSpace::LinRec709,
            _ => ColourSpace::Srgb,
        }
    }
}

/// How to read an image.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// Override the colour space the file is taken to be in.
    pub space: Option<ColourSpace>,
    /// Largest number of pixels accepted (a guard against plates too large for memory;
    /// `None`: [`crate::limits::DEFAULT_MAX_PIXELS`]).
    pub max_pixels: Option<usize>,
    /// Largest estimated memory of the read, bytes (`None`: the machine's memory).
    pub max_memory: Option<u64>,
    /// Which library reads the file.
    pub backend: Backend,
    /// The EXR part or channel layer to read (`diffuse` for `diffuse.R/G/B`); needs
    /// OpenImageIO. `None`: the first part with R, G, B (or Y).
    pub layer: Option<String>,
}

/// EXR compression on output.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExrCompression {
    None,
    Rle,
    Zips,
    #[default]
    Zip,
    Piz,
    Pxr24,
    B44,
    B44a,
    /// DWA (lossy DCT, 32 / 256 scan lines): written only through OpenImageIO.
    Dwaa,
    Dwab,
}

impl ExrCompression {
    pub fn from_name(s: &str) -> Result<Self> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "none" | "uncompressed" => ExrCompression::None,
            "rle" => ExrCompression::Rle,
            "zips" => ExrCompression::Zips,
            "zip" => ExrCompression::Zip,
            "piz" => ExrCompression::Piz,
            "pxr24" => ExrCompression::Pxr24,
            "b44" => ExrCompression::B44,
            "b44a" => ExrCompression::B44a,
            "dwaa" => ExrCompression::Dwaa,
            "dwab" => ExrCompression::Dwab,
            _ => {
                return Err(Error::parameter(format!(
                    "unknown EXR compression '{s}': use none, rle, zips, zip, piz, pxr24, b44, b44a, \
                     dwaa or dwab"
                )))
            }
        })
    }

    /// The name as OpenEXR and OpenImageIO spell it (`compression` attribute values).
    pub fn name(self) -> &'static str {
        match self {
            ExrCompression::None => "none",
            ExrCompression::Rle => "rle",
            ExrCompression::Zips => "zips",
            ExrCompression::Zip => "zip",
            ExrCompression::Piz => "piz",
            ExrCompression::Pxr24 => "pxr24",
            ExrCompression::B44 => "b44",
            ExrCompression::B44a => "b44a",
            ExrCompression::Dwaa => "dwaa",
            ExrCompression::Dwab => "dwab",
        }
    }

    /// Whether the native `exr` crate writes it (DWA is OpenImageIO only).
    pub fn native(self) -> bool {
        !matches!(self, ExrCompression::Dwaa | ExrCompression::Dwab)
    }
}

/// How to write an image.
#[derive(Clone, Debug, Default)]
pub struct WriteOptions {
    /// EXR: half floats instead of 32-bit floats.
    pub half: bool,
    /// EXR compression.
    pub compression: ExrCompression,
    /// PNG/TIFF: 8 instead of 16 bits per channel (JPEG is always 8).
    pub eight_bit: bool,
    /// Attributes added to those the image carries (provenance).
    pub extra_attributes: crate::image::Attributes,
    /// Which library writes the file ([`Backend::Auto`]: native for EXR/PNG/JPEG/TIFF
    /// unless the compression needs OpenImageIO, OpenImageIO for the other formats).
    pub backend: Backend,
}

impl ReadOptions {
    /// The limits this read is held to.
    pub fn limits(&self) -> Limits {
        Limits::with(self.max_pixels, self.max_memory)
    }
}

/// Reads an image file, tagging it with its colour space (file metadata, then the
/// format default, unless `options.space` overrides).
pub fn read_image(path: &Path, options: &ReadOptions) -> Result<Image> {
    let layer = options.layer.as_deref();
    let format = match Format::from_path(path) {
        // An explicit `--io oiio` reads whatever OIIO recognises by content.
        Err(_) if options.backend == Backend::Oiio && cfg!(feature = "oiio") => Format::Other,
        r => r?,
    };
    let oiio = options.backend.use_oiio(path, format, layer)?
        || (options.backend == Backend::Auto && format == Format::Exr && auto_reads_with_oiio(path));
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "is a directory, not an image file"),
        ));
    }
    let limits = options.limits();
    let mut image = match format {
        #[cfg(feature = "oiio")]
        _ if oiio => oiio::read(path, layer, &limits, options.space.is_some())?,
        _ if oiio => unreachable!("use_oiio refuses OpenImageIO without the oiio feature"),
        Format::Exr => exr_file::read(path, &limits)?,
        Format::Other => unreachable!("Format::Other always goes to OpenImageIO"),
        _ => raster::read(path, format, &limits)?,
    };
    match options.space {
        Some(space) => image.space = space,
        // An EXR that says it holds non-linear values (written with `--output-space
        // srgb`) is read as such; linear spaces are named by `chromaticities`.
        None if format == Format::Exr => {
            let tag = image.attributes.iter().find(|(k, _)| k == crate::colour::SPACE_ATTRIBUTE);
            if let Some((_, crate::image::AttrValue::Text(name))) = tag {
                if let Ok(space) = ColourSpace::from_name(name) {
                    if !space.is_linear() && space != ColourSpace::Raw {
                        image.space = space;
                    }
                }
            }
        }
        None => {}
    }
    Ok(image)
}

/// The size (width, height) of the image `read_image` would read, from the file's
/// headers only (no pixels decoded): the largest part of an EXR. Lets a caller check
/// what it will allocate for the image before it is read (src/limits.rs).
pub fn probe_size(path: &Path, options: &ReadOptions) -> Result<(usize, usize)> {
    let format = match Format::from_path(path) {
        Err(_) if options.backend == Backend::Oiio && cfg!(feature = "oiio") => Format::Other,
        r => r?,
    };
    let oiio = options.backend.use_oiio(path, format, options.layer.as_deref())?;
    if std::fs::metadata(path).map_err(|e| Error::io(path, e))?.is_dir() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "is a directory, not an image file"),
        ));
    }
    match format {
        #[cfg(feature = "oiio")]
        _ if oiio => oiio::probe_size(path),
        _ if oiio => unreachable!("use_oiio refuses OpenImageIO without the oiio feature"),
        Format::Other => unreachable!("Format::Other always goes to OpenImageIO"),
        Format::Exr => exr_file::probe_size(path),
        _ => raster::probe_size(path, format),
    }
}

/// Writes `image` atomically (temporary file + rename). Refuses to overwrite `inputs`.
pub fn write_image(path: &Path, image: &Image, options: &WriteOptions) -> Result<()> {
    let format = Format::from_path(path)?;
    let oiio = match options.backend {
        // DWA compression has no native writer: Auto sends it to OIIO (when built in).
        Backend::Auto if format == Format::Exr && !options.compression.native() => {
            Backend::Oiio.use_oiio(path, format, None)?
        }
        Backend::Auto if format == Format::Exr && auto_writes_with_oiio(image, options) => true,
        b => b.use_oiio(path, format, None)?,
    };
    let tmp = temporary_path(path)?;
    let result = match format {
        #[cfg(feature = "oiio")]
        _ if oiio => oiio::write(&tmp, path, image, options),
        _ if oiio => unreachable!("use_oiio refuses OpenImageIO without the oiio feature"),
        Format::Exr => exr_file::write(&tmp, image, options),
        Format::Other => unreachable!("Format::Other always goes to OpenImageIO"),
        _ => raster::write(&tmp, image, format, options),
    };
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(relabel(e, &tmp, path));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// `--io auto` on an EXR both backends read: OpenImageIO where it measured faster
/// ([`auto`]), judged from the header.
#[cfg(feature = "oiio")]
fn auto_reads_with_oiio(path: &Path) -> bool {
    exr_file::summary(path)
        .is_some_and(|(half, c, pixels)| auto::prefers_oiio(auto::Op::Read, half, c, pixels, oiio::loaded()))
}

#[cfg(not(feature = "oiio"))]
fn auto_reads_with_oiio(_: &Path) -> bool {
    false
}

/// `--io auto` on an EXR both backends write: OpenImageIO where it measured faster.
#[cfg(feature = "oiio")]
fn auto_writes_with_oiio(image: &Image, options: &WriteOptions) -> bool {
    let (half, c) = (options.half, options.compression);
    c.native() && auto::prefers_oiio(auto::Op::Write, half, c, image.len(), oiio::loaded())
}

#[cfg(not(feature = "oiio"))]
fn auto_writes_with_oiio(_: &Image, _: &WriteOptions) -> bool {
    false
}

/// The largest finite half float: a half EXR stores samples beyond it as the largest
/// half of their sign (not as ±Inf, which no reader of the plate wants and which
/// `cosmetic` itself refuses as input).
pub const HALF_MAX: f32 = 65504.0;

/// `v` as it is stored in a half EXR: clamped to ±[`HALF_MAX`] (NaN stays NaN).
#[inline]
pub(crate) fn half_range(v: f32) -> f32 {
    v.clamp(-HALF_MAX, HALF_MAX)
}

/// How many samples of `img` (RGB and alpha) are beyond the half-float range.
pub fn beyond_half(img: &Image) -> usize {
    let over = |v: &f32| v.abs() > HALF_MAX;
    img.pixels().iter().flatten().filter(|v| over(v)).count()
        + img.alpha().map_or(0, |a| a.iter().filter(|v| over(v)).count())
}

/// Checks that `output` is not one of `inputs` (same file, by canonical path).
pub fn check_not_input(output: &Path, inputs: &[&Path]) -> Result<()> {
    let out = std::fs::canonicalize(output).ok();
    for input in inputs {
        let same = match (&out, std::fs::canonicalize(input).ok()) {
            (Some(o), Some(i)) => *o == i,
            _ => false,
        };
        if same {
            return Err(Error::parameter(format!(
                "output {} is the same file as input {}: an input is never overwritten, choose another -o",
                output.display(),
                input.display()
            )));
        }
    }
    Ok(())
}

/// Checks an output path before any work: not one of `inputs` ([`check_not_input`]), not
/// a folder, and in a folder that exists (so that a long render does not end in "no
/// such file or directory").
pub fn check_output(output: &Path, inputs: &[&Path]) -> Result<()> {
    check_not_input(output, inputs)?;
    if output.is_dir() {
        return Err(Error::io(
            output,
            std::io::Error::other(format!(
                "is a directory: the output names a file (e.g. {})",
                output.join("out.exr").display()
            )),
        ));
    }
    let dir = output_folder(output);
    if !dir.is_dir() {
        return Err(Error::io(
            output,
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!(
                    "the output folder does not exist ({}): create it or choose another output",
                    dir.display()
                ),
            ),
        ));
    }
    Ok(())
}

/// The folder an output file goes into (`.` for a bare name).
fn output_folder(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A temporary name beside `path` (same folder, so the rename is atomic).
fn temporary_path(path: &Path) -> Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| Error::parameter(format!("output path {} has no file name", path.display())))?;
    let dir = output_folder(path);
    if !dir.is_dir() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "the output folder does not exist"),
        ));
    }
    static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    // Keep the extension last so format-sniffing writers still see it.
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("tmp");
    Ok(dir.join(format!(".{}.{}-{}.tmp.{ext}", name.to_string_lossy(), std::process::id(), n)))
}

/// Temporary files that [`write_atomic`] left beside `path` when its process was killed
/// mid-write (the names [`temporary_path`] makes: `.NAME.PID-N.tmp.EXT`), sorted by
/// name. Nothing else matches: a file is only listed when the part between `.NAME.` and
/// `.tmp.EXT` is `PID-N` in digits.
pub fn stale_temporaries(path: &Path) -> Vec<PathBuf> {
    let Some(name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return Vec::new();
    };
    let dir = output_folder(path);
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("tmp");
    let (head, tail) = (format!(".{name}."), format!(".tmp.{ext}"));
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            let mid = n.strip_prefix(&head).and_then(|m| m.strip_suffix(&tail));
            mid.and_then(|m| m.split_once('-')).is_some_and(|(pid, k)| {
                !pid.is_empty()
                    && !k.is_empty()
                    && pid.bytes().all(|b| b.is_ascii_digit())
                    && k.bytes().all(|b| b.is_ascii_digit())
            })
        })
        .map(|e| e.path())
        .collect();
    found.sort();
    found
}

/// Errors from writing the temporary file name the real destination.
fn relabel(e: Error, tmp: &Path, path: &Path) -> Error {
    let fix = |p: PathBuf| if p == tmp { path.to_path_buf() } else { p };
    // OpenImageIO's messages quote the file they wrote: name the real destination.
    let text = |m: String| m.replace(&tmp.display().to_string(), &path.display().to_string());
    match e {
        Error::Io { path: p, source } => Error::Io { path: fix(p), source },
        Error::Encoding { path: p, message } => Error::Encoding { path: fix(p), message: text(message) },
        Error::Unsupported { path: p, message } => {
            Error::Unsupported { path: fix(p), message: text(message) }
        }
        other => other,
    }
}

/// Checks an image size against `limits` before allocating: the pixel count, and the
/// memory of the read at `bytes_per_pixel`.
pub(crate) fn check_size(
    path: &Path,
    width: usize,
    height: usize,
    limits: &Limits,
    bytes_per_pixel: u64,
) -> Result<()> {
    limits.check_image(path, width, height, bytes_per_pixel, "reading this image")
}

/// Writes a file through `write` (given a temporary path beside `path`) and renames it
/// into place (DESIGN.md "Interfaces": output written atomically); on error the
/// temporary file is removed and errors name `path`.
pub fn write_atomic(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temporary_path(path)?;
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(relabel(e, &tmp, path));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

#[cfg(test)]
mod stale_tests {
    use super::*;

    #[test]
    fn stale_temporaries_finds_the_names_write_atomic_makes_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("b.1003.exr");
        let tmp = temporary_path(&out).unwrap();
        std::fs::write(&tmp, b"half a file").unwrap();
        for other in
            [".b.1003.exr.notes.tmp.exr", ".b.1004.exr.1-2.tmp.exr", "b.1003.exr", ".b.1003.exr.1-.tmp.exr"]
        {
            std::fs::write(dir.path().join(other), b"x").unwrap();
        }
        assert_eq!(stale_temporaries(&out), vec![tmp]);
        assert!(stale_temporaries(&dir.path().join("absent/b.1003.exr")).is_empty());
    }
}
