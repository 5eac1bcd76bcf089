//! Automatic trimaps for brows and lashes from the 68 landmarks (DESIGN.md
//! "Pre-processing" 2).

use super::{TRIMAP_BG, TRIMAP_FG, TRIMAP_UNKNOWN};
use crate::image::Plane;
use crate::landmarks::{groups, Landmarks};
use glam::Vec2;

/// Which hair an automatic trimap covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HairRegion {
    Brows,
    Lashes,
    Both,
}

/// Distance from `p` to the polyline through `pts`.
pub(crate) fn polyline_distance(p: Vec2, pts: &[Vec2]) -> f32 {
    let mut best = f32::INFINITY;
    for s in pts.windows(2) {
        let (a, b) = (s[0], s[1]);
        let ab = b - a;
        let t = if ab.length_squared() > 0.0 {
            ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        best = best.min(p.distance(a + ab * t));
    }
    if pts.len() == 1 {
        best = p.distance(pts[0]);
    }
    best
}

/// Paints a band around a polyline into `out`: unknown within `half_band`, foreground
/// within `core` (0 = no core); a stronger label never gets overwritten.
fn paint_band(out: &mut Plane, pts: &[Vec2], half_band: f32, core: f32) {
    let (w, h) = (out.width(), out.height());
    let lo = pts.iter().fold(Vec2::splat(f32::INFINITY), |a, p| a.min(*p)) - half_band - 1.0;
    let hi = pts.iter().fold(Vec2::splat(f32::NEG_INFINITY), |a, p| a.max(*p)) + half_band + 1.0;
    let (x0, y0) = (lo.x.max(0.0) as usize, lo.y.max(0.0) as usize);
    let (x1, y1) = (
        (hi.x.max(0.0) as usize).min(w.saturating_sub(1)),
        (hi.y.max(0.0) as usize).min(h.saturating_sub(1)),
    );
    if w == 0 || h == 0 || x0 > x1 || y0 > y1 {
        return;
    }
    for y in y0..=y1 {
        for x in x0..=x1 {
            let d = polyline_distance(Vec2::new(x as f32, y as f32), pts);
            let v = if d <= core {
                TRIMAP_FG
            } else if d <= half_band {
                TRIMAP_UNKNOWN
            } else {
                continue;
            };
            if v > out.get(x, y) {
                out.set(x, y, v);
            }
        }
    }
}

/// A trimap for brows and/or lashes from the 68 landmarks (DESIGN.md
/// "Pre-processing" 2), values [`TRIMAP_BG`], [`TRIMAP_UNKNOWN`], [`TRIMAP_FG`].
/// Sizes are fractions of the inter-ocular distance `iod` (eye-centre distance):
///
/// * **Brows** (points 17–21, 22–26): in 300-W annotations the brow points follow
///   the brow's upper edge, so the brow's centre line is that polyline moved 0.05·iod
///   towards its eye. Unknown: within 0.15·iod of the centre line; foreground core:
///   within max(1 px, 0.02·iod).
/// * **Lashes** (eye points 36–47): the upper lid contour (36–39, 42–45), raised
///   0.015·iod because lashes grow upwards, gets an unknown band of 0.07·iod with a
///   foreground core (the lash line) of max(1 px, 0.01·iod); the lower lid
///   (39–41, 36 and 45–47, 42) an unknown band of 0.035·iod without a core.
pub fn auto_trimap(landmarks: &Landmarks, width: usize, height: usize, which: HairRegion) -> Plane {
    let mut out = Plane::filled(width, height, TRIMAP_BG);
    let iod = landmarks.iod().max(1.0);
    let p = landmarks.points();
    if matches!(which, HairRegion::Brows | HairRegion::Both) {
        for (brow, eye) in [(groups::BROW_R, groups::EYE_R), (groups::BROW_L, groups::EYE_L)] {
            let towards = landmarks.centroid(eye) - landmarks.centroid(brow.clone());
            let shift = towards.normalize_or_zero() * 0.05 * iod;
            let line: Vec<Vec2> = p[brow].iter().map(|q| *q + shift).collect();
            paint_band(&mut out, &line, 0.15 * iod, (0.02 * iod).max(1.0));
        }
    }
    if matches!(which, HairRegion::Lashes | HairRegion::Both) {
        for eye in [groups::EYE_R, groups::EYE_L] {
            let e = &p[eye];
            // Upwards = away from the lower lid: from the lower-lid mean to the upper-lid mean.
            let up = ((e[1] + e[2]) - (e[4] + e[5])).normalize_or_zero();
            let upper: Vec<Vec2> = e[0..4].iter().map(|q| *q + up * 0.015 * iod).collect();
            let lower = [e[3], e[4], e[5], e[0]];
            paint_band(&mut out, &lower, 0.035 * iod, 0.0);
            paint_band(&mut out, &upper, 0.07 * iod, (0.01 * iod).max(1.0));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::tests::template_landmarks;
    use super::*;

    #[test]
    fn auto_trimap_bands_follow_the_landmarks() {
        let lm = template_landmarks(200.0);
        let brows = auto_trimap(&lm, 200, 200, HairRegion::Brows);
        let lashes = auto_trimap(&lm, 200, 200, HairRegion::Lashes);
        let both = auto_trimap(&lm, 200, 200, HairRegion::Both);
        assert!(both.data().iter().all(|v| [0.0, 0.5, 1.0].contains(v)));
        let iod = lm.iod();
        let at = |p: &Plane, q: Vec2| p.get(q.x.round() as usize, q.y.round() as usize);
        // Just below the middle brow point (0.05·iod towards the eye) is brow core.
        let b = lm.points()[19];
        let e = lm.centroid(groups::EYE_R);
        let core = b + (e - lm.centroid(groups::BROW_R)).normalize() * 0.05 * iod;
        assert_eq!(at(&brows, core), 1.0);
        assert_eq!(at(&brows, b), 0.5);
        assert_eq!(at(&brows, e), 0.0, "eye centre is not brow");
        assert!(at(&lashes, lm.points()[37]) >= 0.5, "upper lid");
        assert_eq!(at(&lashes, lm.points()[37] - Vec2::Y * 0.05 * iod), 0.5, "lashes above the lid");
        assert_eq!(at(&lashes, lm.points()[19]), 0.0);
        assert_eq!(at(&lashes, lm.points()[30]), 0.0, "nose tip");
        // Both = the stronger label of the two.
        for ((x, y), z) in brows.data().iter().zip(lashes.data()).zip(both.data()) {
            assert_eq!(x.max(*y), *z);
        }
        let count = |p: &Plane, v: f32| p.data().iter().filter(|x| **x == v).count();
        assert!(count(&brows, 1.0) > 50 && count(&lashes, 1.0) > 20 && count(&lashes, 0.5) > 200);
    }
}
