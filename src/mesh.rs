//! The face mesh: the 68 landmarks extended with a forehead row and a ring around the
//! face (DESIGN.md "Landmarks, regions, warp": "extend the mesh with points above the
//! brows ... and a ring around the face"), and one fixed triangulation of that point
//! set, shared by every face.
//!
//! The triangulation is the Delaunay triangulation (Bowyer–Watson) of the *canonical*
//! extended shape, trimmed to the ring; it is computed once per process from the
//! committed canonical numbers, so it is the same for every face, frame and machine.
//! A face's mesh is valid when every triangle keeps the canonical orientation and a
//! non-negligible area; otherwise the landmarks are folded (swapped eyes, a jaw point
//! across the nose, collinear points) and the face is refused.

use crate::error::{Error, Result};
use crate::landmarks::{canonical::CANONICAL_68, Landmarks};
use glam::Vec2;
use std::path::Path;
use std::sync::OnceLock;

/// Brow indices that get a forehead point above them.
const BROWS: [usize; 10] = [17, 18, 19, 20, 21, 22, 23, 24, 25, 26];
/// Forehead height above the brows, as a fraction of nose-bridge (27) to chin (8).
const FOREHEAD: f32 = 0.40;
/// Temple points above jaw ends 0 and 16, same unit.
const TEMPLE: f32 = 0.22;
/// The ring's distance from the face outline, as a scale about the outline's centroid.
const RING_SCALE: f32 = 1.18;

/// Index of the first forehead point in the extended set.
pub const FOREHEAD_START: usize = 68;
/// Number of forehead and temple points.
pub const N_FOREHEAD: usize = BROWS.len() + 2;
/// Index of the first ring point.
pub const RING_START: usize = FOREHEAD_START + N_FOREHEAD;
/// Number of points of the face outline (and of the ring around it).
pub const N_OUTLINE: usize = 17 + N_FOREHEAD;
/// Number of points in the extended set.
pub const N_EXTENDED: usize = RING_START + N_OUTLINE;

/// The 68 points plus forehead/temples and the ring (DESIGN.md "Forehead").
pub fn extend(points: &[Vec2]) -> Vec<Vec2> {
    debug_assert_eq!(points.len(), 68);
    let up = (points[27] - points[8]).normalize_or_zero();
    let h = points[27].distance(points[8]);
    let mut out = points.to_vec();
    // Forehead: each brow point lifted along the face's vertical axis.
    out.extend(BROWS.iter().map(|&i| points[i] + up * (FOREHEAD * h)));
    out.push(points[0] + up * (TEMPLE * h));
    out.push(points[16] + up * (TEMPLE * h));
    let outline = outline_indices();
    let c = outline.iter().map(|&i| out[i]).sum::<Vec2>() / outline.len() as f32;
    let ring: Vec<Vec2> = outline.iter().map(|&i| c + (out[i] - c) * RING_SCALE).collect();
    out.extend(ring);
    out
}

/// Indices (into the extended set) of the closed face outline: jaw 0→16, right temple,
/// forehead right→left, left temple.
pub fn outline_indices() -> [usize; N_OUTLINE] {
    let mut o = [0usize; N_OUTLINE];
    for (k, slot) in o.iter_mut().enumerate().take(17) {
        *slot = k;
    }
    o[17] = FOREHEAD_START + BROWS.len() + 1; // above jaw 16
    for k in 0..BROWS.len() {
        o[18 + k] = FOREHEAD_START + BROWS.len() - 1 - k; // above 26 … 17
    }
    o[17 + N_FOREHEAD - 1] = FOREHEAD_START + BROWS.len(); // above jaw 0
    o
}

/// Indices of the ring polygon, in the same order as the outline.
pub fn ring_indices() -> [usize; N_OUTLINE] {
    std::array::from_fn(|k| RING_START + k)
}

/// The canonical extended shape, in the unit frame.
pub fn canonical_extended() -> &'static [Vec2] {
    static C: OnceLock<Vec<Vec2>> = OnceLock::new();
    C.get_or_init(|| {
        let p: Vec<Vec2> = CANONICAL_68.iter().map(|q| Vec2::new(q[0], q[1])).collect();
        extend(&p)
    })
}

/// The fixed triangulation of the extended point set (indices, canonical orientation
/// counter-clockwise in a y-down frame means positive [`signed_area`]).
pub fn triangles() -> &'static [[usize; 3]] {
    static T: OnceLock<Vec<[usize; 3]>> = OnceLock::new();
    T.get_or_init(|| {
        let pts = canonical_extended();
        let ring: Vec<Vec2> = ring_indices().iter().map(|&i| pts[i]).collect();
        delaunay(pts)
            .into_iter()
            .filter(|t| {
                let c = (pts[t[0]] + pts[t[1]] + pts[t[2]]) / 3.0;
                point_in_polygon(c, &ring)
            })
            .map(|t| if signed_area(pts[t[0]], pts[t[1]], pts[t[2]]) < 0.0 { [t[0], t[2], t[1]] } else { t })
            .collect()
    })
}

/// Twice the signed area of a triangle.
#[inline]
pub fn signed_area(a: Vec2, b: Vec2, c: Vec2) -> f32 {
    (b - a).perp_dot(c - a)
}

/// Even-odd point-in-polygon test.
pub fn point_in_polygon(p: Vec2, poly: &[Vec2]) -> bool {
    let mut inside = false;
    let n = poly.len();
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Bowyer–Watson Delaunay triangulation (Bowyer 1981; Watson 1981), in f64.
pub(crate) fn delaunay(points: &[Vec2]) -> Vec<[usize; 3]> {
    let pts: Vec<[f64; 2]> = points.iter().map(|p| [p.x as f64, p.y as f64]).collect();
    let n = pts.len();
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in &pts {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let d = (hi[0] - lo[0]).max(hi[1] - lo[1]) * 20.0;
    let mid = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let mut all = pts.clone();
    all.push([mid[0] - d, mid[1] - d]);
    all.push([mid[0] + d, mid[1] - d]);
    all.push([mid[0], mid[1] + d]);
    let mut tris: Vec<[usize; 3]> = vec![[n, n + 1, n + 2]];
    let circum = |t: &[usize; 3], p: [f64; 2]| -> bool {
        let [a, b, c] = [all[t[0]], all[t[1]], all[t[2]]];
        let (ax, ay, bx, by, cx, cy) =
            (a[0] - p[0], a[1] - p[1], b[0] - p[0], b[1] - p[1], c[0] - p[0], c[1] - p[1]);
        let det = (ax * ax + ay * ay) * (bx * cy - cx * by) - (bx * bx + by * by) * (ax * cy - cx * ay)
            + (cx * cx + cy * cy) * (ax * by - bx * ay);
        let orient = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if orient > 0.0 {
            det > 0.0
        } else {
            det < 0.0
        }
    };
    for (i, p) in pts.iter().enumerate() {
        let (bad, good): (Vec<[usize; 3]>, Vec<[usize; 3]>) = tris.iter().partition(|t| circum(t, *p));
        let mut edges: Vec<[usize; 2]> = Vec::new();
        for t in &bad {
            for e in [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]] {
                let shared = bad.iter().filter(|u| u.contains(&e[0]) && u.contains(&e[1])).count() > 1;
                if !shared {
                    edges.push(e);
                }
            }
        }
        tris = good;
        tris.extend(edges.into_iter().map(|e| [e[0], e[1], i]));
    }
    tris.retain(|t| t.iter().all(|&v| v < n));
    tris.sort_unstable();
    tris
}

/// Triangles whose corners all lie on the inner lips or on one eye's contour: a closed
/// mouth or a blink legitimately collapses them, so they are not checked for folds.
fn collapsible(t: &[usize; 3]) -> bool {
    let within = |r: std::ops::Range<usize>| t.iter().all(|i| r.contains(i));
    within(60..68)
        || within(36..42)
        || within(42..48)
        || within(48..68) && t.iter().filter(|&&i| i >= 60).count() >= 2
}

/// Largest folded share of the mesh area a face may have.
const FOLD_TOLERANCE: f32 = 0.03;

/// A face's extended mesh, checked against the canonical orientation.
#[derive(Clone, Debug)]
pub struct FaceMesh {
    pub points: Vec<Vec2>,
}

impl FaceMesh {
    /// Extends the landmarks and refuses folded or degenerate meshes; `path` names the
    /// landmark file in errors.
    pub fn new(landmarks: &Landmarks, path: &Path) -> Result<FaceMesh> {
        let points = extend(landmarks.points());
        let iod = landmarks.iod();
        if iod.is_nan() || iod < 4.0 {
            return Err(Error::landmarks(
                path,
                format!("the eyes are {iod:.1} px apart: the face is too small or the points are collapsed"),
            ));
        }
        // The face must not be mirrored: subject's right eye on the image left of the left
        // eye as seen along the face's up axis (chin → nose bridge), jaw the same way.
        let p = landmarks.points();
        let across = landmarks.centroid(crate::landmarks::groups::EYE_L)
            - landmarks.centroid(crate::landmarks::groups::EYE_R);
        let up = p[27] - p[8];
        if across.perp_dot(up) >= 0.0 || (p[16] - p[0]).dot(across) <= 0.0 {
            return Err(Error::landmarks(
                path,
                "the eyes or jaw are swapped (a mirrored face): points 36-41 are the subject's right eye, \
                 on the image left, and the jaw runs 0 (image left) to 16",
            ));
        }
        if (p[57] - p[27]).dot(up) >= 0.0 {
            return Err(Error::landmarks(path, "the mouth (points 48-67) is not below the nose bridge (27)"));
        }
        // Thin triangles may flip on real faces (an eye corner close to the jaw line) and
        // the warp copes with a small fold; a folded mesh beyond a few % of the face's
        // area, or a degenerate one, means wrong landmarks.
        let mut total = 0.0f32;
        let mut folded = 0.0f32;
        let mut worst: Option<(f32, [usize; 3])> = None;
        for t in triangles() {
            let a = signed_area(points[t[0]], points[t[1]], points[t[2]]);
            total += a.abs();
            if collapsible(t) || a > 0.0 {
                continue;
            }
            folded += -a;
            if worst.is_none_or(|(w, _)| -a > w) {
                worst = Some((-a, *t));
            }
        }
        if total.is_nan() || total <= 1e-3 * iod * iod || folded > FOLD_TOLERANCE * total {
            let names = worst
                .map(|(_, t)| {
                    t.iter()
                        .map(|&i| if i < 68 { format!("{i}") } else { format!("extension {i}") })
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .unwrap_or_default();
            return Err(Error::landmarks(
                path,
                format!(
                    "the face mesh is folded ({:.1}% of its area; worst at the triangle of points {names}): \
                     check the landmark order (iBUG 300-W) and that the points belong to this image",
                    100.0 * folded / total.max(1e-30)
                ),
            ));
        }
        Ok(FaceMesh { points })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangulation_covers_ring_and_is_positive() {
        let pts = canonical_extended();
        let tris = triangles();
        assert!(tris.len() > 150, "{} triangles", tris.len());
        let area: f32 = tris.iter().map(|t| 0.5 * signed_area(pts[t[0]], pts[t[1]], pts[t[2]])).sum();
        let ring: Vec<Vec2> = ring_indices().iter().map(|&i| pts[i]).collect();
        let mut ring_area = 0.0;
        for i in 0..ring.len() {
            ring_area += 0.5 * ring[i].perp_dot(ring[(i + 1) % ring.len()]);
        }
        assert!((area - ring_area.abs()).abs() < 0.02 * area, "{area} vs {ring_area}");
        assert!(tris.iter().all(|t| signed_area(pts[t[0]], pts[t[1]], pts[t[2]]) > 0.0));
        // Every point is used.
        for i in 0..N_EXTENDED {
            assert!(tris.iter().any(|t| t.contains(&i)), "point {i} unused");
        }
    }

    #[test]
    fn canonical_is_symmetric() {
        for i in 0..68 {
            let p = CANONICAL_68[i];
            let q = CANONICAL_68[crate::landmarks::mirror_index(i)];
            assert!((p[0] + q[0] - 1.0).abs() < 1e-5 && (p[1] - q[1]).abs() < 1e-5, "{i}");
        }
    }
}
