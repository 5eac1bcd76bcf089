//! Resource limits, checked before any large allocation (STYLE.md "Resource limits are
//! a type", after image-rs `src/io/limits.rs`; DESIGN.md "Bad input": images too large
//! for memory are refused with a message, never an abort by the allocator).
//!
//! Two limits: a pixel count (`--max-pixels`) and an estimate of the memory a step
//! needs (`--max-memory`, default: the machine's physical memory). Readers check a
//! file's header before they allocate its pixels; the pipeline checks the target's size
//! before it allocates its working buffers. The estimates are bytes per pixel of each
//! step, measured (see the constants), so a plate that would need more memory than the
//! machine has fails at once with a message naming the file, its size and the flag.

use crate::error::{Error, Result};
use std::path::Path;

/// Default pixel limit: a 16K × 16K plate (16384² pixels) is the largest accepted.
pub const DEFAULT_MAX_PIXELS: usize = 16384 * 16384;

/// Memory assumed when the machine's cannot be read (`/proc/meminfo` absent).
pub const FALLBACK_MEMORY: u64 = 16 << 30;

/// Bytes per pixel the transfer pipeline holds at its peak, per pixel of B (working
/// copies of B, warped A and A*, the cosmetic map, masks, pre-processing planes and
/// the multigrid hierarchy). Measured: peak RSS of `cosmetic transfer` with the
/// defaults on `shared/data/synthetic/c01` (B 584×764, A 601×720) was 230.5 MB, 516 B
/// per pixel of B (notes/reliab.md); rounded up.
pub const PIPELINE_BYTES_PER_PIXEL: u64 = 520;

/// Bytes per pixel an integer-format (PNG/TIFF/JPEG) read holds: the decoded buffer
/// (up to 16-bit RGBA, 8 B), its RGBA f32 copy (16 B) and the image (RGB + alpha, 16 B).
pub const RASTER_READ_BYTES_PER_PIXEL: u64 = 40;

/// Bytes per pixel the image made from a file holds (RGB f32 + alpha f32).
pub const IMAGE_BYTES_PER_PIXEL: u64 = 16;

/// Limits on the size of what is read and processed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest number of pixels of one image.
    pub max_pixels: usize,
    /// Largest estimated memory of one step, bytes.
    pub max_memory: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_pixels: DEFAULT_MAX_PIXELS, max_memory: machine_memory() }
    }
}

/// The machine's physical memory (`MemTotal` of `/proc/meminfo`), or
/// [`FALLBACK_MEMORY`].
pub fn machine_memory() -> u64 {
    static MEMORY: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    *MEMORY.get_or_init(|| {
        std::fs::read_to_string("/proc/meminfo")
            .ok()
            .and_then(|t| {
                let line = t.lines().find(|l| l.starts_with("MemTotal:"))?;
                let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
                kib.checked_mul(1024)
            })
            .unwrap_or(FALLBACK_MEMORY)
    })
}

fn gib(bytes: u64) -> f64 {
    bytes as f64 / (1u64 << 30) as f64
}

impl Limits {
    /// Limits with `max_pixels` / `max_memory` overridden where given.
    pub fn with(max_pixels: Option<usize>, max_memory: Option<u64>) -> Limits {
        let d = Limits::default();
        Limits {
            max_pixels: max_pixels.unwrap_or(d.max_pixels),
            max_memory: max_memory.unwrap_or(d.max_memory),
        }
    }

    /// Checks a `width`×`height` image of `path` (empty sizes are damaged files).
    pub fn check_pixels(&self, path: &Path, width: usize, height: usize) -> Result<usize> {
        if width == 0 || height == 0 {
            return Err(Error::decoding(path, format!("image is empty ({width}x{height})")));
        }
        let n = width.checked_mul(height).ok_or_else(|| {
            Error::limits(format!("{}: {width}x{height} pixels overflows the address space", path.display()))
        })?;
        if n > self.max_pixels {
            return Err(Error::limits(format!(
                "{}: {width}x{height} = {n} pixels exceeds the limit of {} (raise --max-pixels if the \
                 machine has the memory)",
                path.display(),
                self.max_pixels
            )));
        }
        Ok(n)
    }

    /// Checks that `bytes` (the estimate of what `what` needs) fits the memory limit.
    pub fn check_memory(&self, path: &Path, what: &str, bytes: u64) -> Result<()> {
        if bytes > self.max_memory {
            return Err(Error::limits(format!(
                "{}: {what} needs an estimated {:.1} GiB, more than the limit of {:.1} GiB (the machine's \
                 memory unless --max-memory says otherwise): crop or scale the plate, or raise \
                 --max-memory on a machine with more memory",
                path.display(),
                gib(bytes),
                gib(self.max_memory)
            )));
        }
        Ok(())
    }

    /// [`Limits::check_pixels`] then [`Limits::check_memory`] at `bytes_per_pixel`.
    pub fn check_image(
        &self,
        path: &Path,
        width: usize,
        height: usize,
        bytes_per_pixel: u64,
        what: &str,
    ) -> Result<()> {
        let n = self.check_pixels(path, width, height)?;
        self.check_memory(
            path,
            &format!("{what} ({width}x{height})"),
            (n as u64).saturating_mul(bytes_per_pixel),
        )
    }
}

/// Parses `--max-memory` in GiB (a positive number).
pub fn parse_gib(s: &str) -> std::result::Result<u64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number of GiB"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("--max-memory '{s}' must be a positive number of GiB"));
    }
    Ok((v * (1u64 << 30) as f64).min(u64::MAX as f64) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_16k_plate_is_refused_by_the_memory_estimate() {
        let l = Limits { max_pixels: DEFAULT_MAX_PIXELS, max_memory: 24 << 30 };
        let p = Path::new("plate.exr");
        assert!(l.check_pixels(p, 16384, 16384).is_ok());
        let e = l.check_image(p, 16384, 16384, PIPELINE_BYTES_PER_PIXEL, "the transfer").unwrap_err();
        assert!(matches!(e, Error::Limits { .. }));
        let m = e.to_string();
        assert!(m.contains("plate.exr") && m.contains("GiB") && m.contains("--max-memory"), "{m}");
        assert!(l.check_image(p, 2048, 2048, PIPELINE_BYTES_PER_PIXEL, "the transfer").is_ok());
    }

    #[test]
    fn pixel_limit_empty_and_overflow() {
        let l = Limits { max_pixels: 100, max_memory: u64::MAX };
        let p = Path::new("x.png");
        assert!(matches!(l.check_pixels(p, 11, 10), Err(Error::Limits { .. })));
        assert!(matches!(l.check_pixels(p, 0, 10), Err(Error::Decoding { .. })));
        assert!(matches!(l.check_pixels(p, usize::MAX, 3), Err(Error::Limits { .. })));
        assert_eq!(l.check_pixels(p, 10, 10).unwrap(), 100);
    }

    #[test]
    fn gib_flag() {
        assert_eq!(parse_gib("1").unwrap(), 1 << 30);
        assert_eq!(parse_gib("0.5").unwrap(), 1 << 29);
        for bad in ["0", "-1", "nan", "inf", "x"] {
            assert!(parse_gib(bad).is_err(), "{bad}");
        }
        assert!(machine_memory() > 0);
    }
}
