//! Soft region masks from landmarks (DESIGN.md "Soft region masks"): `skin` (face
//! minus eyes, brows, mouth), `lips`, `eyes` (lids and shadow area), `brows`, plus the
//! parts make-up never changes (eyeballs, the mouth's inside). Feathered with a σ
//! proportional to the inter-ocular distance so that region-wise parameters blend
//! without seams at any resolution.

use crate::filter::gaussian_plane as gaussian;
use crate::image::Plane;
use crate::landmarks::groups;
use crate::mesh::{outline_indices, point_in_polygon};

/// Whether `p` lies on the polygon's boundary (on an edge or a vertex).
fn on_boundary(p: Vec2, poly: &[Vec2]) -> bool {
    let n = poly.len();
    (0..n).any(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (ab, ap) = (b - a, p - a);
        let cross = ab.perp_dot(ap);
        let t = ap.dot(ab);
        cross.abs() <= 1e-4 * ab.length().max(1e-6) && t >= -1e-6 && t <= ab.length_squared() + 1e-6
    })
}
use glam::Vec2;
use rayon::prelude::*;

/// Feathering of region borders, in inter-ocular distances.
pub const FEATHER_IOD: f32 = 0.035;
/// Feathering of the face border (inside the ring), in inter-ocular distances.
pub const FACE_FEATHER_IOD: f32 = 0.05;

/// All region masks of one face, in its image's pixel grid, values in [0, 1].
#[derive(Clone, Debug)]
pub struct RegionMasks {
    /// The extended face (jaw, temples, forehead), feathered, 0 outside the mesh.
    pub face: Plane,
    pub skin: Plane,
    pub eyes: Plane,
    pub lips: Plane,
    pub brows: Plane,
    /// Eyeballs and the inside of the mouth: no make-up there.
    pub excluded: Plane,
}

/// Which region a parameter applies to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Region {
    Skin,
    Eyes,
    Lips,
}

impl Region {
    pub const ALL: [Region; 3] = [Region::Skin, Region::Eyes, Region::Lips];
    pub fn name(self) -> &'static str {
        match self {
            Region::Skin => "skin",
            Region::Eyes => "eyes",
            Region::Lips => "lips",
        }
    }
}

/// Fills a polygon with 1 at pixel centres inside it or on its boundary (even-odd
/// rule; boundary points count as inside, as `skimage.draw.polygon` which
/// `evaluate.py` uses).
pub fn fill_polygon(width: usize, height: usize, poly: &[Vec2]) -> Plane {
    let mut data = vec![0.0f32; width * height];
    let lo = poly.iter().fold(Vec2::splat(f32::MAX), |a, b| a.min(*b));
    let hi = poly.iter().fold(Vec2::splat(f32::MIN), |a, b| a.max(*b));
    let x0 = lo.x.ceil().max(0.0) as usize;
    let x1 = (hi.x.floor() as i64).min(width as i64 - 1);
    let y0 = lo.y.ceil().max(0.0) as usize;
    let y1 = (hi.y.floor() as i64).min(height as i64 - 1);
    if x1 >= x0 as i64 && y1 >= y0 as i64 {
        data.par_chunks_mut(width).enumerate().skip(y0).take(y1 as usize + 1 - y0).for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate().skip(x0).take(x1 as usize + 1 - x0) {
                let p = Vec2::new(x as f32, y as f32);
                if point_in_polygon(p, poly) || on_boundary(p, poly) {
                    *v = 1.0;
                }
            }
        });
    }
    Plane::from_vec(width, height, data).expect("size")
}

fn pick(points: &[Vec2], idx: impl IntoIterator<Item = usize>) -> Vec<Vec2> {
    idx.into_iter().map(|i| points[i]).collect()
}

fn combine(a: &Plane, b: &Plane, f: impl Fn(f32, f32) -> f32 + Sync) -> Plane {
    let data = a.data().par_iter().zip(b.data()).map(|(x, y)| f(*x, *y)).collect();
    Plane::from_vec(a.width(), a.height(), data).expect("size")
}

/// The eye-shadow area of one eye: from just under the brow down to a little below the
/// lower lid.
fn eye_area(p: &[Vec2], brow: [usize; 5], lower_lid: [usize; 4], up: Vec2, iod: f32) -> Vec<Vec2> {
    let eye_c = lower_lid.iter().map(|&i| p[i]).sum::<Vec2>() / 4.0;
    let mut poly: Vec<Vec2> = brow.iter().map(|&i| p[i] + (eye_c - p[i]) * 0.25).collect();
    poly.extend(lower_lid.iter().map(|&i| p[i] - up * (0.12 * iod)));
    poly
}

/// A band of half-width `t` around the brow polyline.
fn brow_band(p: &[Vec2], brow: std::ops::Range<usize>, up: Vec2, t: f32) -> Vec<Vec2> {
    let mut poly: Vec<Vec2> = brow.clone().map(|i| p[i] + up * t).collect();
    poly.extend(brow.rev().map(|i| p[i] - up * t));
    poly
}

/// Region masks of a face from its extended mesh points (see [`crate::mesh::extend`]),
/// clipped to `coverage` (1 inside the mesh).
pub fn region_masks(points: &[Vec2], coverage: &Plane, iod: f32) -> RegionMasks {
    let (w, h) = (coverage.width(), coverage.height());
    let up = (points[27] - points[8]).normalize_or_zero();
    let fill = |poly: &[Vec2]| fill_polygon(w, h, poly);
    let feather = FEATHER_IOD * iod;

    let outline = pick(points, outline_indices());
    let face_hard = fill(&outline);
    let face =
        combine(&gaussian(&face_hard, FACE_FEATHER_IOD * iod), coverage, |a, c| (a * c).clamp(0.0, 1.0));

    let lips_hard =
        combine(&fill(&pick(points, groups::LIP_OUT)), &fill(&pick(points, groups::LIP_IN)), |o, i| {
            (o - i).max(0.0)
        });
    let mouth = fill(&pick(points, groups::LIP_IN));
    let eyeballs =
        combine(&fill(&pick(points, groups::EYE_R)), &fill(&pick(points, groups::EYE_L)), f32::max);
    let eyes_hard = combine(
        &fill(&eye_area(points, [17, 18, 19, 20, 21], [39, 40, 41, 36], up, iod)),
        &fill(&eye_area(points, [22, 23, 24, 25, 26], [45, 46, 47, 42], up, iod)),
        f32::max,
    );
    let brows_hard = combine(
        &fill(&brow_band(points, groups::BROW_R, up, 0.09 * iod)),
        &fill(&brow_band(points, groups::BROW_L, up, 0.09 * iod)),
        f32::max,
    );

    let lips = combine(&gaussian(&lips_hard, feather), &face, |a, f| a.min(f));
    let eyes = combine(&gaussian(&eyes_hard, feather), &face, |a, f| a.min(f));
    let brows = combine(&gaussian(&brows_hard, feather), &face, |a, f| a.min(f));
    let excluded = gaussian(&combine(&mouth, &eyeballs, f32::max), 0.4 * feather);
    let skin = {
        let other =
            combine(&combine(&lips, &eyes, f32::max), &combine(&brows, &excluded, f32::max), f32::max);
        combine(&face, &other, |f, o| (f - o).max(0.0))
    };
    RegionMasks { face, skin, eyes, lips, brows, excluded }
}

/// The face polygon `shared/tools/facelib.py` evaluates over: jaw closed over the top
/// of the brows (no forehead), hard.
pub fn evaluation_face(points: &[Vec2], width: usize, height: usize) -> Plane {
    let mut poly = pick(points, groups::JAW);
    poly.extend(pick(points, (22..27).rev()));
    poly.extend(pick(points, (17..22).rev()));
    fill_polygon(width, height, &poly)
}

/// The lips ring as `facelib.py` evaluates it: outer lips minus inner lips, hard.
pub fn evaluation_lips(points: &[Vec2], width: usize, height: usize) -> Plane {
    combine(
        &fill_polygon(width, height, &pick(points, groups::LIP_OUT)),
        &fill_polygon(width, height, &pick(points, groups::LIP_IN)),
        |o, i| (o - i).clamp(0.0, 1.0),
    )
}

impl RegionMasks {
    /// Per-pixel weights of the three parameter regions; they sum to the face mask
    /// (minus the excluded parts): lips first, then eyes, skin takes the rest.
    pub fn weights(&self) -> [Plane; 3] {
        let n = self.face.data().len();
        let (mut ws, mut we, mut wl) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let f = self.face.data()[i] * (1.0 - self.excluded.data()[i]);
            let l = self.lips.data()[i].min(f);
            let e = (self.eyes.data()[i] * (1.0 - self.lips.data()[i])).min(f - l);
            wl[i] = l;
            we[i] = e.max(0.0);
            ws[i] = (f - l - e).max(0.0);
        }
        let (w, h) = (self.face.width(), self.face.height());
        [ws, we, wl].map(|d| Plane::from_vec(w, h, d).expect("size"))
    }
}
