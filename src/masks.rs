//! Soft region masks from landmarks (DESIGN.md "Soft region masks"): `skin` (face
//! minus eyes, brows, mouth), `lips`, `eyes` (lids and shadow area), `brows`, plus the
//! parts make-up never changes (eyeballs, the mouth's inside). Feathered with a σ
//! proportional to the inter-ocular distance so that region-wise parameters blend
//! without seams at any resolution.

use crate::filter::gaussian_plane_of_support as gaussian;
use crate::image::Plane;
use crate::landmarks::groups;
use crate::mesh::outline_indices;
#[cfg(test)]
use crate::mesh::point_in_polygon;

/// Whether `p` lies on the polygon's boundary (on an edge or a vertex).
#[cfg(test)]
fn on_boundary(p: Vec2, poly: &[Vec2]) -> bool {
    let n = poly.len();
    (0..n).any(|i| on_segment(p, poly[i], poly[(i + 1) % n]))
}

/// Whether `p` lies on the segment `ab` (within 1e-4 of it). A zero-length edge (a
/// repeated vertex) is its point: the cross and dot products of the general test are
/// then 0 for every `p`, which filled the polygon's whole bounding box.
fn on_segment(p: Vec2, a: Vec2, b: Vec2) -> bool {
    let (ab, ap) = (b - a, p - a);
    if ab.length_squared() <= 1e-12 {
        return ap.length() <= 1e-4;
    }
    let cross = ab.perp_dot(ap);
    let t = ap.dot(ab);
    cross.abs() <= 1e-4 * ab.length().max(1e-6) && t >= -1e-6 && t <= ab.length_squared() + 1e-6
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
        let x1 = x1 as usize;
        data.par_chunks_mut(width).enumerate().skip(y0).take(y1 as usize + 1 - y0).for_each(|(y, row)| {
            fill_row(&mut row[x0..=x1], x0, y as f32, poly);
        });
    }
    Plane::from_vec(width, height, data).expect("size")
}

/// One row of [`fill_polygon`], `row[i]` being pixel `x0 + i` of row `y`: the same answer
/// as testing every pixel with [`point_in_polygon`] and [`on_boundary`], at the cost of
/// the edges. The even-odd test's crossing abscissae do not depend on the pixel's x, so
/// they are computed once (same expression, same rounding) and the pixels between odd
/// and even crossings are filled; boundary pixels are those within a pixel of where an
/// edge passes the row (every pixel of a near-horizontal edge's span), tested exactly.
fn fill_row(row: &mut [f32], x0: usize, y: f32, poly: &[Vec2]) {
    let n = poly.len();
    let mut crossings: Vec<f32> = Vec::with_capacity(n);
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        // As in `point_in_polygon`: the edge (a, b) crosses the ray when p.x < this.
        if (a.y > y) != (b.y > y) {
            crossings.push((b.x - a.x) * (y - a.y) / (b.y - a.y) + a.x);
        }
        j = i;
    }
    crossings.sort_by(f32::total_cmp);
    // p.x < c for an odd number of crossings c ⇔ inside: between crossings 2k and
    // 2k + 1 counted from the right, i.e. x in [c_{m-2k-2}, c_{m-2k-1}) from the left.
    let m = crossings.len();
    for (i, v) in row.iter_mut().enumerate() {
        let x = (x0 + i) as f32;
        let right = m - crossings.partition_point(|c| *c <= x);
        if right % 2 == 1 {
            *v = 1.0;
        }
    }
    let x_last = (x0 + row.len() - 1) as f32;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if y < a.y.min(b.y) - 1.0 || y > a.y.max(b.y) + 1.0 {
            continue;
        }
        // Pixels within 1e-4 of the segment lie within 1e-4·|ab|/|dy| of where its line
        // meets the row; a near-horizontal edge: its whole span.
        let (lo, hi) = if (b.y - a.y).abs() > 1e-3 {
            let xl = a.x + (b.x - a.x) * (y - a.y) / (b.y - a.y);
            let r = 1e-4 * (b - a).length() / (b.y - a.y).abs() + 1.0;
            (xl - r, xl + r)
        } else {
            (a.x.min(b.x) - 1.0, a.x.max(b.x) + 1.0)
        };
        let (lo, hi) = (lo.max(x0 as f32).ceil(), hi.min(x_last).floor());
        let mut x = lo;
        while x <= hi {
            let p = Vec2::new(x, y);
            if on_segment(p, a, b) {
                row[x as usize - x0] = 1.0;
            }
            x += 1.0;
        }
    }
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
    let fill = |poly: &[Vec2]| crate::timings::stage("polygon fill", || fill_polygon(w, h, poly));
    let gaussian = |p: &Plane, sigma: f32| crate::timings::stage("feather", || gaussian(p, sigma));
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Every pixel tested against the polygon: what [`fill_polygon`] must equal.
    fn brute_force(width: usize, height: usize, poly: &[Vec2]) -> Vec<f32> {
        (0..width * height)
            .map(|i| {
                let p = Vec2::new((i % width) as f32, (i / width) as f32);
                (point_in_polygon(p, poly) || on_boundary(p, poly)) as u8 as f32
            })
            .collect()
    }

    #[test]
    fn a_repeated_vertex_is_one_point_not_the_whole_box() {
        let tri = [Vec2::new(10.0, 10.0), Vec2::new(30.0, 12.0), Vec2::new(20.0, 30.0)];
        let repeated = [tri[0], tri[0], tri[1], tri[2]];
        assert_eq!(fill_polygon(40, 40, &repeated).data(), fill_polygon(40, 40, &tri).data());
        let filled: f32 = fill_polygon(40, 40, &tri).data().iter().sum();
        assert!(filled > 150.0 && filled < 250.0, "{filled}");
    }

    proptest! {
        // Vertices on a quarter-pixel grid put edges and vertices through pixel centres
        // and make horizontal and vertical edges, where the boundary rule decides;
        // polygons may self-intersect (even-odd) and reach outside the image.
        #[test]
        fn scanline_fill_equals_the_per_pixel_test(
            pts in proptest::collection::vec((-12i32..140, -12i32..100), 3..24),
            quarter in any::<bool>(),
        ) {
            let s = if quarter { 0.25 } else { 1.0 };
            let poly: Vec<Vec2> = pts.iter().map(|&(x, y)| Vec2::new(x as f32 * s, y as f32 * s)).collect();
            let (w, h) = if quarter { (31, 23) } else { (120, 90) };
            let fast = fill_polygon(w, h, &poly);
            prop_assert_eq!(fast.data(), &brute_force(w, h, &poly)[..]);
        }

        #[test]
        fn scanline_fill_equals_the_per_pixel_test_off_grid(
            pts in proptest::collection::vec((-10.0f32..110.0, -10.0f32..80.0), 3..40),
        ) {
            let poly: Vec<Vec2> = pts.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
            let fast = fill_polygon(100, 70, &poly);
            prop_assert_eq!(fast.data(), &brute_force(100, 70, &poly)[..]);
        }
    }
}
