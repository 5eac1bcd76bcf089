//! The project's 468 → 68 table: how the Face Mesh vertices give each point of the iBUG
//! 300-W layout ([`crate::landmarks::groups`]).
//!
//! [`MESH_TO_68`] (generated into `mesh68/table.rs` by `scripts/fit-mesh68.py`) gives each
//! iBUG point as an affine combination (weights summing to 1) of 6 (inner points) or 8
//! (jaw) nearby mesh vertices, fitted by ridge least squares to dlib's points on
//! `shared/data/faces/` and checked leave-one-face-out (the script's docstring gives the
//! model and how K and the ridge were chosen), on the meshes the detector makes (final
//! pass with its mirror, [`super::mirror`]). Mean inner-51 error, leave-one-out, 3.36 %
//! of the IOD (worst face 4.78 %), fitted 2.67 % (worst 3.73 %); jaw 10.9 %; the seed
//! below: 5.3 % and 25.6 %. The seed also sat 2.0 px too high on average, which the fit
//! removes. [`SEED_68`] is the
//! single-vertex table it replaced, chosen from the mesh's topology:
//! - Eyes (36–47): the mesh's eye contours. Corners are the contour's ends (33, 133 for
//!   the subject's right eye; 362, 263 for the left); the two upper and two lower lid
//!   points are the contour vertices at about ⅓ and ⅔ of the way between the corners
//!   (160, 158 / 153, 144 and 385, 387 / 373, 380), as iBUG places them.
//! - Brows (17–26): the upper brow contour (70, 63, 105, 66, 107 outer → inner on the
//!   right; 336, 296, 334, 293, 300 inner → outer on the left), five of its vertices
//!   spread from the tail to the head of the brow.
//! - Nose (27–35): the midline vertices from the bridge between the eyes to the tip
//!   (168, 197, 5, 4) for the bridge 27–30; the lower edge 31–35 from the right alar
//!   crease through the columella base (2) to the left crease.
//! - Lips (48–67): the outer and inner lip contours, corners at their ends (61/291
//!   outer, 78/308 inner), 0/17 and 13/14 at the midline, the others at the cupid's-bow
//!   peaks and the matching lower-lip positions.
//! - Jaw (0–16): vertices of the face-oval contour, from the right temple at eye height
//!   (127) down through the chin (152) to the left (356), spaced along the oval as the
//!   17 iBUG jaw points are. The mesh is a 3-D surface: on a turned face its oval
//!   vertices are not the silhouette dlib follows, so the jaw is reported separately.

mod table;
use glam::Vec2;
pub use table::MESH_TO_68;

/// The topology seed: one Face Mesh vertex per iBUG 300-W point, in iBUG order, chosen as
/// described above. [`MESH_TO_68`] replaces it with fitted weights; `scripts/fit-mesh68.py`
/// reports both against dlib's points.
pub const SEED_68: [usize; 68] = [
    // Jaw 0–16 (subject's right → chin → left).
    127, 234, 93, 132, 58, 172, 136, 150, 152, 379, 365, 397, 288, 361, 323, 454, 356,
    // Right brow 17–21 (outer → inner), left brow 22–26 (inner → outer).
    70, 63, 105, 66, 107, 336, 296, 334, 293, 300, // Nose bridge 27–30, lower nose 31–35.
    168, 197, 5, 4, 98, 97, 2, 326, 327, // Right eye 36–41, left eye 42–47.
    33, 160, 158, 133, 153, 144, 362, 385, 387, 263, 373, 380, // Outer lips 48–59.
    61, 40, 37, 0, 267, 270, 291, 321, 314, 17, 84, 91, // Inner lips 60–67.
    78, 81, 13, 311, 308, 402, 14, 178,
];

/// The 68 points of a 468-point mesh: each the weighted sum of its table row.
pub fn points_68(mesh: &[Vec2]) -> Vec<Vec2> {
    MESH_TO_68.iter().map(|row| row.iter().map(|&(j, w)| mesh[usize::from(j)] * w).sum()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::facemesh::N_MESH;
    use crate::landmarks::mirror_index;

    #[test]
    fn table_rows_are_affine_combinations_of_mesh_vertices() {
        for (i, row) in MESH_TO_68.iter().enumerate() {
            assert!(!row.is_empty(), "{i}");
            assert!(row.iter().all(|&(j, w)| usize::from(j) < N_MESH && w.is_finite()), "{i}: {row:?}");
            let sum: f32 = row.iter().map(|r| r.1).sum();
            assert!((sum - 1.0).abs() < 1e-4, "{i}: weights sum to {sum}");
        }
        // So the 68 points follow any move and scale of the mesh.
        let mesh: Vec<Vec2> = (0..N_MESH).map(|j| Vec2::new(j as f32, (j * j % 97) as f32)).collect();
        let moved: Vec<Vec2> = mesh.iter().map(|p| *p * 2.0 + Vec2::new(5.0, -3.0)).collect();
        for (a, b) in points_68(&mesh).iter().zip(points_68(&moved)) {
            assert!((*a * 2.0 + Vec2::new(5.0, -3.0) - b).length() < 1e-2, "{a} {b}");
        }
    }

    #[test]
    fn seed_is_68_distinct_mesh_vertices() {
        let mut v = SEED_68.to_vec();
        assert!(v.iter().all(|&i| i < N_MESH));
        v.sort_unstable();
        v.dedup();
        assert_eq!(v.len(), 68);
    }

    #[test]
    fn seed_midline_points_map_to_midline_vertices() {
        // iBUG points that are their own mirror lie on the face's midline; the mesh's
        // midline vertices are the ones that are their own mirror there too (0, 2, 4, 5,
        // 13, 14, 17, 152, 168, 197).
        const MIDLINE: [usize; 10] = [0, 2, 4, 5, 13, 14, 17, 152, 168, 197];
        for i in 0..68 {
            if mirror_index(i) == i {
                assert!(MIDLINE.contains(&SEED_68[i]), "iBUG {i} → mesh {}", SEED_68[i]);
            }
        }
    }
}
