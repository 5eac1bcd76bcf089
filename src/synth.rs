//! Procedural make-up looks painted onto a face in linear light, for the project's own
//! example data and tests (DESIGN.md: example data is public domain or made by the
//! project, "e.g. an A* made by painting a look onto a public-domain A").
//!
//! A look is a multiplicative tint per region (the Lambertian model the paper assumes)
//! plus an optional opaque paint share; regions come from [`crate::masks`].

use crate::colour::{converted, ColourSpace};
use crate::error::Result;
use crate::image::Image;
use crate::landmarks::Landmarks;
use crate::masks::{fill_polygon, region_masks};
use crate::mesh::FaceMesh;
use crate::warp::Warp;
use glam::Vec2;
use std::path::Path;

/// A make-up look: linear-light tints (multipliers) per region and a blush.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    pub lips: [f32; 3],
    pub eyes: [f32; 3],
    pub skin: [f32; 3],
    pub blush: [f32; 3],
}

impl Look {
    /// Red lips, mauve eye shadow, light warm foundation, rose blush.
    pub const EVENING: Look = Look {
        lips: [0.78, 0.28, 0.32],
        eyes: [0.62, 0.50, 0.70],
        skin: [1.04, 1.0, 0.97],
        blush: [1.08, 0.86, 0.88],
    };
    /// Subtle: pink lips, brown shadow.
    pub const NATURAL: Look = Look {
        lips: [0.95, 0.70, 0.74],
        eyes: [0.85, 0.78, 0.74],
        skin: [1.02, 1.0, 0.99],
        blush: [1.04, 0.95, 0.95],
    };
}

/// Paints `look` onto `face` (any colour space; the result is in the same space).
pub fn paint(face: &Image, landmarks: &Landmarks, look: &Look) -> Result<Image> {
    let lin = converted(face, ColourSpace::LinRec709);
    let (w, h) = lin.dimensions();
    let mesh = FaceMesh::new(landmarks, Path::new("landmarks"))?;
    let coverage = Warp::new(&mesh.points, &mesh.points, w, h).coverage();
    let iod = landmarks.iod();
    let m = region_masks(&mesh.points, &coverage, iod);
    // Blush: two soft disks on the cheeks, between the eye's outer corner and the mouth corner.
    let p = landmarks.points();
    let cheek =
        |a: usize, b: usize| (p[a] * 0.45 + p[b] * 0.55) + (p[a] - p[b]).normalize_or_zero().perp() * 0.0;
    let blush_r = 0.28 * iod;
    let disk = |c: Vec2| {
        let poly: Vec<Vec2> = (0..32)
            .map(|k| c + Vec2::from_angle(k as f32 * std::f32::consts::TAU / 32.0) * blush_r)
            .collect();
        crate::filter::gaussian_plane(&fill_polygon(w, h, &poly), 0.12 * iod)
    };
    let (b1, b2) = (disk(cheek(36, 48)), disk(cheek(45, 54)));
    let mut out = lin.clone();
    for (i, px) in out.pixels_mut().iter_mut().enumerate() {
        let (l, e, s) = (m.lips.data()[i], m.eyes.data()[i], m.skin.data()[i] + m.brows.data()[i]);
        let bl = (b1.data()[i] + b2.data()[i]).min(1.0) * m.skin.data()[i];
        let ex = 1.0 - m.excluded.data()[i];
        for k in 0..3 {
            let mut t = 1.0 + l * (look.lips[k] - 1.0);
            t *= 1.0 + e * (1.0 - l) * (look.eyes[k] - 1.0);
            t *= 1.0 + s * (look.skin[k] - 1.0);
            t *= 1.0 + bl * (look.blush[k] - 1.0);
            px[k] *= 1.0 + ex * (t - 1.0);
        }
    }
    Ok(converted(&out, face.space))
}
