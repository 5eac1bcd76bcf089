//! Contact sheets: one face in many styles, a labelled grid (DESIGN.md "Styles":
//! "render a contact sheet of one face in many styles", the paper's "browse hundreds of
//! styles with a client").
//!
//! Each tile is B* for one style, cropped to a square around B's extended face mesh
//! and resampled to the cell size (a preview, so resampling B is fine here), with the
//! style's name under it in a built-in 5×7 pixel font (no font files needed). The sheet
//! is composed in linear Rec.709; the writer encodes it (sRGB for PNG).

use crate::colour::{converted, ColourSpace};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::pipeline::{Face, Params, TargetFrame};
use crate::style::{apply_mixed_in, RegionStyles, Style};
use crate::warp::resize;
use glam::Vec2;
use std::path::Path;

/// Layout of a contact sheet.
#[derive(Clone, Debug, PartialEq)]
pub struct SheetOptions {
    /// Side of each square tile, pixels.
    pub cell: usize,
    /// Tiles per row (default: about square).
    pub columns: Option<usize>,
    /// Put B itself, unchanged, first.
    pub include_original: bool,
}

impl Default for SheetOptions {
    fn default() -> Self {
        SheetOptions { cell: 256, columns: None, include_original: true }
    }
}

impl SheetOptions {
    /// Checks the cell size.
    pub fn validate(&self) -> Result<()> {
        if !(32..=4096).contains(&self.cell) {
            return Err(Error::parameter(format!(
                "sheet cell size {} must be in [32, 4096] pixels",
                self.cell
            )));
        }
        Ok(())
    }
}

/// Background and text levels (linear).
const BACKGROUND: f32 = 0.015;
const TEXT: f32 = 0.85;

/// The label of the first tile (B itself) when [`SheetOptions::include_original`].
pub const ORIGINAL_LABEL: &str = "B (no make-up)";

/// The sheet of `target` in every style; `styles` pairs a label with a style. B is
/// prepared once ([`TargetFrame`]) for all styles.
pub fn contact_sheet(
    target: &Face,
    styles: &[(String, &Style)],
    params: &Params,
    options: &SheetOptions,
) -> Result<Image> {
    options.validate()?;
    if styles.is_empty() {
        return Err(Error::parameter("a contact sheet needs at least one --style"));
    }
    let frame = TargetFrame::new(target, params)?;
    let crop = face_square(&frame.mesh.points, target.image.dimensions());
    let mut tiles: Vec<(String, Image)> = Vec::new();
    if options.include_original {
        tiles.push((ORIGINAL_LABEL.to_string(), tile(&target.image, crop, options.cell)));
    }
    for (label, style) in styles {
        let out = apply_mixed_in(&frame, &RegionStyles::single(style), params)?.image;
        tiles.push((label.clone(), tile(&out, crop, options.cell)));
    }
    grid(&tiles, options)
}

/// Lays labelled tiles (each `options.cell`² pixels, from [`tile`]) out in a grid, the
/// label under each tile.
pub fn grid(tiles: &[(String, Image)], options: &SheetOptions) -> Result<Image> {
    options.validate()?;
    let n = tiles.len();
    if n == 0 {
        return Err(Error::parameter("a contact sheet needs at least one tile"));
    }
    let cols = options.columns.unwrap_or_else(|| (n as f64).sqrt().ceil() as usize).clamp(1, n);
    let rows = n.div_ceil(cols);
    let cell = options.cell;
    let scale = (cell / 128).max(1);
    let label_h = 11 * scale;
    let gap = (cell / 32).max(2);
    let (w, h) = (cols * cell + (cols + 1) * gap, rows * (cell + label_h) + (rows + 1) * gap);
    let mut sheet = Image::from_fn(w, h, ColourSpace::LinRec709, |_, _| [BACKGROUND; 3]);
    for (k, (label, img)) in tiles.iter().enumerate() {
        let (cx, cy) = (gap + (k % cols) * (cell + gap), gap + (k / cols) * (cell + label_h + gap));
        for y in 0..cell {
            for x in 0..cell {
                sheet.set(cx + x, cy + y, img.get(x, y));
            }
        }
        draw_text(&mut sheet, label, cx + scale, cy + cell + 2 * scale, scale, cell - 2 * scale);
    }
    Ok(sheet)
}

/// A square around B's extended mesh `points` (the ring), inside a `(w, h)` image:
/// `(x0, y0, side)`.
pub fn face_square(points: &[Vec2], (w, h): (usize, usize)) -> (usize, usize, usize) {
    let lo = points.iter().fold(Vec2::splat(f32::MAX), |a, b| a.min(*b));
    let hi = points.iter().fold(Vec2::splat(f32::MIN), |a, b| a.max(*b));
    let side = ((hi - lo).max_element().ceil() as usize).clamp(1, w.min(h));
    let c = (lo + hi) / 2.0;
    let place = |centre: f32, limit: usize| {
        (centre - side as f32 / 2.0).round().clamp(0.0, (limit - side) as f32) as usize
    };
    (place(c.x, w), place(c.y, h), side)
}

/// The `(x0, y0, side)` square of `img`, in linear Rec.709, resampled to `cell`².
pub fn tile(img: &Image, (x0, y0, side): (usize, usize, usize), cell: usize) -> Image {
    let crop = Image::from_fn(side, side, img.space, |x, y| img.get(x0 + x, y0 + y));
    resize(&converted(&crop, ColourSpace::LinRec709), cell, cell)
}

/// Draws `text` (upper-cased, unknown characters as `?`) at `(x, y)`, each font pixel
/// `scale`² pixels, clipped to `max_w`.
fn draw_text(img: &mut Image, text: &str, x: usize, y: usize, scale: usize, max_w: usize) {
    let advance = 6 * scale;
    for (i, ch) in text.chars().enumerate() {
        let gx = x + i * advance;
        if (i + 1) * advance > max_w + scale {
            break;
        }
        let rows = glyph(ch.to_ascii_uppercase());
        for (r, bits) in rows.iter().enumerate() {
            for c in 0..5 {
                if bits & (0b10000 >> c) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let (px, py) = (gx + c * scale + dx, y + r * scale + dy);
                        if px < img.width() && py < img.height() {
                            img.set(px, py, [TEXT; 3]);
                        }
                    }
                }
            }
        }
    }
}

/// A 5×7 glyph, one row per byte (bit 4 = leftmost column).
fn glyph(c: char) -> [u8; 7] {
    match c {
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '_' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '/' => [0x01, 0x02, 0x02, 0x04, 0x08, 0x08, 0x10],
        '+' => [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00],
        ' ' => [0x00; 7],
        _ => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04],
    }
}

/// The label of a style file: its name without `.style.exr` / `.exr`.
pub fn label_of(path: &Path) -> String {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let lower = name.to_ascii_lowercase();
    for ext in [".style.exr", ".exr"] {
        if lower.ends_with(ext) {
            return name[..name.len() - ext.len()].to_string();
        }
    }
    name
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_and_text() {
        assert_eq!(label_of(Path::new("/looks/Evening-2.style.exr")), "Evening-2");
        assert_eq!(label_of(Path::new("red.exr")), "red");
        let mut img = Image::new(40, 10, ColourSpace::LinRec709);
        draw_text(&mut img, "hi", 1, 1, 1, 38);
        let lit = img.pixels().iter().filter(|p| p[0] == TEXT).count();
        // H has 17 lit pixels, I has 11.
        assert_eq!(lit, 17 + 11);
    }
}
