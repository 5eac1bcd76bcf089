//! Pixel plumbing between host images and the core's [`Image`]: reading rows through
//! `rowBytes` (negative strides and bounds that do not start at 0 included),
//! unpremultiplying, mapping landmark files into a fetched image's pixel grid at the
//! render scale, and the final premultiply → mask mix written into the render window
//! only (openfx-misc `ofxsPremultMaskMixPix`).
//!
//! Core images are top-down (row 0 is the top row); OFX rows count up from the
//! bottom. Image row `r` of a host image with bounds `(x1, y1, x2, y2)` is OFX row
//! `y2 - 1 - r`.

use crate::ffi::{OfxRectD, OfxRectI};
use crate::host::{Components, HostImage};
use cosmetic::colour::ColourSpace;
use cosmetic::landmarks::Landmarks;
use cosmetic::Image;
use glam::Vec2;
use rayon::prelude::*;

/// Below this alpha a pixel is not unpremultiplied (its colour is kept as it is).
const ALPHA_EPS: f32 = 1e-6;

/// A read-only view of host pixels in OFX coordinates: `pixel(x, y)` as RGBA, with
/// zeros outside the bounds (the spec's "black and transparent").
pub trait PixelSource {
    fn bounds(&self) -> OfxRectI;
    fn rgba(&self, x: i32, y: i32) -> [f32; 4];
    /// `out[i] = rgba(x0 + i, y)`.
    fn rgba_row(&self, y: i32, x0: i32, out: &mut [[f32; 4]]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.rgba(x0 + i as i32, y);
        }
    }
}

impl PixelSource for HostImage {
    fn bounds(&self) -> OfxRectI {
        self.bounds
    }
    fn rgba(&self, x: i32, y: i32) -> [f32; 4] {
        if x < self.bounds.x1 || x >= self.bounds.x2 {
            return [0.0; 4];
        }
        let Some(row) = self.row(y) else { return [0.0; 4] };
        let n = self.components.count();
        let i = (x - self.bounds.x1) as usize * n;
        match self.components {
            Components::Rgba => [row[i], row[i + 1], row[i + 2], row[i + 3]],
            Components::Rgb => [row[i], row[i + 1], row[i + 2], 1.0],
            Components::Alpha => [row[i], row[i], row[i], row[i]],
        }
    }
    fn rgba_row(&self, y: i32, x0: i32, out: &mut [[f32; 4]]) {
        let Some(row) = self.row(y) else {
            out.fill([0.0; 4]);
            return;
        };
        let n = self.components.count();
        for (i, o) in out.iter_mut().enumerate() {
            let x = x0 + i as i32;
            if x < self.bounds.x1 || x >= self.bounds.x2 {
                *o = [0.0; 4];
                continue;
            }
            let p = &row[(x - self.bounds.x1) as usize * n..][..n];
            *o = match self.components {
                Components::Rgba => [p[0], p[1], p[2], p[3]],
                Components::Rgb => [p[0], p[1], p[2], 1.0],
                Components::Alpha => [p[0]; 4],
            };
        }
    }
}

/// Rows per band of the parallel row loops: `abort` is polled (on the calling
/// thread: the host's abort is asked from the render's own thread) once per band.
const BAND: usize = 32;

/// Reads `grid` (OFX pixel rectangle) of `img` into a top-down core image,
/// unpremultiplied when the image is premultiplied RGBA; alpha is attached when the
/// image has one. Rows in parallel; `abort` is polled once per band of rows; `None`
/// means aborted.
pub fn read_image(img: &HostImage, grid: OfxRectI, abort: &dyn Fn() -> bool) -> Option<Image> {
    let (w, h) = rect_size(grid);
    let has_alpha = img.components == Components::Rgba;
    let mut rgb = vec![[0.0f32; 3]; w * h];
    let mut alpha = vec![0.0f32; if has_alpha { w * h } else { 0 }];
    let row_of = |r: usize, rgb: &mut [[f32; 3]], alpha: &mut [f32]| {
        let y = grid.y2 - 1 - r as i32;
        for (i, x) in (grid.x1..grid.x2).enumerate() {
            let [cr, cg, cb, a] = img.rgba(x, y);
            rgb[i] =
                if img.premultiplied && has_alpha { unpremultiply([cr, cg, cb], a) } else { [cr, cg, cb] };
            if has_alpha {
                alpha[i] = a;
            }
        }
    };
    if w > 0 {
        // Bands of rows: RGB and (when present) alpha, the same rows of both.
        let mut alpha_bands = alpha.chunks_mut(w * BAND);
        for (band, rgb) in rgb.chunks_mut(w * BAND).enumerate() {
            if abort() {
                return None;
            }
            let rows = rgb.par_chunks_mut(w).enumerate();
            match alpha_bands.next() {
                Some(al) => {
                    rows.zip(al.par_chunks_mut(w)).for_each(|((r, px), al)| row_of(band * BAND + r, px, al))
                }
                None => rows.for_each(|(r, px)| row_of(band * BAND + r, px, &mut [])),
            }
        }
    }
    let mut out = Image::from_rgb(w, h, rgb, ColourSpace::LinRec709).ok()?;
    if has_alpha {
        out.set_alpha(Some(alpha)).ok()?;
    }
    Some(out)
}

/// Adds `grid` of `img` as the host gave it (layout, premultiplication, raw float
/// bits row by row; pixels of `grid` outside the image count as absent) to `d`: what
/// [`read_image`] of the same grid depends on. Each row is digested on its own (in
/// parallel), and the row digests in order, so the result does not depend on threads.
pub fn digest_image(d: &mut crate::cache::Digest, img: &HostImage, grid: OfxRectI) {
    d.u64(img.components.count() as u64).u64(img.premultiplied as u64);
    for v in [grid.x1, grid.y1, grid.x2, grid.y2, img.bounds.x1, img.bounds.y1, img.bounds.x2, img.bounds.y2]
    {
        d.u64(v as u32 as u64);
    }
    let span = intersect(grid, img.bounds);
    let n = img.components.count();
    let rows: Vec<Option<u64>> = (span.y1..span.y2.max(span.y1))
        .into_par_iter()
        .map(|y| {
            img.row(y).map(|row| {
                let from = (span.x1 - img.bounds.x1) as usize * n;
                let to = (span.x2 - img.bounds.x1) as usize * n;
                crate::cache::Digest::default().floats(&row[from..to]).finish()
            })
        })
        .collect();
    for r in rows.into_iter().flatten() {
        d.u64(r);
    }
}

#[inline]
pub fn unpremultiply(p: [f32; 3], a: f32) -> [f32; 3] {
    if a > ALPHA_EPS {
        [p[0] / a, p[1] / a, p[2] / a]
    } else {
        p
    }
}

/// Width and height of a pixel rectangle (0 when empty or inverted).
pub fn rect_size(r: OfxRectI) -> (usize, usize) {
    ((r.x2 as i64 - r.x1 as i64).max(0) as usize, (r.y2 as i64 - r.y1 as i64).max(0) as usize)
}

pub fn intersect(a: OfxRectI, b: OfxRectI) -> OfxRectI {
    let r = OfxRectI { x1: a.x1.max(b.x1), y1: a.y1.max(b.y1), x2: a.x2.min(b.x2), y2: a.y2.min(b.y2) };
    if r.x2 <= r.x1 || r.y2 <= r.y1 {
        OfxRectI { x1: r.x1, y1: r.y1, x2: r.x1, y2: r.y1 }
    } else {
        r
    }
}

/// Maps landmarks read from a file (0-based pixel centres, origin at the top-left of
/// the clip's full-resolution frame `rod`) into the top-down pixel grid of a fetched
/// image with bounds `grid` at render scale `scale`.
///
/// File pixel `(lx, ly)` has its centre at canonical `(rod.x1 + lx + ½, rod.y2 − ly − ½)`;
/// at scale `s` that is pixel coordinate `s·X`, and the grid's column/row of a pixel
/// coordinate `P` is `P.x − x1 − ½` / `y2 − P.y − ½`.
pub fn map_landmarks(lm: &Landmarks, rod: OfxRectD, scale: (f64, f64), grid: OfxRectI) -> Landmarks {
    lm.map(|p| {
        let cx = rod.x1 + p.x as f64 + 0.5;
        let cy = rod.y2 - p.y as f64 - 0.5;
        let col = cx * scale.0 - grid.x1 as f64 - 0.5;
        let row = grid.y2 as f64 - cy * scale.1 - 0.5;
        Vec2::new(col as f32, row as f32)
    })
}

/// What to write into the output for one pixel: `source` is the Source pixel as the
/// host gave it (premultiplied or not), `result` the core's unpremultiplied RGB,
/// `mask` the mask value (1 without a Mask clip).
#[inline]
pub fn premult_mask_mix(source: [f32; 4], premultiplied: bool, result: [f32; 3], mask: f32) -> [f32; 4] {
    let a = source[3];
    let k = if premultiplied { a } else { 1.0 };
    let mut out = source;
    for c in 0..3 {
        let v = result[c] * k;
        out[c] = source[c] + (v - source[c]) * mask;
    }
    out
}

/// Writes RGBA pixels into `out` for every pixel of `window ∩ out.bounds`, nothing
/// else: `f(y, x0, px)` fills `px[i]` with the pixel at `(x0 + i, y)`. Rows in
/// parallel; polls `abort` once per band of rows; returns false when aborted.
pub fn write_window(
    out: &mut HostImage,
    window: OfxRectI,
    abort: &dyn Fn() -> bool,
    f: impl Fn(i32, i32, &mut [[f32; 4]]) + Sync,
) -> bool {
    let win = intersect(window, out.bounds);
    let comps = out.components;
    let n = comps.count();
    let width = (win.x2 - win.x1).max(0) as usize;
    let from = (win.x1 - out.bounds.x1).max(0) as usize * n;
    let mut y = win.y1;
    while y < win.y2 {
        if abort() {
            return false;
        }
        let next = (y + BAND as i32).min(win.y2);
        out.rows_mut(y..next).into_par_iter().for_each_init(
            || vec![[0.0f32; 4]; width],
            |px, (y, row)| {
                f(y, win.x1, px);
                for (o, p) in row[from..from + width * n].chunks_exact_mut(n).zip(px.iter()) {
                    match comps {
                        Components::Rgba => o.copy_from_slice(p),
                        Components::Rgb => o.copy_from_slice(&p[..3]),
                        Components::Alpha => o[0] = p[3],
                    }
                }
            },
        );
        y = next;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn premult_mask_mix_matches_definition() {
        // Full mask, premultiplied: result premultiplied by source alpha.
        assert_eq!(
            premult_mask_mix([0.25, 0.25, 0.25, 0.5], true, [1.0, 2.0, 0.0], 1.0),
            [0.5, 1.0, 0.0, 0.5]
        );
        // Zero mask: source untouched.
        assert_eq!(
            premult_mask_mix([0.25, 0.3, 0.1, 0.5], true, [9.0, 9.0, 9.0], 0.0),
            [0.25, 0.3, 0.1, 0.5]
        );
        // Half mask, not premultiplied.
        assert_eq!(premult_mask_mix([1.0, 1.0, 1.0, 1.0], false, [3.0, 1.0, 0.0], 0.5), [2.0, 1.0, 0.5, 1.0]);
        assert_eq!(unpremultiply([0.25, 0.5, 0.0], 0.5), [0.5, 1.0, 0.0]);
        assert_eq!(unpremultiply([0.25, 0.5, 0.0], 0.0), [0.25, 0.5, 0.0]);
    }

    #[test]
    fn landmarks_map_into_grid_at_scale() {
        let pts: Vec<Vec2> = (0..68).map(|i| Vec2::new(i as f32, 2.0 * i as f32)).collect();
        let lm = Landmarks::new(pts).unwrap();
        let rod = OfxRectD { x1: 0.0, y1: 0.0, x2: 200.0, y2: 200.0 };
        // Scale 1, grid = rod: identity.
        let full = map_landmarks(&lm, rod, (1.0, 1.0), OfxRectI { x1: 0, y1: 0, x2: 200, y2: 200 });
        assert_eq!(full.points()[5], Vec2::new(5.0, 10.0));
        // Grid offset: bounds starting at (10, 20), top at 190 → shifted.
        let off = map_landmarks(&lm, rod, (1.0, 1.0), OfxRectI { x1: 10, y1: 20, x2: 150, y2: 190 });
        assert_eq!(off.points()[5], Vec2::new(-5.0, 0.0));
        // Half scale: full-res pixels 0 and 1 meet in half-res pixel 0 (full-res 0.5 → 0),
        // so full-res 1 → 0.25 and 2 → 0.75.
        let half = map_landmarks(&lm, rod, (0.5, 0.5), OfxRectI { x1: 0, y1: 0, x2: 100, y2: 100 });
        assert_eq!(half.points()[1], Vec2::new(0.25, 0.75));
    }

    #[test]
    fn intersect_empty() {
        let a = OfxRectI { x1: 0, y1: 0, x2: 10, y2: 10 };
        let b = OfxRectI { x1: 20, y1: 20, x2: 30, y2: 30 };
        assert_eq!(rect_size(intersect(a, b)), (0, 0));
        assert_eq!(
            intersect(a, OfxRectI { x1: 5, y1: -5, x2: 50, y2: 5 }),
            OfxRectI { x1: 5, y1: 0, x2: 10, y2: 5 }
        );
    }
}
