//! The Face Mesh's left-right pairing of its 468 vertices, for running the mesh model on
//! a crop and on the crop seen in a mirror ([`super::Detector::mesh_with_mirror`]).
//!
//! Why both: the model's error on a face is not the mirror of its error on the mirrored
//! face, so the mean of the two runs is a better estimate than either. On
//! `shared/data/faces/`, final pass on the 1.4 × crop ([`super::facemesh::MESH_ROI_SCALE`]),
//! inner-51 error against dlib's points in % of the IOD, `scripts/fit-mesh68.py`: the
//! direct run alone 3.51 leave-one-face-out (worst face 4.92) and 2.95 fitted (worst
//! 4.10); the mean of both runs 3.29 (worst 4.60) and 2.61 (worst 3.57); and as shipped,
//! with the first pass on the coarser [`super::crop::Crop::sample_coarse`] (which places
//! the final crop a little differently), 3.36 (worst 4.78) and 2.67 (worst 3.73). The two runs
//! also differ by a left-right shift of a few tenths of an input pixel on average (the
//! script reports it); the mean cancels any such one-sided bias.
//!
//! Where the table comes from: MediaPipe publishes none for the 468-point model, and its
//! vertex order follows no rule to derive one from. The model says it itself: run on a
//! crop and on its mirror image, the mirror run's vertex `j`, reflected back, lands where
//! the direct run has vertex `MESH_MIRROR[j]`. `scripts/fit-mesh-mirror.py` pairs the
//! vertices that way over the faces of `shared/data/faces/`
//! (`examples/mesh_mirror_pairs.rs` runs the model), as one symmetric assignment, so that
//! the table is an involution; its docstring has the commands. The tests below check the
//! table against what is known independently: the midline, and the project's own
//! topology-chosen 68-point seed ([`super::mesh68::SEED_68`]), whose mirror pairs are the
//! iBUG layout's ([`crate::landmarks::mirror_index`]).

mod table;
pub use table::MESH_MIRROR;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::facemesh::N_MESH;
    use crate::detect::mesh68::SEED_68;
    use crate::landmarks::mirror_index;

    #[test]
    fn the_table_is_an_involution_of_the_mesh_vertices() {
        for (j, &m) in MESH_MIRROR.iter().enumerate() {
            assert!(usize::from(m) < N_MESH, "{j} → {m}");
            assert_eq!(usize::from(MESH_MIRROR[usize::from(m)]), j, "{j} → {m} → back");
        }
    }

    #[test]
    fn the_seed_68_points_mirror_as_the_ibug_layout_does() {
        for i in 0..68 {
            assert_eq!(usize::from(MESH_MIRROR[SEED_68[i]]), SEED_68[mirror_index(i)], "iBUG {i}");
        }
    }

    #[test]
    fn midline_vertices_are_their_own_mirror_and_the_sides_are_not() {
        // The midline vertices named in mesh68's docs, and pairs from the mesh's eye and
        // lip contours (MediaPipe's FACEMESH_LEFT_EYE / RIGHT_EYE, LIPS connections).
        for v in [0, 2, 4, 5, 13, 14, 17, 152, 168, 197] {
            assert_eq!(usize::from(MESH_MIRROR[v]), v);
        }
        for (a, b) in [(33, 263), (133, 362), (61, 291), (78, 308), (246, 466), (7, 249)] {
            assert_eq!(usize::from(MESH_MIRROR[a]), b);
        }
        let own = MESH_MIRROR.iter().enumerate().filter(|(j, &m)| usize::from(m) == *j).count();
        assert!((10..=40).contains(&own), "{own} vertices on the midline");
    }
}
