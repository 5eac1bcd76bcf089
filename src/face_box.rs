//! The face's box in a plate: run the per-pixel work on a crop of B around its face and
//! paste the result back (DESIGN.md "Warp": "pixels outside the face mesh keep B
//! unchanged", and the pipeline returns B's own values there bit for bit). A 4K plate
//! whose face covers a third of the frame then costs a third.
//!
//! The box is the extended mesh's bounding box (the ring around the face) grown by a
//! margin that covers the support of every filter whose output reaches the face: the
//! illumination ratio's low-pass (σ = `illumination_sigma` · IOD, 3σ), the masks'
//! feathering and the specular window (both well under one IOD). Filters see the crop's
//! border instead of the plate's only where their weights inside the face are
//! negligible, so the result agrees with the whole-frame computation to rounding
//! (measured: `tests/style.rs`, `style_agrees_with_transfer_on_the_synthetic_cases`).

use crate::error::Result;
use crate::image::Image;
use crate::mesh::FaceMesh;
use crate::pipeline::{Face, Params};
use glam::Vec2;
use std::path::Path;

/// A rectangle of a plate, pixels: `[x0, x0 + width) × [y0, y0 + height)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FaceBox {
    pub x0: usize,
    pub y0: usize,
    pub width: usize,
    pub height: usize,
}

impl FaceBox {
    /// The box around `target`'s extended mesh, grown by the filters' reach, inside the image.
    pub fn around(target: &Face, params: &Params) -> Result<FaceBox> {
        let mesh = FaceMesh::new(&target.landmarks, Path::new("target landmarks (B)"))?;
        let (w, h) = target.image.dimensions();
        // 3σ of the illumination ratio's low-pass (DESIGN.md "Cover": S is low-pass
        // luminance), at least one IOD for the masks' feathers and the specular window.
        let margin = (3.0 * params.illumination_sigma).max(1.0) * target.landmarks.iod();
        let lo = mesh.points.iter().fold(Vec2::splat(f32::MAX), |a, b| a.min(*b)) - Vec2::splat(margin);
        let hi = mesh.points.iter().fold(Vec2::splat(f32::MIN), |a, b| a.max(*b)) + Vec2::splat(margin);
        let clip = |v: f32, n: usize| v.clamp(0.0, n as f32) as usize;
        let (x0, y0) = (clip(lo.x.floor(), w), clip(lo.y.floor(), h));
        let (x1, y1) = (clip(hi.x.ceil() + 1.0, w).max(x0 + 1), clip(hi.y.ceil() + 1.0, h).max(y0 + 1));
        Ok(FaceBox { x0, y0, width: x1.min(w) - x0, height: y1.min(h) - y0 })
    }

    /// Whether the box is the whole `(w, h)` image.
    pub fn is_whole(&self, (w, h): (usize, usize)) -> bool {
        self.x0 == 0 && self.y0 == 0 && self.width == w && self.height == h
    }

    /// The box of `face`: its RGB (same colour space; no alpha, attributes or windows,
    /// which [`FaceBox::paste`] keeps from the plate) and its landmarks moved with it.
    pub fn crop(&self, face: &Face) -> Result<Face> {
        let img = &face.image;
        let part =
            Image::from_fn(self.width, self.height, img.space, |x, y| img.get(self.x0 + x, self.y0 + y));
        let origin = Vec2::new(self.x0 as f32, self.y0 as f32);
        Ok(Face { image: part, landmarks: face.landmarks.map(|p| p - origin) })
    }

    /// `plate` with the box's pixels replaced by `part`'s RGB (alpha, attributes and
    /// windows are the plate's), in the plate's own buffer.
    pub fn paste(&self, plate: Image, part: &Image) -> Image {
        let mut out = plate;
        let w = out.width();
        for y in 0..self.height {
            let row = (self.y0 + y) * w + self.x0;
            out.pixels_mut()[row..row + self.width]
                .copy_from_slice(&part.pixels()[y * self.width..(y + 1) * self.width]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;
    use crate::landmarks::canonical::CANONICAL_68;
    use crate::landmarks::Landmarks;

    fn face(w: usize, h: usize, scale: f32, at: Vec2) -> Face {
        let lm = Landmarks::new(CANONICAL_68.iter().map(|p| Vec2::new(p[0], p[1]) * scale + at).collect())
            .unwrap();
        let image = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| [x as f32, y as f32, 1.0]);
        Face { image, landmarks: lm }
    }

    #[test]
    fn the_box_holds_the_mesh_and_the_margin_and_round_trips() {
        let f = face(4000, 2000, 600.0, Vec2::new(1700.0, 500.0));
        let p = Params::default();
        let b = FaceBox::around(&f, &p).unwrap();
        assert!(!b.is_whole(f.image.dimensions()));
        let mesh = FaceMesh::new(&f.landmarks, Path::new("t")).unwrap();
        let m = f.landmarks.iod();
        for q in &mesh.points {
            let inside = |v: f32, lo: usize, n: usize, limit: usize| {
                (v - m >= lo as f32 || lo == 0) && (v + m <= (lo + n) as f32 || lo + n == limit)
            };
            assert!(inside(q.x, b.x0, b.width, 4000) && inside(q.y, b.y0, b.height, 2000), "{q} {b:?}");
        }
        let part = b.crop(&f).unwrap();
        assert_eq!(part.image.get(0, 0), f.image.get(b.x0, b.y0));
        assert_eq!(
            part.landmarks.points()[30] + Vec2::new(b.x0 as f32, b.y0 as f32),
            f.landmarks.points()[30]
        );
        assert_eq!(b.paste(f.image.clone(), &part.image), f.image);
        // A face filling the frame: the box is the whole image.
        let big = face(300, 300, 290.0, Vec2::new(5.0, 5.0));
        assert!(FaceBox::around(&big, &p).unwrap().is_whole((300, 300)));
    }
}
