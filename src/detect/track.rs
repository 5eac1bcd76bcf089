//! Landmarks over a sequence: each frame's mesh crop comes from the previous frame's
//! points (MediaPipe's face-mesh tracking loop), and the detector runs only on the first
//! frame and when the mesh model says the face is lost.

use super::{Detector, FaceFit};
use crate::error::Result;
use crate::image::Image;
use glam::Vec2;
use std::path::Path;

/// Tracking state across frames.
#[derive(Debug)]
pub struct Tracker<'d> {
    detector: &'d Detector,
    last: Option<Vec<Vec2>>,
    choice: Option<usize>,
    /// Frames on which the detector ran (the first one and every loss).
    pub detections: usize,
}

impl<'d> Tracker<'d> {
    /// A tracker that picks face `choice` (see [`super::choose`]) whenever it detects.
    pub fn new(detector: &'d Detector, choice: Option<usize>) -> Self {
        Tracker { detector, last: None, choice, detections: 0 }
    }

    /// The face in the next frame (`path` names it in errors).
    pub fn next(&mut self, image: &Image, path: &Path) -> Result<FaceFit> {
        if let Some(prev) = self.last.take() {
            if let Some(fit) = self.detector.track(image, &prev)? {
                self.last = Some(fit.mesh.clone());
                return Ok(fit);
            }
        }
        self.detections += 1;
        let f = self.detector.face(image, self.choice, path)?;
        self.last = Some(f.mesh.clone());
        Ok(f)
    }
}
