//! PNG (8/16-bit), JPEG and TIFF through the `image` crate. Values are read as
//! encoded floats in [0, 1] and tagged `srgb` (DESIGN.md "Pixels and colour"); on
//! output the caller has already converted to the output space, values are clamped to
//! [0, 1] and quantised with rounding.

use super::{check_size, Format, WriteOptions};
use crate::colour::ColourSpace;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::limits::{Limits, RASTER_READ_BYTES_PER_PIXEL};
use std::path::Path;

/// The image's size, from its header only.
pub fn probe_size(path: &Path, format: Format) -> Result<(usize, usize)> {
    let reader = image::ImageReader::open(path).map_err(|e| Error::io(path, e))?;
    let reader = reader.with_guessed_format().map_err(|e| Error::io(path, e))?;
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| Error::decoding(path, format!("not a readable {format:?} file: {e}")))?;
    Ok((w as usize, h as usize))
}

/// Reads an integer-format image.
pub fn read(path: &Path, format: Format, limits: &Limits) -> Result<Image> {
    let reader = image::ImageReader::open(path).map_err(|e| Error::io(path, e))?;
    let reader = reader.with_guessed_format().map_err(|e| Error::io(path, e))?;
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| Error::decoding(path, format!("not a readable {format:?} file: {e}")))?;
    check_size(path, w as usize, h as usize, limits, RASTER_READ_BYTES_PER_PIXEL)?;
    let reader = image::ImageReader::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = reader.with_guessed_format().map_err(|e| Error::io(path, e))?;
    // The decoder's own allocation cap follows ours (its default, 512 MiB, would refuse
    // a legal 16-bit 8K plate).
    let mut decoder_limits = image::Limits::default();
    decoder_limits.max_alloc = Some(limits.max_memory);
    reader.limits(decoder_limits);
    let dynamic =
        reader.decode().map_err(|e| Error::decoding(path, format!("cannot decode {format:?} file: {e}")))?;
    let has_alpha = dynamic.color().has_alpha();
    let rgba = dynamic.into_rgba32f();
    let (w, h) = (rgba.width() as usize, rgba.height() as usize);
    let mut rgb = Vec::with_capacity(w * h);
    let mut alpha = Vec::with_capacity(if has_alpha { w * h } else { 0 });
    for p in rgba.pixels() {
        rgb.push([p.0[0], p.0[1], p.0[2]]);
        if has_alpha {
            alpha.push(p.0[3]);
        }
    }
    let mut image = Image::from_rgb(w, h, rgb, ColourSpace::Srgb)?;
    if has_alpha {
        image.set_alpha(Some(alpha))?;
    }
    Ok(image)
}

fn quantise(v: f32, max: f32) -> f32 {
    (v.clamp(0.0, 1.0) * max).round()
}

/// Writes an integer-format image.
pub fn write(path: &Path, img: &Image, format: Format, options: &WriteOptions) -> Result<()> {
    let (w, h) = (img.width() as u32, img.height() as u32);
    let eight = options.eight_bit || format == Format::Jpeg;
    let enc = |e: image::ImageError| Error::encoding(path, e.to_string());
    let file_format = match format {
        Format::Png => image::ImageFormat::Png,
        Format::Jpeg => image::ImageFormat::Jpeg,
        Format::Tiff => image::ImageFormat::Tiff,
        Format::Exr | Format::Other => unreachable!("EXR is written by exr_file, other formats by oiio"),
    };
    let alpha = img.alpha().filter(|_| format != Format::Jpeg);
    if eight {
        let mut buf = Vec::with_capacity(img.len() * 4);
        for (i, p) in img.pixels().iter().enumerate() {
            buf.extend(p.iter().map(|v| quantise(*v, 255.0) as u8));
            if let Some(a) = alpha {
                buf.push(quantise(a[i], 255.0) as u8);
            }
        }
        if alpha.is_some() {
            image::RgbaImage::from_raw(w, h, buf)
                .expect("size")
                .save_with_format(path, file_format)
                .map_err(enc)
        } else {
            image::RgbImage::from_raw(w, h, buf)
                .expect("size")
                .save_with_format(path, file_format)
                .map_err(enc)
        }
    } else {
        let mut buf: Vec<u16> = Vec::with_capacity(img.len() * 4);
        for (i, p) in img.pixels().iter().enumerate() {
            buf.extend(p.iter().map(|v| quantise(*v, 65535.0) as u16));
            if let Some(a) = alpha {
                buf.push(quantise(a[i], 65535.0) as u16);
            }
        }
        if alpha.is_some() {
            image::ImageBuffer::<image::Rgba<u16>, _>::from_raw(w, h, buf)
                .expect("size")
                .save_with_format(path, file_format)
                .map_err(enc)
        } else {
            image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(w, h, buf)
                .expect("size")
                .save_with_format(path, file_format)
                .map_err(enc)
        }
    }
}
