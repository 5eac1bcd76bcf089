//! Face Mesh: the 468-point landmark model on a rotated square crop, and the crops it
//! runs on (Kartynnik et al. 2019, §2 "Image processing pipeline"; MediaPipe
//! `face_detection_front_detection_to_roi` and `face_landmark_landmarks_to_roi` graphs:
//! a square of 1.5 × the long side of the face's box, turned so that the eyes are
//! level).

use super::blazeface::keypoint;
use super::crop::Crop;
use glam::Vec2;

/// Side of the mesh model's square input.
pub const INPUT: usize = 192;
/// Number of mesh points.
pub const N_MESH: usize = 468;
/// Crop side relative to the long side of the face box (MediaPipe ROI scale 1.5).
pub const ROI_SCALE: f32 = 1.5;
/// Crop side relative to the long side of a previous mesh's box ([`roi_from_mesh`]).
/// MediaPipe uses 1.5 here too; 1.4 puts the face on more of the model's input, and on
/// `shared/data/faces/` the inner-51 error against dlib's points, leave-one-face-out
/// (`scripts/fit-mesh68.py`), is 3.51 % of the IOD at 1.4 against 3.68 % at 1.5, 3.57 %
/// at 1.3, 3.96 % at 1.6 (final pass without the mirror, first pass sampled as the final
/// one; the jaw, nearer the crop's edge, goes 10.2 → 11.6 %).
pub const MESH_ROI_SCALE: f32 = 1.4;
/// Mesh vertices at the outer eye corners (subject's right, left) that level the crop
/// when tracking from a previous mesh (MediaPipe `face_landmark_landmarks_to_roi`).
pub const EYE_CORNERS: [usize; 2] = [33, 263];
/// Minimum face-presence score (after sigmoid) for a mesh to count as a face.
pub const PRESENCE_THRESHOLD: f32 = 0.5;

/// A face box in image pixels, with the two eye keypoints of the detector.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceBox {
    pub centre: Vec2,
    pub size: Vec2,
    /// Subject's right eye, subject's left eye.
    pub eyes: [Vec2; 2],
    pub score: f32,
}

impl FaceBox {
    /// The long side of the box (pixels): the face's size for choosing and size checks.
    pub fn long_side(&self) -> f32 {
        self.size.x.max(self.size.y)
    }
}

/// The crop the mesh model runs on for a detected box.
pub fn roi_from_box(b: &FaceBox) -> Crop {
    let d = b.eyes[1] - b.eyes[0];
    Crop { centre: b.centre, side: ROI_SCALE * b.long_side(), angle: d.y.atan2(d.x) }
}

/// The crop for the next pass from a previous mesh: level by the outer eye corners,
/// centred on the mesh's box in that frame, side [`MESH_ROI_SCALE`] × its long side.
pub fn roi_from_mesh(points: &[Vec2]) -> Crop {
    let d = points[EYE_CORNERS[1]] - points[EYE_CORNERS[0]];
    let angle = d.y.atan2(d.x);
    let (s, c) = angle.sin_cos();
    // Box in the rotated frame (x along the eyes).
    let rot = |p: Vec2| Vec2::new(c * p.x + s * p.y, -s * p.x + c * p.y);
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for p in points {
        let r = rot(*p);
        lo = lo.min(r);
        hi = hi.max(r);
    }
    let m = (lo + hi) / 2.0;
    let centre = Vec2::new(c * m.x - s * m.y, s * m.x + c * m.y);
    let size = hi - lo;
    Crop { centre, side: MESH_ROI_SCALE * size.x.max(size.y), angle }
}

/// Decodes the mesh model's outputs: 468 × (x, y, z) in input pixels (continuous: the
/// input's left edge is x = 0, its right edge x = 192) and the presence logit, mapped
/// through `roi` to image points. `mirrored`: the input was the crop's columns reversed,
/// so a point at `x` there is at `192 − x` in the crop (its label is the mirror image's).
pub fn decode(raw: &[f32], presence_logit: f32, roi: &Crop, mirrored: bool) -> (Vec<Vec2>, f32) {
    let n = INPUT as f32;
    let x = |v: f32| if mirrored { 1.0 - v / n } else { v / n };
    let pts = raw.chunks_exact(3).take(N_MESH).map(|p| roi.to_image(Vec2::new(x(p[0]), p[1] / n))).collect();
    (pts, super::blazeface::sigmoid(presence_logit))
}

/// The detector's eye keypoints of a detection, for [`FaceBox::eyes`].
pub fn eyes_of(keypoints: &[Vec2; 6]) -> [Vec2; 2] {
    [keypoints[keypoint::RIGHT_EYE], keypoints[keypoint::LEFT_EYE]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roi_from_a_box_is_square_1_5_times_the_long_side_and_level_with_the_eyes() {
        let b = FaceBox {
            centre: Vec2::new(100.0, 80.0),
            size: Vec2::new(40.0, 50.0),
            eyes: [Vec2::new(90.0, 70.0), Vec2::new(110.0, 90.0)],
            score: 0.9,
        };
        let r = roi_from_box(&b);
        assert_eq!(r.side, 75.0);
        assert!((r.angle - std::f32::consts::FRAC_PI_4).abs() < 1e-6);
    }

    #[test]
    fn roi_from_a_rotated_mesh_recovers_its_angle_and_centre() {
        // A square of points turned by 0.2 rad around (50, 60), eye corners on its top edge.
        let a = 0.2f32;
        let (s, c) = a.sin_cos();
        let mut pts = vec![Vec2::ZERO; N_MESH];
        for (i, p) in pts.iter_mut().enumerate() {
            let u = (i % 22) as f32 / 21.0 * 20.0 - 10.0;
            let v = (i / 22) as f32 / 21.0 * 20.0 - 10.0;
            *p = Vec2::new(50.0 + c * u - s * v, 60.0 + s * u + c * v);
        }
        pts[EYE_CORNERS[0]] = Vec2::new(50.0 - c * 5.0, 60.0 - s * 5.0);
        pts[EYE_CORNERS[1]] = Vec2::new(50.0 + c * 5.0, 60.0 + s * 5.0);
        let r = roi_from_mesh(&pts);
        assert!((r.angle - a).abs() < 1e-5);
        assert!((r.centre - Vec2::new(50.0, 60.0)).length() < 0.6, "{:?}", r.centre);
        assert!((r.side - 28.0).abs() < 0.1, "{}", r.side);
    }
}
