//! BlazeFace (short range) decoding: SSD anchors, box and keypoint regression, sigmoid
//! scores, weighted non-maximum suppression (Bazarevsky et al. 2019, §3 "Post-processing";
//! MediaPipe `face_detection_short_range` graph: `SsdAnchorsCalculator` with strides
//! 8, 16, 16, 16, two anchors per cell, fixed unit size, offset ½;
//! `TensorsToDetectionsCalculator` with scale 128, score clipping ±100, threshold 0.5;
//! weighted NMS at IoU 0.3).

use glam::Vec2;

/// Side of the detector's square input.
pub const INPUT: usize = 128;
/// Number of anchors (16×16×2 + 8×8×6).
pub const N_ANCHORS: usize = 896;
/// Values per anchor in the regressor output: box (cx, cy, w, h) + 6 keypoints × 2.
pub const N_REG: usize = 16;
/// Minimum score (after sigmoid) of a detection.
pub const SCORE_THRESHOLD: f32 = 0.5;
/// IoU above which detections are merged.
pub const NMS_IOU: f32 = 0.3;

/// Keypoint indices of a detection (MediaPipe face detection: right eye, left eye, nose
/// tip, mouth centre, right ear tragion, left ear tragion; "right" = the subject's).
pub mod keypoint {
    pub const RIGHT_EYE: usize = 0;
    pub const LEFT_EYE: usize = 1;
}

/// One face found by the detector, in normalised coordinates of the detector's input.
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    /// Box centre and size.
    pub centre: Vec2,
    pub size: Vec2,
    pub keypoints: [Vec2; 6],
    pub score: f32,
}

impl Detection {
    fn iou(&self, o: &Detection) -> f32 {
        let a0 = self.centre - self.size / 2.0;
        let a1 = self.centre + self.size / 2.0;
        let b0 = o.centre - o.size / 2.0;
        let b1 = o.centre + o.size / 2.0;
        let i = (a1.min(b1) - a0.max(b0)).max(Vec2::ZERO);
        let inter = i.x * i.y;
        let union = self.size.x * self.size.y + o.size.x * o.size.y - inter;
        if union > 0.0 {
            inter / union
        } else {
            0.0
        }
    }
}

/// Anchor centres in normalised input coordinates, in the model's output order.
pub fn anchors() -> Vec<Vec2> {
    // Layers of strides 8, 16, 16, 16 with 2 anchors each; layers of one stride share a
    // feature map, so stride 8 gives 2 anchors per cell and stride 16 gives 6.
    let mut out = Vec::with_capacity(N_ANCHORS);
    for (stride, per_cell) in [(8usize, 2usize), (16, 6)] {
        let fm = INPUT / stride;
        for y in 0..fm {
            for x in 0..fm {
                let c = Vec2::new((x as f32 + 0.5) / fm as f32, (y as f32 + 0.5) / fm as f32);
                out.extend(std::iter::repeat_n(c, per_cell));
            }
        }
    }
    out
}

/// The logistic function, the logit clipped at ±100 (MediaPipe score clipping); the
/// detector scores and the mesh presence score.
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x.clamp(-100.0, 100.0)).exp())
}

/// Decodes the raw outputs (regressors `896×16`, scores `896`) into detections above the
/// threshold, merged by weighted NMS, best first.
pub fn decode(regressors: &[f32], scores: &[f32], anchors: &[Vec2]) -> Vec<Detection> {
    let mut raw = Vec::new();
    for (a, anchor) in anchors.iter().enumerate() {
        let score = sigmoid(scores[a]);
        if score < SCORE_THRESHOLD {
            continue;
        }
        let r = &regressors[a * N_REG..(a + 1) * N_REG];
        // Offsets are in input pixels relative to the anchor of unit size (scale 128).
        let s = INPUT as f32;
        let mut keypoints = [Vec2::ZERO; 6];
        for (k, kp) in keypoints.iter_mut().enumerate() {
            *kp = *anchor + Vec2::new(r[4 + 2 * k], r[5 + 2 * k]) / s;
        }
        raw.push(Detection {
            centre: *anchor + Vec2::new(r[0], r[1]) / s,
            size: Vec2::new(r[2], r[3]) / s,
            keypoints,
            score,
        });
    }
    weighted_nms(raw)
}

/// Weighted NMS: the best remaining detection and all that overlap it by more than
/// [`NMS_IOU`] are replaced by their score-weighted mean (BlazeFace §3).
pub fn weighted_nms(mut dets: Vec<Detection>) -> Vec<Detection> {
    dets.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut out = Vec::new();
    while !dets.is_empty() {
        let best = dets.remove(0);
        let (mut group, rest): (Vec<Detection>, Vec<Detection>) =
            dets.into_iter().partition(|d| d.iou(&best) > NMS_IOU);
        dets = rest;
        group.push(best.clone());
        let total: f32 = group.iter().map(|d| d.score).sum();
        let mut m =
            Detection { centre: Vec2::ZERO, size: Vec2::ZERO, keypoints: [Vec2::ZERO; 6], score: best.score };
        for d in &group {
            let w = d.score / total;
            m.centre += d.centre * w;
            m.size += d.size * w;
            for k in 0..6 {
                m.keypoints[k] += d.keypoints[k] * w;
            }
        }
        out.push(m);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchors_match_the_ssd_layout() {
        let a = anchors();
        assert_eq!(a.len(), N_ANCHORS);
        assert_eq!(a[0], Vec2::new(0.5 / 16.0, 0.5 / 16.0));
        assert_eq!(a[1], a[0]);
        assert_eq!(a[2], Vec2::new(1.5 / 16.0, 0.5 / 16.0));
        assert_eq!(a[512], Vec2::new(0.5 / 8.0, 0.5 / 8.0));
        assert_eq!(a[517], a[512]);
        assert_eq!(a[895], Vec2::new(7.5 / 8.0, 7.5 / 8.0));
    }

    #[test]
    fn decode_merges_overlapping_detections_and_keeps_separate_ones() {
        let anchors = anchors();
        let mut reg = vec![0.0f32; N_ANCHORS * N_REG];
        let mut scores = vec![-10.0f32; N_ANCHORS];
        // Two anchors of the same cell: one box of 32 px, shifted by ±4 px in x.
        for (a, dx, s) in [(0usize, 4.0f32, 3.0f32), (1, -4.0, 1.0)] {
            reg[a * N_REG] = dx;
            reg[a * N_REG + 2] = 32.0;
            reg[a * N_REG + 3] = 32.0;
            scores[a] = s;
        }
        // One far away (last anchor).
        reg[895 * N_REG + 2] = 20.0;
        reg[895 * N_REG + 3] = 20.0;
        scores[895] = 2.0;
        let d = decode(&reg, &scores, &anchors);
        assert_eq!(d.len(), 2);
        let (w0, w1) = (sigmoid(3.0), sigmoid(1.0));
        let cx = anchors[0].x + (4.0 * w0 - 4.0 * w1) / (w0 + w1) / 128.0;
        assert!((d[0].centre.x - cx).abs() < 1e-6);
        assert!((d[0].size.x - 0.25).abs() < 1e-6);
        assert!((d[1].centre - anchors[895]).length() < 1e-6);
    }
}
