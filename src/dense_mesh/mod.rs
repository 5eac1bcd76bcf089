//! The dense warp mesh (`--mesh dense`, issue 8): the 468 points of the detected Face
//! Mesh drive the piecewise-affine warp A→B instead of the 68 landmarks (DESIGN.md
//! "Landmarks, regions, warp": "the dense mesh can drive the warp").
//!
//! The point set is the 468 mesh points followed by the forehead/temple points and
//! the ring of the 68-point extended mesh ([`crate::mesh::extend`], from the face's 68
//! landmarks), so the warp covers exactly what the 68-point warp covers and pixels
//! between the dense mesh and the ring still blend smoothly. Its one triangulation is
//! the Delaunay triangulation of the canonical point set ([`canonical::CANONICAL_DENSE`]
//! with the canonical extension), trimmed to the ring, computed once per process as
//! [`crate::mesh::triangles`] is. A face's dense mesh is refused when more than a few
//! % of its area is folded against that orientation.

pub mod canonical;

use crate::error::{Error, Result};
use crate::landmarks::Landmarks;
use crate::mesh::{canonical_extended, delaunay, extend, point_in_polygon, ring_indices, signed_area};
use crate::mesh::{FOREHEAD_START, N_EXTENDED, RING_START};
use canonical::CANONICAL_DENSE;
use glam::Vec2;
use std::path::Path;
use std::sync::OnceLock;

/// Points of the Face Mesh.
pub const N_DENSE: usize = 468;
/// Points of the dense warp set: the mesh, then the 68-point mesh's extension.
pub const N_POINTS: usize = N_DENSE + N_EXTENDED - FOREHEAD_START;

/// Largest folded share of the mesh area a face may have: twice the 68-point mesh's
/// 3 % ([`crate::mesh::FaceMesh`]), because the Face Mesh is a 3-D surface whose
/// projection folds at the silhouette of a turned face (face-oval vertices such as 234
/// crossing the cheek vertices 116, 123: 3.0 % on synthetic case c06's B), where the
/// 68 points follow the silhouette instead. The warp takes the first triangle of a
/// folded pixel, as it does for the 68-point mesh.
const FOLD_TOLERANCE: f32 = 0.06;

/// The Face Mesh's eye contours (subject's right, left) and inner-lip contour: each
/// from one corner along the lower lid or lip to the other corner and back along the
/// upper one (the contours `src/detect/mesh68.rs` takes its eye and inner-lip points
/// from; corners 33/133, 362/263, 78/308). A blink or a closed mouth legitimately
/// collapses triangles within one contour, so they are not checked for folds (as
/// [`crate::mesh::FaceMesh`] does for the 68 points).
const CONTOURS: [&[usize]; 3] = [
    &[33, 7, 163, 144, 145, 153, 154, 155, 133, 173, 157, 158, 159, 160, 161, 246],
    &[362, 382, 381, 380, 374, 373, 390, 249, 263, 466, 388, 387, 386, 385, 384, 398],
    &[78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308, 415, 310, 311, 312, 13, 82, 81, 80, 191],
];

/// Whether all three corners of `t` lie on one contour of [`CONTOURS`].
fn collapsible(t: &[usize; 3]) -> bool {
    CONTOURS.iter().any(|c| t.iter().all(|i| c.contains(i)))
}

/// How a point of the dense warp set is named in messages.
fn point_name(i: usize) -> String {
    if i < N_DENSE {
        format!("mesh {i}")
    } else {
        format!("extension {}", i - N_DENSE + FOREHEAD_START)
    }
}

/// The dense warp point set of a face: its 468 mesh points and the extension of its 68
/// landmarks.
pub fn combine(dense: &[Vec2], landmarks: &[Vec2]) -> Vec<Vec2> {
    debug_assert_eq!(dense.len(), N_DENSE);
    let mut out = dense.to_vec();
    out.extend_from_slice(&extend(landmarks)[FOREHEAD_START..]);
    out
}

/// The canonical dense warp point set, in the unit frame of the canonical face.
pub fn canonical_points() -> &'static [Vec2] {
    static C: OnceLock<Vec<Vec2>> = OnceLock::new();
    C.get_or_init(|| {
        let mut p: Vec<Vec2> = CANONICAL_DENSE.iter().map(|q| Vec2::new(q[0], q[1])).collect();
        p.extend_from_slice(&canonical_extended()[FOREHEAD_START..]);
        p
    })
}

/// Index of the first ring point in the dense warp set.
const DENSE_RING_START: usize = N_DENSE + RING_START - FOREHEAD_START;

/// The fixed triangulation of the dense warp set, every triangle positive
/// ([`signed_area`]) in the canonical shape.
pub fn triangles() -> &'static [[usize; 3]] {
    static T: OnceLock<Vec<[usize; 3]>> = OnceLock::new();
    T.get_or_init(|| {
        let pts = canonical_points();
        let ring: Vec<Vec2> =
            ring_indices().iter().map(|&i| pts[i - RING_START + DENSE_RING_START]).collect();
        delaunay(pts)
            .into_iter()
            .filter(|t| point_in_polygon((pts[t[0]] + pts[t[1]] + pts[t[2]]) / 3.0, &ring))
            .map(|t| if signed_area(pts[t[0]], pts[t[1]], pts[t[2]]) < 0.0 { [t[0], t[2], t[1]] } else { t })
            .collect()
    })
}

/// A face's dense warp points, checked against the canonical orientation.
#[derive(Clone, Debug)]
pub struct DenseMesh {
    pub points: Vec<Vec2>,
}

impl DenseMesh {
    /// The dense warp set of a face from its 468 mesh points and its 68 landmarks;
    /// refuses a wrong point count and folded or degenerate meshes (`path` names the
    /// face in errors).
    pub fn new(dense: &[Vec2], landmarks: &Landmarks, path: &Path) -> Result<DenseMesh> {
        if dense.len() != N_DENSE || dense.iter().any(|p| !p.is_finite()) {
            return Err(Error::landmarks(
                path,
                format!("the dense mesh has {} points (finite ones needed: {N_DENSE})", dense.len()),
            ));
        }
        let points = combine(dense, landmarks.points());
        let (mut total, mut folded) = (0.0f32, 0.0f32);
        let mut worst: Option<(f32, [usize; 3])> = None;
        for t in triangles() {
            let a = signed_area(points[t[0]], points[t[1]], points[t[2]]);
            total += a.abs();
            if a >= 0.0 || collapsible(t) {
                continue;
            }
            folded -= a;
            if worst.is_none_or(|(w, _)| -a > w) {
                worst = Some((-a, *t));
            }
        }
        let iod = landmarks.iod();
        if total.is_nan() || total <= 1e-3 * iod * iod || folded > FOLD_TOLERANCE * total {
            let at = worst.map(|(_, t)| t.map(point_name).join(", ")).unwrap_or_default();
            return Err(Error::landmarks(
                path,
                format!(
                    "the dense face mesh is folded ({:.1}% of its area; worst at the triangle of {at}) or \
                     degenerate: use --mesh 68",
                    100.0 * folded / total.max(1e-30)
                ),
            ));
        }
        Ok(DenseMesh { points })
    }
}

/// The dense meshes of A, A* and B (468 points each, in their images), for
/// [`crate::pipeline::Staged::warped_with_meshes`].
#[derive(Clone, Debug)]
pub struct DenseMeshes {
    pub before: Vec<Vec2>,
    pub after: Vec<Vec2>,
    pub target: Vec<Vec2>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::landmarks::canonical::CANONICAL_68;

    fn canonical_68() -> Landmarks {
        Landmarks::new(CANONICAL_68.iter().map(|q| Vec2::new(q[0], q[1])).collect()).unwrap()
    }

    #[test]
    fn triangulation_covers_the_ring_and_uses_every_point() {
        let pts = canonical_points();
        let tris = triangles();
        assert_eq!(pts.len(), N_POINTS);
        assert!(tris.len() > 2 * N_DENSE, "{} triangles", tris.len());
        assert!(tris.iter().all(|t| signed_area(pts[t[0]], pts[t[1]], pts[t[2]]) > 0.0));
        let area: f32 = tris.iter().map(|t| 0.5 * signed_area(pts[t[0]], pts[t[1]], pts[t[2]])).sum();
        let ring: Vec<Vec2> = (DENSE_RING_START..N_POINTS).map(|i| pts[i]).collect();
        let ring_area: f32 =
            (0..ring.len()).map(|i| 0.5 * ring[i].perp_dot(ring[(i + 1) % ring.len()])).sum();
        assert!((area - ring_area.abs()).abs() < 0.02 * area, "{area} vs {ring_area}");
        for i in 0..N_POINTS {
            assert!(tris.iter().any(|t| t.contains(&i)), "point {i} unused");
        }
    }

    #[test]
    fn contours_lie_on_the_eyes_and_the_inner_lips_of_the_canonical_face() {
        // Within 0.04 of the canonical face's own eye (36–41, 42–47) and inner-lip
        // (60–67) points: the contour lists name those features.
        for (contour, group) in CONTOURS.iter().zip([36..42, 42..48, 60..68]) {
            for &i in contour.iter() {
                let p = Vec2::from(CANONICAL_DENSE[i]);
                let d =
                    group.clone().map(|j| p.distance(Vec2::from(CANONICAL_68[j]))).fold(f32::MAX, f32::min);
                assert!(d < 0.04, "mesh {i}: {d}");
            }
        }
    }

    #[test]
    fn canonical_mesh_is_accepted_and_a_mirrored_one_refused() {
        let dense: Vec<Vec2> = CANONICAL_DENSE.iter().map(|q| Vec2::new(q[0], q[1]) * 300.0).collect();
        let lm = canonical_68().map(|p| p * 300.0);
        let m = DenseMesh::new(&dense, &lm, Path::new("face")).unwrap();
        assert_eq!(m.points.len(), N_POINTS);
        // The dense points mirrored left-right against unmirrored 68 points: folded.
        let mirrored: Vec<Vec2> = dense.iter().map(|p| Vec2::new(300.0 - p.x, p.y)).collect();
        let e = DenseMesh::new(&mirrored, &lm, Path::new("face")).unwrap_err().to_string();
        assert!(e.contains("folded") && e.contains("face"), "{e}");
        let e = DenseMesh::new(&dense[..100], &lm, Path::new("face")).unwrap_err().to_string();
        assert!(e.contains("468"), "{e}");
    }

    #[test]
    fn dense_warp_of_a_mesh_onto_itself_is_the_identity_and_covers_the_ring() {
        let pts: Vec<Vec2> = canonical_points().iter().map(|p| *p * 200.0).collect();
        let warp = crate::warp::Warp::with_triangles(triangles(), &pts, &pts, 200, 200);
        let ext: Vec<Vec2> = canonical_extended().iter().map(|p| *p * 200.0).collect();
        let warp68 = crate::warp::Warp::new(&ext, &ext, 200, 200);
        let (mut covered, mut differ) = (0, 0);
        for y in 0..200 {
            for x in 0..200 {
                if let Some(s) = warp.source_of(x, y) {
                    assert!(s.distance(Vec2::new(x as f32, y as f32)) < 1e-3, "({x}, {y}) -> {s}");
                    covered += 1;
                }
                differ += (warp.covers(x, y) != warp68.covers(x, y)) as usize;
            }
        }
        assert!(covered > 15_000, "{covered} pixels covered");
        assert!(differ * 100 < covered, "coverage differs from the 68-point mesh's at {differ} pixels");
    }
}
