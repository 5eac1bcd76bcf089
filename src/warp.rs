//! Piecewise-affine warp over the fixed triangulation (DESIGN.md "Warp").
//!
//! A warp is built for a *target* pixel grid: every target pixel centre inside the
//! target mesh gets the triangle it lies in, and each triangle an affine map from
//! target to source coordinates. Sampling runs over the target grid (inverse mapping),
//! so the target (B) is never resampled: A and A* are warped into B's frame, and
//! A→canonical→B compose into one map because both are affine on the same triangles.

use crate::image::{Image, Plane};
use crate::mesh::{signed_area, triangles};
use glam::Vec2;
use rayon::prelude::*;

/// How source pixels are interpolated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Interpolation {
    Bilinear,
    /// Catmull–Rom bicubic, clamped to the four nearest samples (no ringing overshoot).
    #[default]
    Bicubic,
}

/// A piecewise-affine map from a target grid into a source image.
#[derive(Clone, Debug)]
pub struct Warp {
    width: usize,
    height: usize,
    /// Triangle of each target pixel, or -1 outside the mesh.
    tri: Vec<i32>,
    /// Target→source affine per triangle: `[a, b, c, d, e, f]`, src = (a x + b y + c, d x + e y + f).
    affine: Vec<[f32; 6]>,
}

impl Warp {
    /// The warp that takes `source_points` (extended mesh in the source image) onto
    /// `target_points` (same triangulation) for a `width`×`height` target.
    pub fn new(target_points: &[Vec2], source_points: &[Vec2], width: usize, height: usize) -> Warp {
        Self::with_triangles(triangles(), target_points, source_points, width, height)
    }

    /// [`Warp::new`] over another triangulation `tris` of the two point sets (the dense
    /// mesh, [`crate::dense_mesh::triangles`]).
    pub fn with_triangles(
        tris: &[[usize; 3]],
        target_points: &[Vec2],
        source_points: &[Vec2],
        width: usize,
        height: usize,
    ) -> Warp {
        let affine: Vec<[f32; 6]> = tris
            .iter()
            .map(|t| affine_between(t.map(|i| target_points[i]), t.map(|i| source_points[i])))
            .collect();
        let mut tri = vec![-1i32; width * height];
        for (k, t) in tris.iter().enumerate() {
            let [a, b, c] = t.map(|i| target_points[i]);
            let area = signed_area(a, b, c);
            if area.abs() < 1e-12 {
                continue;
            }
            let lo = a.min(b).min(c);
            let hi = a.max(b).max(c);
            let x0 = lo.x.ceil().max(0.0) as usize;
            let y0 = lo.y.ceil().max(0.0) as usize;
            let x1 = (hi.x.floor() as i64).min(width as i64 - 1);
            let y1 = (hi.y.floor() as i64).min(height as i64 - 1);
            if x1 < 0 || y1 < 0 {
                continue;
            }
            let eps = -1e-5 * area.abs();
            for y in y0..=y1 as usize {
                for x in x0..=x1 as usize {
                    let p = Vec2::new(x as f32, y as f32);
                    let w0 = signed_area(b, c, p) * area.signum();
                    let w1 = signed_area(c, a, p) * area.signum();
                    let w2 = signed_area(a, b, p) * area.signum();
                    if w0 >= eps && w1 >= eps && w2 >= eps && tri[y * width + x] < 0 {
                        tri[y * width + x] = k as i32;
                    }
                }
            }
        }
        Warp { width, height, tri, affine }
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }

    /// 1 where a target pixel lies inside the mesh, 0 outside.
    pub fn coverage(&self) -> Plane {
        Plane::from_vec(self.width, self.height, self.tri.iter().map(|&t| (t >= 0) as u8 as f32).collect())
            .expect("size")
    }

    /// Whether target pixel `(x, y)` is inside the mesh.
    pub fn covers(&self, x: usize, y: usize) -> bool {
        self.tri[y * self.width + x] >= 0
    }

    /// The source position of target pixel `(x, y)`, if inside the mesh.
    pub fn source_of(&self, x: usize, y: usize) -> Option<Vec2> {
        let t = self.tri[y * self.width + x];
        (t >= 0).then(|| {
            let m = &self.affine[t as usize];
            let (xf, yf) = (x as f32, y as f32);
            Vec2::new(m[0] * xf + m[1] * yf + m[2], m[3] * xf + m[4] * yf + m[5])
        })
    }

    /// Warps `src` onto the target grid; pixels outside the mesh are 0.
    pub fn apply(&self, src: &Image, interp: Interpolation) -> Image {
        let mut out = Image::new(self.width, self.height, src.space);
        self.apply_into(src, interp, out.pixels_mut());
        out
    }

    /// Warps `src` into `out` (target-sized), leaving pixels outside the mesh untouched.
    pub fn apply_into(&self, src: &Image, interp: Interpolation, out: &mut [[f32; 3]]) {
        assert_eq!(out.len(), self.width * self.height);
        out.par_chunks_mut(self.width).enumerate().for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                if let Some(s) = self.source_of(x, y) {
                    *px = match interp {
                        Interpolation::Bilinear => bilinear(src, s),
                        Interpolation::Bicubic => bicubic(src, s),
                    };
                }
            }
        });
    }

    /// Warps a single-channel plane (masks), bilinear; outside the mesh 0.
    pub fn apply_plane(&self, src: &Plane) -> Plane {
        let mut data = vec![0.0f32; self.width * self.height];
        data.par_chunks_mut(self.width).enumerate().for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                if let Some(s) = self.source_of(x, y) {
                    *v = bilinear_plane(src, s);
                }
            }
        });
        Plane::from_vec(self.width, self.height, data).expect("size")
    }
}

/// Resamples `src` to `width`×`height` (pixel centres aligned, bilinear); for
/// previews, benchmarks and scaled renders. Warps never use it on B.
pub fn resize(src: &Image, width: usize, height: usize) -> Image {
    let sx = src.width() as f32 / width as f32;
    let sy = src.height() as f32 / height as f32;
    let mut out = Image::new(width, height, src.space);
    out.pixels_mut().par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let p = Vec2::new((x as f32 + 0.5) * sx - 0.5, (y as f32 + 0.5) * sy - 0.5);
            *px = bilinear(src, p);
        }
    });
    out
}

/// The affine map taking triangle `from` onto triangle `to` (solves the 6 unknowns
/// from the 3 vertex correspondences).
fn affine_between(from: [Vec2; 3], to: [Vec2; 3]) -> [f32; 6] {
    let (p0, p1, p2) = (from[0].as_dvec2(), from[1].as_dvec2(), from[2].as_dvec2());
    let (q0, q1, q2) = (to[0].as_dvec2(), to[1].as_dvec2(), to[2].as_dvec2());
    let m = glam::DMat2::from_cols(p1 - p0, p2 - p0);
    if m.determinant().abs() < 1e-18 {
        return [0.0, 0.0, q0.x as f32, 0.0, 0.0, q0.y as f32];
    }
    let n = glam::DMat2::from_cols(q1 - q0, q2 - q0);
    let a = n * m.inverse();
    let t = q0 - a * p0;
    [a.x_axis.x, a.y_axis.x, t.x, a.x_axis.y, a.y_axis.y, t.y].map(|v| v as f32)
}

#[inline]
fn clampi(v: i64, hi: usize) -> usize {
    v.clamp(0, hi as i64 - 1) as usize
}

/// Bilinear sample at pixel-centre coordinates, edges clamped.
#[inline]
pub fn bilinear(img: &Image, p: Vec2) -> [f32; 3] {
    let (w, h) = img.dimensions();
    let (x0f, y0f) = (p.x.floor(), p.y.floor());
    let (fx, fy) = (p.x - x0f, p.y - y0f);
    let (x0, y0) = (x0f as i64, y0f as i64);
    let (xa, xb, ya, yb) = (clampi(x0, w), clampi(x0 + 1, w), clampi(y0, h), clampi(y0 + 1, h));
    let (a, b, c, d) = (img.get(xa, ya), img.get(xb, ya), img.get(xa, yb), img.get(xb, yb));
    std::array::from_fn(|k| {
        let top = a[k] + (b[k] - a[k]) * fx;
        let bot = c[k] + (d[k] - c[k]) * fx;
        top + (bot - top) * fy
    })
}

/// Bilinear sample of a plane, edges clamped.
#[inline]
pub fn bilinear_plane(img: &Plane, p: Vec2) -> f32 {
    let (w, h) = (img.width(), img.height());
    let (x0f, y0f) = (p.x.floor(), p.y.floor());
    let (fx, fy) = (p.x - x0f, p.y - y0f);
    let (x0, y0) = (x0f as i64, y0f as i64);
    let (xa, xb, ya, yb) = (clampi(x0, w), clampi(x0 + 1, w), clampi(y0, h), clampi(y0 + 1, h));
    let top = img.get(xa, ya) + (img.get(xb, ya) - img.get(xa, ya)) * fx;
    let bot = img.get(xa, yb) + (img.get(xb, yb) - img.get(xa, yb)) * fx;
    top + (bot - top) * fy
}

/// Catmull–Rom weights for fractional offset `t` (Keys 1981, a = −0.5).
#[inline]
fn catmull_rom(t: f32) -> [f32; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [-0.5 * t3 + t2 - 0.5 * t, 1.5 * t3 - 2.5 * t2 + 1.0, -1.5 * t3 + 2.0 * t2 + 0.5 * t, 0.5 * t3 - 0.5 * t2]
}

/// Bicubic (Catmull–Rom) sample, clamped to the range of the 2×2 nearest samples.
#[inline]
pub fn bicubic(img: &Image, p: Vec2) -> [f32; 3] {
    let (w, h) = img.dimensions();
    let (x0f, y0f) = (p.x.floor(), p.y.floor());
    let (wx, wy) = (catmull_rom(p.x - x0f), catmull_rom(p.y - y0f));
    let (x0, y0) = (x0f as i64, y0f as i64);
    let xs: [usize; 4] = std::array::from_fn(|i| clampi(x0 - 1 + i as i64, w));
    let ys: [usize; 4] = std::array::from_fn(|i| clampi(y0 - 1 + i as i64, h));
    let mut acc = [0.0f32; 3];
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for (j, &yy) in ys.iter().enumerate() {
        for (i, &xx) in xs.iter().enumerate() {
            let v = img.get(xx, yy);
            let wgt = wx[i] * wy[j];
            for k in 0..3 {
                acc[k] += wgt * v[k];
                if (i == 1 || i == 2) && (j == 1 || j == 2) {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                }
            }
        }
    }
    std::array::from_fn(|k| acc[k].clamp(lo[k], hi[k]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;
    use crate::mesh::canonical_extended;

    fn face_points(scale: f32, offset: Vec2) -> Vec<Vec2> {
        canonical_extended().iter().map(|p| *p * scale + offset).collect()
    }

    #[test]
    fn identity_warp_is_exact_inside_the_mesh() {
        let img = Image::from_fn(120, 130, ColourSpace::LinRec709, |x, y| {
            [x as f32 * 0.01, y as f32 * 0.02, ((x * 7 + y * 3) % 11) as f32]
        });
        let pts = face_points(100.0, Vec2::new(10.0, 10.0));
        for interp in [Interpolation::Bilinear, Interpolation::Bicubic] {
            let w = Warp::new(&pts, &pts, 120, 130);
            let out = w.apply(&img, interp);
            let mut n = 0;
            for y in 0..130 {
                for x in 0..120 {
                    if w.covers(x, y) {
                        n += 1;
                        let (a, b) = (out.get(x, y), img.get(x, y));
                        for k in 0..3 {
                            assert!((a[k] - b[k]).abs() < 1e-3, "{interp:?} at {x},{y}: {a:?} vs {b:?}");
                        }
                    }
                }
            }
            assert!(n > 3000, "{n} pixels inside");
        }
    }

    #[test]
    fn round_trip_of_a_smooth_image() {
        let f = |x: f32, y: f32| {
            [(x * 0.05).sin() + 2.0, (y * 0.04).cos() + 2.0, (x * 0.03 + y * 0.02).sin() + 2.0]
        };
        let img = Image::from_fn(200, 200, ColourSpace::LinRec709, |x, y| f(x as f32, y as f32));
        let a = face_points(150.0, Vec2::new(20.0, 15.0));
        // A second face: wider, shifted, slightly rotated.
        let b: Vec<Vec2> = a
            .iter()
            .map(|p| {
                let q = *p - Vec2::new(100.0, 100.0);
                Vec2::new(1.08 * q.x - 0.05 * q.y, 0.05 * q.x + 0.97 * q.y) + Vec2::new(102.0, 98.0)
            })
            .collect();
        let forward = Warp::new(&b, &a, 200, 200);
        let ab = forward.apply(&img, Interpolation::Bicubic);
        let back_warp = Warp::new(&a, &b, 200, 200);
        let back = back_warp.apply(&ab, Interpolation::Bicubic);
        let mut max = 0.0f32;
        for y in 40..160 {
            for x in 50..150 {
                let interior = back_warp.source_of(x, y).is_some_and(|s| {
                    (-2..=2).all(|dy| {
                        (-2..=2)
                            .all(|dx| forward.covers((s.x as i64 + dx) as usize, (s.y as i64 + dy) as usize))
                    })
                });
                if interior {
                    let (p, q) = (back.get(x, y), img.get(x, y));
                    for k in 0..3 {
                        max = max.max((p[k] - q[k]).abs());
                    }
                }
            }
        }
        assert!(max < 0.01, "round-trip error {max}");
    }

    #[test]
    fn affine_maps_vertices() {
        let from = [Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0), Vec2::new(0.0, 10.0)];
        let to = [Vec2::new(5.0, 5.0), Vec2::new(5.0, 25.0), Vec2::new(-5.0, 5.0)];
        let m = affine_between(from, to);
        for (p, q) in from.iter().zip(&to) {
            let r = Vec2::new(m[0] * p.x + m[1] * p.y + m[2], m[3] * p.x + m[4] * p.y + m[5]);
            assert!(r.distance(*q) < 1e-4);
        }
    }
}
