//! The project's 468 → 68 table: which Face Mesh vertex stands for each point of the
//! iBUG 300-W layout ([`crate::landmarks::groups`]).
//!
//! How each was chosen (by the mesh's topology, then checked against the dlib points of
//! `shared/data/faces/`, numbers in the note of issue 8):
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

/// Face Mesh vertex of each iBUG 300-W point, in iBUG order.
pub const MESH_TO_68: [usize; 68] = [
    // Jaw 0–16 (subject's right → chin → left).
    127, 234, 93, 132, 58, 172, 136, 150, 152, 379, 365, 397, 288, 361, 323, 454, 356,
    // Right brow 17–21 (outer → inner), left brow 22–26 (inner → outer).
    70, 63, 105, 66, 107, 336, 296, 334, 293, 300, // Nose bridge 27–30, lower nose 31–35.
    168, 197, 5, 4, 98, 97, 2, 326, 327, // Right eye 36–41, left eye 42–47.
    33, 160, 158, 133, 153, 144, 362, 385, 387, 263, 373, 380, // Outer lips 48–59.
    61, 40, 37, 0, 267, 270, 291, 321, 314, 17, 84, 91, // Inner lips 60–67.
    78, 81, 13, 311, 308, 402, 14, 178,
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::landmarks::mirror_index;

    #[test]
    fn table_is_68_distinct_mesh_vertices() {
        let mut v = MESH_TO_68.to_vec();
        assert!(v.iter().all(|&i| i < super::super::facemesh::N_MESH));
        v.sort_unstable();
        v.dedup();
        assert_eq!(v.len(), 68);
    }

    #[test]
    fn midline_points_map_to_midline_vertices() {
        // iBUG points that are their own mirror lie on the face's midline; the mesh's
        // midline vertices are the ones that are their own mirror there too (0, 2, 4, 5,
        // 13, 14, 17, 152, 168, 197).
        const MIDLINE: [usize; 10] = [0, 2, 4, 5, 13, 14, 17, 152, 168, 197];
        for i in 0..68 {
            if mirror_index(i) == i {
                assert!(MIDLINE.contains(&MESH_TO_68[i]), "iBUG {i} → mesh {}", MESH_TO_68[i]);
            }
        }
    }
}
