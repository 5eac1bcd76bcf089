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

/// Below this alpha a pixel is not unpremultiplied (its colour is kept as it is).
const ALPHA_EPS: f32 = 1e-6;

/// A read-only view of host pixels in OFX coordinates: `pixel(x, y)` as RGBA, with
/// zeros outside the bounds (the spec's "black and transparent").
pub trait PixelSource {
    fn bounds(&self) -> OfxRectI;
    fn rgba(&self, x: i32, y: i32) -> [f32; 4];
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
}

/// Reads `grid` (OFX pixel rectangle) of `img` into a top-down core image,
/// unpremultiplied when the image is premultiplied RGBA; alpha is attached when the
/// image has one. `abort` is polled once per row; `None` means aborted.
pub fn read_image(img: &HostImage, grid: OfxRectI, abort: &dyn Fn() -> bool) -> Option<Image> {
    let (w, h) = rect_size(grid);
    let mut rgb = Vec::with_capacity(w * h);
    let has_alpha = img.components == Components::Rgba;
    let mut alpha = Vec::with_capacity(if has_alpha { w * h } else { 0 });
    for r in 0..h {
        if abort() {
            return None;
        }
        let y = grid.y2 - 1 - r as i32;
        for x in grid.x1..grid.x2 {
            let [cr, cg, cb, a] = img.rgba(x, y);
            let p =
                if img.premultiplied && has_alpha { unpremultiply([cr, cg, cb], a) } else { [cr, cg, cb] };
            rgb.push(p);
            if has_alpha {
                alpha.push(a);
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
/// [`read_image`] of the same grid depends on.
pub fn digest_image(d: &mut crate::cache::Digest, img: &HostImage, grid: OfxRectI) {
    d.u64(img.components.count() as u64).u64(img.premultiplied as u64);
    for v in [grid.x1, grid.y1, grid.x2, grid.y2, img.bounds.x1, img.bounds.y1, img.bounds.x2, img.bounds.y2]
    {
        d.u64(v as u32 as u64);
    }
    let span = intersect(grid, img.bounds);
    let n = img.components.count();
    for y in span.y1..span.y2 {
        if let Some(row) = img.row(y) {
            let from = (span.x1 - img.bounds.x1) as usize * n;
            let to = (span.x2 - img.bounds.x1) as usize * n;
            d.floats(&row[from..to]);
        }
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

/// Writes `f(x, y)` (RGBA) into `out` for every pixel of `window ∩ out.bounds`,
/// nothing else. Polls `abort` per row; returns false when aborted.
pub fn write_window(
    out: &mut HostImage,
    window: OfxRectI,
    abort: &dyn Fn() -> bool,
    mut f: impl FnMut(i32, i32) -> [f32; 4],
) -> bool {
    let win = intersect(window, out.bounds);
    let comps = out.components;
    let x1 = out.bounds.x1;
    for y in win.y1..win.y2 {
        if abort() {
            return false;
        }
        let Some(row) = out.row_mut(y) else { continue };
        for x in win.x1..win.x2 {
            let p = f(x, y);
            let i = (x - x1) as usize * comps.count();
            match comps {
                Components::Rgba => row[i..i + 4].copy_from_slice(&p),
                Components::Rgb => row[i..i + 3].copy_from_slice(&p[..3]),
                Components::Alpha => row[i] = p[3],
            }
        }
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
