//! A rotated square region of an image and its sampling into a network input.
//!
//! Coordinates are the project's (0-based pixel centres, x right, y down; see
//! [`crate::landmarks`]). A crop of side `side` centred on `centre` and turned by `angle`
//! maps a normalised crop point `q ∈ [0, 1]²` to the image point
//! `centre + R(angle) · (q − ½) · side` (MediaPipe's rotated ROI, "face_landmark_front"
//! graph: the ROI's x axis runs along the line through the eyes).

use crate::colour::{linear_to_srgb, ColourSpace, Conversion};
use crate::image::Image;
use crate::simd::wide;
use glam::{Vec2, Vec4};

/// A rotated square region of an image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crop {
    pub centre: Vec2,
    pub side: f32,
    /// Radians; the crop's x axis points along `(cos, sin)` in the image.
    pub angle: f32,
}

impl Crop {
    /// The whole image letterboxed into a square (the detector's input).
    pub fn whole(width: usize, height: usize) -> Self {
        Crop {
            centre: Vec2::new((width as f32 - 1.0) / 2.0, (height as f32 - 1.0) / 2.0),
            side: width.max(height) as f32,
            angle: 0.0,
        }
    }

    /// Normalised crop point → image point (module docs).
    pub fn to_image(&self, q: Vec2) -> Vec2 {
        let d = (q - Vec2::splat(0.5)) * self.side;
        let (s, c) = self.angle.sin_cos();
        self.centre + Vec2::new(c * d.x - s * d.y, s * d.x + c * d.y)
    }

    /// Image point → normalised crop point (inverse of [`Crop::to_image`]).
    pub fn to_crop(&self, p: Vec2) -> Vec2 {
        let d = p - self.centre;
        let (s, c) = self.angle.sin_cos();
        Vec2::new(c * d.x + s * d.y, -s * d.x + c * d.y) / self.side + Vec2::splat(0.5)
    }

    /// Samples the crop into an `n`×`n` RGB tensor (CHW: three row-major planes, the
    /// layout the nets run in, [`super::graph`]) of sRGB-encoded
    /// values mapped linearly from [0, 1] to [lo, hi]; outside the image is black.
    /// An output pixel spans `r = side / n` image pixels. For `r ≥ 2` the samples come
    /// from a box-filtered copy of the crop's region reduced by `f = 2^⌊log2 r⌋`
    /// ([`Reduced`]), so that an output pixel spans `r / f ∈ [1, 2)` reduced pixels, and
    /// each output pixel averages 2×2 bilinear samples spread over its footprint: an
    /// anti-aliased reduction (box of `f`, reading [`ROWS_PER_BLOCK`] of its rows beyond 4;
    /// then a tent over about the footprint) in four
    /// taps, whatever the ratio. For `r < 2` the taps read the image itself (2×2 for
    /// `r ≥ 1.5`, one tap below).
    pub fn sample(&self, image: &Image, n: usize, lo: f32, hi: f32) -> Vec<f32> {
        self.sample_with(image, n, lo, hi, false)
    }

    /// A cheaper, blurrier [`Crop::sample`] for a pass whose points only place the next
    /// crop (the first mesh pass of [`super::Detector::fit_box`]): the copy is box-reduced
    /// by `f = 2^⌈log2 r⌉` instead of `2^⌊log2 r⌋` (an output pixel spans `r / f ∈ (½, 1]`
    /// reduced pixels, so it is never less filtered than `sample`'s), and each output pixel
    /// is one bilinear tap at its centre instead of 2×2. At 1080p (a ~490 px face, r ≈ 3.8)
    /// that is about 16 M of a face fit's 238 M instructions.
    pub fn sample_coarse(&self, image: &Image, n: usize, lo: f32, hi: f32) -> Vec<f32> {
        self.sample_with(image, n, lo, hi, true)
    }

    fn sample_with(&self, image: &Image, n: usize, lo: f32, hi: f32, coarse: bool) -> Vec<f32> {
        let ratio = self.side / n as f32;
        let f = if coarse && ratio > 1.0 {
            1usize << (ratio.log2().ceil() as u32).min(8)
        } else if ratio >= 2.0 {
            1usize << (ratio.log2().floor() as u32).min(8)
        } else {
            1
        };
        let k = if ratio >= 1.5 && !coarse { 2 } else { 1 };
        let (s, c) = self.angle.sin_cos();
        // Image position of crop pixel (i, j)'s corner: linear in i, j (one step is `ratio`).
        let ex = Vec2::new(c, s) * ratio;
        let ey = Vec2::new(-s, c) * ratio;
        let origin = self.centre - (ex + ey) * (n as f32 / 2.0);
        let encode = Encoder::new(image.space);
        let grid = Grid { n, k, lo, hi, encode: &encode };
        if f > 1 {
            let r = Reduced::new(image, self, f);
            // The same lattice in the reduced image's pixel coordinates (an affine map).
            let inv = 1.0 / f as f32;
            grid.run(r.to_grid(origin), ex * inv, ey * inv, &r.px, r.w, r.h, |v: Vec4| v)
        } else {
            let (w, h) = image.dimensions();
            grid.run(origin, ex, ey, image.pixels(), w, h, |v: [f32; 3]| Vec4::new(v[0], v[1], v[2], 0.0))
        }
    }
}

/// An `n`×`n` RGB tensor (CHW, as [`Crop::sample`] gives) with its columns reversed: the
/// crop in a mirror.
pub fn mirrored(t: &[f32], n: usize) -> Vec<f32> {
    t.chunks_exact(n).flat_map(|row| row.iter().rev().copied()).collect()
}

/// The output lattice of [`Crop::sample`]: `n`×`n` pixels (CHW), each the mean of k×k taps.
struct Grid<'a> {
    n: usize,
    k: usize,
    lo: f32,
    hi: f32,
    encode: &'a Encoder,
}

impl Grid<'_> {
    /// Pixel (i, j) averages bilinear taps of `px` (`w`×`h`, read by `load`) at
    /// `origin + ex (i + (a + ½)/k) + ey (j + (b + ½)/k)`.
    ///
    /// A row whose taps all have their 2×2 footprint inside `px` skips the clamp and the
    /// bounds test per tap ([`bilinear_inside`]; same arithmetic, so the same values).
    /// The tap positions along a row are monotone in i (one product and two sums, each
    /// rounded monotonically), so the row's two end pixels decide for all of it.
    #[allow(clippy::too_many_arguments)]
    fn run<P: Copy>(
        &self,
        origin: Vec2,
        ex: Vec2,
        ey: Vec2,
        px: &[P],
        w: usize,
        h: usize,
        load: impl Fn(P) -> Vec4 + Copy,
    ) -> Vec<f32> {
        let (n, k) = (self.n, self.k);
        let sub: Vec<Vec2> = (0..k * k)
            .map(|t| ex * (((t % k) as f32 + 0.5) / k as f32) + ey * (((t / k) as f32 + 0.5) / k as f32))
            .collect();
        let inv = 1.0 / (k * k) as f32;
        // Inside with a margin: `floor_i` may round x just below an integer up to it.
        let hi = Vec2::new(w as f32 - 1.5, h as f32 - 1.5);
        let inside = |q: Vec2| q.cmpge(Vec2::ZERO).all() && q.cmplt(hi).all();
        let mut out = vec![0.0f32; n * n * 3];
        let (r, gb) = out.split_at_mut(n * n);
        let (g, b) = gb.split_at_mut(n * n);
        let rows = r.chunks_exact_mut(n).zip(g.chunks_exact_mut(n)).zip(b.chunks_exact_mut(n));
        for (j, ((r, g), b)) in rows.enumerate() {
            let start = origin + ey * j as f32;
            let last = start + ex * (n - 1) as f32;
            let fast = sub.iter().all(|d| inside(start + *d) && inside(last + *d));
            wide(
                #[inline(always)]
                || {
                    for (i, ((r, g), b)) in r.iter_mut().zip(g.iter_mut()).zip(b.iter_mut()).enumerate() {
                        let corner = start + ex * i as f32;
                        let acc = if fast {
                            sub.iter()
                                .fold(Vec4::ZERO, |acc, d| acc + bilinear_inside(px, w, corner + *d, load))
                        } else {
                            sub.iter()
                                .fold(Vec4::ZERO, |acc, d| acc + bilinear_by(px, w, h, corner + *d, load))
                        } * inv;
                        let e = self.encode.apply([acc.x, acc.y, acc.z]);
                        for (o, e) in [r, g, b].into_iter().zip(e) {
                            *o = self.lo + (self.hi - self.lo) * e.clamp(0.0, 1.0);
                        }
                    }
                },
            );
        }
        out
    }
}

/// `⌊x⌋` for `x ≥ −2` (the callers clamp there): truncation of the shifted value
/// (`f32::floor` is a libm call on the baseline x86-64 target, which has no
/// rounding instruction).
#[inline]
fn floor_i(x: f32) -> i32 {
    (x + 2.0) as i32 - 2
}

/// Bilinear sample of `px` (`w`×`h`, pixel centres at integers, each pixel read as a
/// [`Vec4`] by `load`) at `p`; outside is black.
#[inline]
fn bilinear_by<P: Copy>(px: &[P], w: usize, h: usize, p: Vec2, load: impl Fn(P) -> Vec4) -> Vec4 {
    // Beyond a pixel outside the image every tap is black: clamping there changes nothing
    // (and maps NaN to the edge).
    let p = p.clamp(Vec2::splat(-2.0), Vec2::new(w as f32 + 1.0, h as f32 + 1.0));
    let (xi, yi) = (floor_i(p.x), floor_i(p.y));
    let (fx, fy) = (p.x - xi as f32, p.y - yi as f32);
    let (w32, h32) = (w as i32, h as i32);
    if xi >= 0 && yi >= 0 && xi + 1 < w32 && yi + 1 < h32 {
        // The whole 2×2 footprint inside: no per-tap checks.
        let i = yi as usize * w + xi as usize;
        let top = load(px[i]).lerp(load(px[i + 1]), fx);
        let bottom = load(px[i + w]).lerp(load(px[i + w + 1]), fx);
        return top.lerp(bottom, fy);
    }
    let mut acc = Vec4::ZERO;
    for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
        for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
            let (x, y) = (xi + dx, yi + dy);
            if x >= 0 && y >= 0 && x < w32 && y < h32 {
                acc += load(px[y as usize * w + x as usize]) * (wx * wy);
            }
        }
    }
    acc
}

/// [`bilinear_by`] at a point whose 2×2 footprint is known to lie inside `px` (the
/// caller checks): the same arithmetic without the clamp and the bounds test.
#[inline(always)]
fn bilinear_inside<P: Copy>(px: &[P], w: usize, p: Vec2, load: impl Fn(P) -> Vec4) -> Vec4 {
    let (xi, yi) = (floor_i(p.x), floor_i(p.y));
    let (fx, fy) = (p.x - xi as f32, p.y - yi as f32);
    let quad = &px[yi as usize * w + xi as usize..][..w + 2];
    let top = load(quad[0]).lerp(load(quad[1]), fx);
    let bottom = load(quad[w]).lerp(load(quad[w + 1]), fx);
    top.lerp(bottom, fy)
}

/// Rows of a block that [`Reduced`] reads, at most: beyond `f = 4` a block reads four of
/// its rows, evenly spaced, each standing for `f / 4` rows. Summing the rows is
/// memory-bound, and the detector's input (the whole frame, `f = 8` at 1080p, 16 at 4K)
/// is the largest read of a detection: this halves it at 1080p (~1 ms of ~19 here) and
/// quarters it at 4K. Columns are all read (they share cache lines anyway). The
/// vertical filter is then a 4-tap comb rather than a box; in front of the 2×2 tent
/// taps that follow, its aliasing is of near-pixel-frequency vertical detail only.
const ROWS_PER_BLOCK: usize = 4;

/// The region of an image under a crop, reduced by `f` with an f×f box filter (pixels
/// outside the image count as black; beyond f = 4 the box reads [`ROWS_PER_BLOCK`] rows
/// of each block), and where its pixels sit in the image.
struct Reduced {
    /// RGB and a zero, so that a tap is four-wide arithmetic.
    px: Vec<Vec4>,
    w: usize,
    h: usize,
    /// Image position of reduced pixel (0, 0)'s block corner.
    x0: i64,
    y0: i64,
    f: usize,
    /// Row of a block's centre, from its first row: the mean of the rows read.
    cy: f32,
}

impl Reduced {
    fn new(image: &Image, crop: &Crop, f: usize) -> Self {
        let (iw, ih) = image.dimensions();
        let corners = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE].map(|q| crop.to_image(q));
        let lo = corners.iter().fold(Vec2::splat(f32::MAX), |m, p| m.min(*p));
        let hi = corners.iter().fold(Vec2::splat(f32::MIN), |m, p| m.max(*p));
        // The crop's box and a margin of two reduced pixels, clipped to the image
        // (outside it every block is black, as `bilinear` outside the copy).
        // The blocks sit on the image's own grid of f×f blocks (x0, y0 multiples of f),
        // not on the crop's corner: as the crop moves, the values it samples do not
        // change with the blocks' phase (tracking would jitter with it).
        let margin = 2 * f as i64;
        let x0 = (lo.x.floor() as i64 - margin).max(0) / f as i64 * f as i64;
        let y0 = (lo.y.floor() as i64 - margin).max(0) / f as i64 * f as i64;
        let x1 = (hi.x.ceil() as i64 + margin).min(iw as i64);
        let y1 = (hi.y.ceil() as i64 + margin).min(ih as i64);
        let w = ((x1 - x0).max(0) as usize).div_ceil(f);
        let h = ((y1 - y0).max(0) as usize).div_ceil(f);
        let src = image.pixels();
        // Every `step`-th row of a block from `first` (each standing for `step` rows).
        let step = (f / ROWS_PER_BLOCK).max(1);
        let first = step / 2;
        let cy = first as f32 + (f - step) as f32 / 2.0;
        let inv = step as f32 / (f * f) as f32;
        let mut px = vec![Vec4::ZERO; w * h];
        // Each reduced row: its image rows summed into one row, then its blocks of f.
        let (xa, xb) = (x0 as usize, x1.max(x0) as usize);
        let mut line = vec![0.0f32; 3 * (xb - xa)];
        for (r, row) in px.chunks_mut(w.max(1)).enumerate() {
            let ys = (y0 as usize + r * f + first..(y0 as usize + (r + 1) * f).min(ih)).step_by(step);
            // Flat f32 slices: one vector add per 4 or 8 values.
            let rows = ys.map(|y| src[y * iw + xa..y * iw + xb].as_flattened());
            wide(
                #[inline(always)]
                || reduce_row(rows, &mut line, f, inv, row),
            );
        }
        Reduced { px, w, h, x0, y0, f, cy }
    }

    /// Image point → reduced pixel coordinates (reduced pixel (i, j) is centred on the
    /// image point `(x0 + i f + (f − 1)/2, y0 + j f + cy)`; `cy = (f − 1)/2` when every
    /// row is read).
    fn to_grid(&self, p: Vec2) -> Vec2 {
        let f = self.f as f32;
        let half = (f - 1.0) / 2.0;
        Vec2::new((p.x - self.x0 as f32 - half) / f, (p.y - self.y0 as f32 - self.cy) / f)
    }
}

/// One reduced row of [`Reduced::new`]: the image rows `rows` (flat RGB, the ones read
/// of one reduced row) summed into `line`, then each block of `f` pixels of it summed
/// and scaled by `inv` into `out`. The first row is copied rather than added to zeros (the same
/// values: `0 + v = v`).
#[inline(always)]
fn reduce_row<'a>(
    mut rows: impl Iterator<Item = &'a [f32]>,
    line: &mut [f32],
    f: usize,
    inv: f32,
    out: &mut [Vec4],
) {
    match rows.next() {
        Some(first) => line.copy_from_slice(first),
        None => line.fill(0.0),
    }
    for from in rows {
        for (l, p) in line.iter_mut().zip(from) {
            *l += *p;
        }
    }
    for (o, block) in out.iter_mut().zip(line.chunks(3 * f)) {
        let mut acc = [0.0f32; 3];
        for p in block.chunks_exact(3) {
            for ch in 0..3 {
                acc[ch] += p[ch];
            }
        }
        *o = Vec4::new(acc[0], acc[1], acc[2], 0.0) * inv;
    }
}

/// Averaged crop pixels (in the image's space) to sRGB-encoded values. An sRGB image
/// is passed through (its values are already encoded: converting them to sRGB would
/// decode and re-encode, six `powf` per pixel, which cost more than the sampling).
/// Linear images go through the linear-Rec.709 matrix (identity for `lin_rec709`) and
/// a table of the sRGB encoding.
enum Encoder {
    Encoded,
    /// `linear_to_srgb` at `i / TABLE` for i in 0..=TABLE, interpolated linearly: within
    /// 2e-5 of the formula on [0, 1] (the toe is linear; the curve's second derivative
    /// bounds the rest), far below the 8-bit steps the models were trained on.
    Table {
        to_linear: Conversion,
        table: Vec<f32>,
    },
    /// `raw` data: the conversion as it is.
    Convert(Conversion),
}

const TABLE: usize = 4096;

impl Encoder {
    fn new(space: ColourSpace) -> Self {
        match space {
            ColourSpace::Srgb => Encoder::Encoded,
            ColourSpace::Raw => Encoder::Convert(Conversion::new(space, ColourSpace::Srgb)),
            _ => Encoder::Table {
                to_linear: Conversion::new(space, ColourSpace::LinRec709),
                table: (0..=TABLE).map(|i| linear_to_srgb(i as f32 / TABLE as f32)).collect(),
            },
        }
    }

    #[inline]
    fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        match self {
            Encoder::Encoded => p,
            Encoder::Table { to_linear, table } => {
                let p = if to_linear.is_identity() { p } else { to_linear.apply(p) };
                p.map(|v| {
                    // Encoded values are clamped to [0, 1] afterwards; so are these.
                    let x = v.clamp(0.0, 1.0) * TABLE as f32;
                    let i = (x as usize).min(TABLE - 1);
                    let frac = x - i as f32;
                    table[i] + frac * (table[i + 1] - table[i])
                })
            }
            Encoder::Convert(c) => c.apply(p),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_crop_inverts_to_image() {
        let c = Crop { centre: Vec2::new(40.0, 30.0), side: 50.0, angle: 0.3 };
        for q in [Vec2::ZERO, Vec2::new(0.2, 0.9), Vec2::ONE] {
            assert!((c.to_crop(c.to_image(q)) - q).length() < 1e-5);
        }
        // The crop's centre is the ROI's centre; its x axis runs along the angle.
        assert!((c.to_image(Vec2::splat(0.5)) - c.centre).length() < 1e-5);
        let d = c.to_image(Vec2::new(1.0, 0.5)) - c.centre;
        assert!((d.y.atan2(d.x) - 0.3).abs() < 1e-5);
    }

    #[test]
    fn mirroring_reverses_each_row_and_twice_is_identity() {
        for n in [1usize, 2, 3, 5] {
            let t: Vec<f32> = (0..n * n * 3).map(|v| v as f32).collect();
            let m = mirrored(&t, n);
            for y in 0..n {
                for x in 0..n {
                    for c in 0..3 {
                        assert_eq!(
                            m[(c * n + y) * n + x],
                            t[(c * n + y) * n + n - 1 - x],
                            "n {n} ({x}, {y}) {c}"
                        );
                    }
                }
            }
            assert_eq!(mirrored(&m, n), t);
        }
    }

    #[test]
    fn sampling_an_axis_aligned_crop_reads_the_pixels() {
        // A 4×4 sRGB image whose red channel is x/3; a crop equal to the image.
        let img = Image::from_fn(4, 4, ColourSpace::Srgb, |x, _| [x as f32 / 3.0, 0.0, 1.0]);
        let t = Crop::whole(4, 4).sample(&img, 4, 0.0, 1.0);
        // CHW: red is plane 0, blue plane 2 (16 values on).
        for i in 0..4 {
            assert!((t[i] - i as f32 / 3.0).abs() < 1e-5, "{i}: {}", t[i]);
            assert!((t[32 + i] - 1.0).abs() < 1e-5);
            assert!(t[16 + i].abs() < 1e-5);
        }
        // Letterboxed: a 4×2 image in a 4×4 square has black rows above and below.
        let wide = Image::from_fn(4, 2, ColourSpace::Srgb, |_, _| [1.0, 1.0, 1.0]);
        let t = Crop::whole(4, 2).sample(&wide, 4, -1.0, 1.0);
        assert_eq!(t[0], -1.0);
        assert!((t[4 + 1] - 1.0).abs() < 1e-5, "{}", t[4 + 1]);
    }

    #[test]
    fn the_encoding_table_follows_the_srgb_formula() {
        let e = Encoder::new(ColourSpace::LinRec709);
        let mut worst = 0.0f32;
        for i in 0..=20_000 {
            let v = i as f32 / 20_000.0;
            worst = worst.max((e.apply([v; 3])[0] - linear_to_srgb(v)).abs());
        }
        assert!(worst < 2e-5, "{worst}");
        let out = e.apply([-0.5, 1.5, 0.0]);
        assert!(out[0] == 0.0 && (out[1] - 1.0).abs() < 1e-6 && out[2] == 0.0, "{out:?}");
    }

    #[test]
    fn simd_dispatch_gives_the_baseline_bits() {
        // The row sums and taps run for the CPU's widest extension (`crate::simd::wide`);
        // forced to the baseline build they must give the same bits. A linear image
        // (encoded through the table) under crops at f = 1, 2 and 8 (4 rows of 8 read),
        // one of them partly outside the image.
        use std::sync::atomic::Ordering;
        let img = Image::from_fn(700, 500, ColourSpace::LinRec709, |x, y| {
            [(x as f32 * 0.013).sin().abs(), (y as f32 * 0.007).cos().abs(), ((x * y) % 97) as f32 / 97.0]
        });
        for (centre, side) in [((350.0, 250.0), 60.0), ((300.0, 200.0), 120.0), ((500.0, 100.0), 420.0)] {
            let crop = Crop { centre: Vec2::new(centre.0, centre.1), side, angle: 0.3 };
            let wide = crop.sample(&img, 48, -1.0, 1.0);
            crate::simd::BASELINE_ONLY.store(true, Ordering::Relaxed);
            let base = crop.sample(&img, 48, -1.0, 1.0);
            crate::simd::BASELINE_ONLY.store(false, Ordering::Relaxed);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
            assert_eq!(bits(&wide), bits(&base), "side {side}");
        }
    }

    /// A smooth linear image of sines whose frequencies scale with `k`.
    fn smooth_image(iw: usize, ih: usize, k: f32) -> Image {
        Image::from_fn(iw, ih, ColourSpace::LinRec709, |x, y| {
            let (x, y) = (x as f32 * k, y as f32 * k);
            [0.3 + 0.2 * (x * 0.02).sin(), 0.4 + 0.2 * (y * 0.03).cos(), 0.2 + 0.1 * ((x + y) * 0.01).sin()]
        })
    }

    #[test]
    fn the_coarse_sampling_matches_the_fine_one_on_smooth_images() {
        // Coarse: a box of 2^⌈log2 r⌉ and one tap; fine: 2^⌊log2 r⌋ and 2×2 taps. On a
        // smooth image both are the local mean, so they agree closely; on a constant one
        // exactly (up to the encoding).
        let (iw, ih) = (900, 700);
        let img = smooth_image(iw, ih, 0.5);
        let flat = Image::from_fn(iw, ih, ColourSpace::LinRec709, |_, _| [0.25, 0.5, 0.125]);
        for side in [60.0, 150.0, 400.0] {
            let crop = Crop { centre: Vec2::new(450.0, 350.0), side, angle: -0.3 };
            let (fine, coarse) = (crop.sample(&img, 48, 0.0, 1.0), crop.sample_coarse(&img, 48, 0.0, 1.0));
            let worst = fine.iter().zip(&coarse).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
            assert!(worst < 5e-3, "side {side}: {worst}");
            let (fine, coarse) = (crop.sample(&flat, 48, 0.0, 1.0), crop.sample_coarse(&flat, 48, 0.0, 1.0));
            let worst = fine.iter().zip(&coarse).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
            assert!(worst < 1e-5, "flat, side {side}: {worst}");
        }
    }

    #[test]
    fn a_reduced_crop_samples_like_the_full_resolution_one() {
        // A smooth image (so the box pre-filter and the taps see the same values)
        // sampled by a turned crop 4× larger than the tensor (a 4× box, then 2×2 taps)
        // and 8.3× (an 8× box reading 4 of its 8 rows), against the 4×4 bilinear average
        // of the full-resolution image over the same footprint.
        let (iw, ih) = (900, 700);
        let img = smooth_image(iw, ih, 1.0);
        for side in [192.0, 400.0] {
            let crop = Crop { centre: Vec2::new(450.0, 350.0), side, angle: 0.2 };
            let n = 48;
            let fast = crop.sample(&img, n, 0.0, 1.0);
            // Reference: 4×4 taps on the full image, no reduction.
            let (s, c) = crop.angle.sin_cos();
            let step = crop.side / n as f32;
            let (ex, ey) = (Vec2::new(c, s) * step, Vec2::new(-s, c) * step);
            let origin = crop.centre - (ex + ey) * (n as f32 / 2.0);
            let mut worst = 0.0f32;
            for j in 0..n {
                for i in 0..n {
                    let mut acc = [0.0f32; 3];
                    for b in 0..4 {
                        for a in 0..4 {
                            let p = origin
                                + ex * (i as f32 + (a as f32 + 0.5) / 4.0)
                                + ey * (j as f32 + (b as f32 + 0.5) / 4.0);
                            let v = bilinear_by(img.pixels(), iw, ih, p, |v: [f32; 3]| {
                                Vec4::from((v[0], v[1], v[2], 0.0))
                            });
                            for ch in 0..3 {
                                acc[ch] += v[ch] / 16.0;
                            }
                        }
                    }
                    for ch in 0..3 {
                        worst = worst.max((fast[(ch * n + j) * n + i] - linear_to_srgb(acc[ch])).abs());
                    }
                }
            }
            assert!(worst < 2e-3, "side {side}: {worst}");
        }
    }
}
