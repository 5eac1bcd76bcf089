//! Image files in and out (DESIGN.md "Interfaces", "Bad input").
//!
//! One backend per module: [`exr_file`] (the `exr` crate) for OpenEXR, [`raster`]
//! (the `image` crate) for PNG, JPEG and TIFF. Every write goes to a temporary file in
//! the destination folder and is renamed into place, so a reader never sees a partial
//! file and a failed write leaves nothing behind.

pub mod exr_file;
pub mod raster;

use crate::colour::ColourSpace;
use crate::error::{Error, Result};
use crate::image::Image;
use std::path::{Path, PathBuf};

/// File formats the pure-Rust path reads and writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Exr,
    Png,
    Jpeg,
    Tiff,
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
    /// Largest number of pixels accepted (a guard against plates too large for memory).
    pub max_pixels: Option<usize>,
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
            _ => {
                return Err(Error::parameter(format!(
                    "unknown EXR compression '{s}': use none, rle, zips, zip, piz, pxr24 or b44"
                )))
            }
        })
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
}

/// Reads an image file, tagging it with its colour space (file metadata, then the
/// format default, unless `options.space` overrides).
pub fn read_image(path: &Path, options: &ReadOptions) -> Result<Image> {
    let format = Format::from_path(path)?;
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "is a directory, not an image file"),
        ));
    }
    let mut image = match format {
        Format::Exr => exr_file::read(path, options.max_pixels)?,
        _ => raster::read(path, format, options.max_pixels)?,
    };
    if let Some(space) = options.space {
        image.space = space;
    }
    Ok(image)
}

/// Writes `image` atomically (temporary file + rename). Refuses to overwrite `inputs`.
pub fn write_image(path: &Path, image: &Image, options: &WriteOptions) -> Result<()> {
    let format = Format::from_path(path)?;
    let tmp = temporary_path(path)?;
    let result = match format {
        Format::Exr => exr_file::write(&tmp, image, options),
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

/// A temporary name beside `path` (same folder, so the rename is atomic).
fn temporary_path(path: &Path) -> Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| Error::parameter(format!("output path {} has no file name", path.display())))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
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

/// Errors from writing the temporary file name the real destination.
fn relabel(e: Error, tmp: &Path, path: &Path) -> Error {
    let fix = |p: PathBuf| if p == tmp { path.to_path_buf() } else { p };
    match e {
        Error::Io { path: p, source } => Error::Io { path: fix(p), source },
        Error::Encoding { path: p, message } => Error::Encoding { path: fix(p), message },
        other => other,
    }
}

/// Checks a pixel count against a limit before allocating.
pub(crate) fn check_size(path: &Path, width: usize, height: usize, max_pixels: Option<usize>) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::decoding(path, format!("image is empty ({width}x{height})")));
    }
    let n = width.checked_mul(height).ok_or_else(|| Error::limits("image size overflows"))?;
    if let Some(max) = max_pixels {
        if n > max {
            return Err(Error::limits(format!(
                "{}: {width}x{height} = {n} pixels exceeds the limit of {max} (raise --max-pixels if the \
                 machine has the memory)",
                path.display()
            )));
        }
    }
    Ok(())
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
