//! 68-point facial landmarks in the iBUG 300-W layout (DESIGN.md "Landmarks").
//!
//! Coordinates are pixels, origin top-left, x right, y down, **0-based pixel centres**
//! (the convention of `shared/data/faces/`). Classic iBUG files are 1-based; readers
//! take an [`Origin`] to say which a file uses.

pub mod canonical;
mod read;

pub use read::{parse_landmarks, read_landmarks, Origin};

use glam::Vec2;

/// Number of points in the iBUG 300-W layout.
pub const N_POINTS: usize = 68;

/// Index ranges of the iBUG 300-W 68-point layout.
pub mod groups {
    use std::ops::Range;
    pub const JAW: Range<usize> = 0..17;
    /// Subject's right brow (image left).
    pub const BROW_R: Range<usize> = 17..22;
    /// Subject's left brow (image right).
    pub const BROW_L: Range<usize> = 22..27;
    pub const NOSE: Range<usize> = 27..36;
    /// Subject's right eye (image left).
    pub const EYE_R: Range<usize> = 36..42;
    /// Subject's left eye (image right).
    pub const EYE_L: Range<usize> = 42..48;
    pub const LIP_OUT: Range<usize> = 48..60;
    pub const LIP_IN: Range<usize> = 60..68;
}

/// 68 landmark points of one face.
#[derive(Clone, Debug, PartialEq)]
pub struct Landmarks {
    points: Vec<Vec2>,
}

impl Landmarks {
    /// Wraps exactly 68 finite points; `None` otherwise.
    pub fn new(points: Vec<Vec2>) -> Option<Self> {
        (points.len() == N_POINTS && points.iter().all(|p| p.is_finite())).then_some(Landmarks { points })
    }

    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// Points of one index group (see [`groups`]).
    pub fn group(&self, range: std::ops::Range<usize>) -> &[Vec2] {
        &self.points[range]
    }

    /// Mean of a group.
    pub fn centroid(&self, range: std::ops::Range<usize>) -> Vec2 {
        let g = self.group(range);
        g.iter().copied().sum::<Vec2>() / g.len() as f32
    }

    /// Inter-ocular distance: between the two eye centres.
    pub fn iod(&self) -> f32 {
        self.centroid(groups::EYE_R).distance(self.centroid(groups::EYE_L))
    }

    /// Applies `f` to every point.
    pub fn map(&self, f: impl Fn(Vec2) -> Vec2) -> Landmarks {
        Landmarks { points: self.points.iter().map(|p| f(*p)).collect() }
    }
}

/// The left↔right mirror partner of each iBUG 300-W index.
pub fn mirror_index(i: usize) -> usize {
    const M: [usize; 68] = [
        16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, // jaw
        26, 25, 24, 23, 22, 21, 20, 19, 18, 17, // brows
        27, 28, 29, 30, 35, 34, 33, 32, 31, // nose
        45, 44, 43, 42, 47, 46, 39, 38, 37, 36, 41, 40, // eyes
        54, 53, 52, 51, 50, 49, 48, 59, 58, 57, 56, 55, // outer lips
        64, 63, 62, 61, 60, 67, 66, 65, // inner lips
    ];
    M[i]
}
