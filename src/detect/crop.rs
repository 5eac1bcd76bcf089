//! A rotated square region of an image and its sampling into a network input.
//!
//! Coordinates are the project's (0-based pixel centres, x right, y down; see
//! [`crate::landmarks`]). A crop of side `side` centred on `centre` and turned by `angle`
//! maps a normalised crop point `q ∈ [0, 1]²` to the image point
//! `centre + R(angle) · (q − ½) · side` (MediaPipe's rotated ROI, "face_landmark_front"
//! graph: the ROI's x axis runs along the line through the eyes).

use crate::colour::{linear_to_srgb, ColourSpace, Conversion};
use crate::image::Image;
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

    /// Samples the crop into an `n`×`n` RGB tensor (HWC, row-major) of sRGB-encoded
    /// values mapped linearly from [0, 1] to [lo, hi]; outside the image is black.
    /// An output pixel spans `r = side / n` image pixels. For `r ≥ 2` the samples come
    /// from a box-filtered copy of the crop's region reduced by `f = 2^⌊log2 r⌋`
    /// ([`Reduced`]), so that an output pixel spans `r / f ∈ [1, 2)` reduced pixels, and
    /// each output pixel averages 2×2 bilinear samples spread over its footprint: an
    /// anti-aliased reduction (box of `f`, then a tent over about the footprint) in four
    /// taps, whatever the ratio. For `r < 2` the taps read the image itself (2×2 for
    /// `r ≥ 1.5`, one tap below).
    pub fn sample(&self, image: &Image, n: usize, lo: f32, hi: f32) -> Vec<f32> {
        let ratio = self.side / n as f32;
        let f = if ratio >= 2.0 { 1usize << (ratio.log2().floor() as u32).min(8) } else { 1 };
        let k = if ratio >= 1.5 { 2 } else { 1 };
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
            let tap = |q| bilinear_by(&r.px, r.w, r.h, q, |v: Vec4| v);
            grid.run(r.to_grid(origin), ex * inv, ey * inv, tap)
        } else {
            let (w, h) = image.dimensions();
            let tap =
                |q| bilinear_by(image.pixels(), w, h, q, |v: [f32; 3]| Vec4::new(v[0], v[1], v[2], 0.0));
            grid.run(origin, ex, ey, tap)
        }
    }
}

/// The output lattice of [`Crop::sample`]: `n`×`n` pixels, each the mean of k×k taps.
struct Grid<'a> {
    n: usize,
    k: usize,
    lo: f32,
    hi: f32,
    encode: &'a Encoder,
}

impl Grid<'_> {
    /// Pixel (i, j) averages `tap` at `origin + ex (i + (a + ½)/k) + ey (j + (b + ½)/k)`.
    fn run(&self, origin: Vec2, ex: Vec2, ey: Vec2, tap: impl Fn(Vec2) -> Vec4) -> Vec<f32> {
        let (n, k) = (self.n, self.k);
        let sub: Vec<Vec2> = (0..k * k)
            .map(|t| ex * (((t % k) as f32 + 0.5) / k as f32) + ey * (((t / k) as f32 + 0.5) / k as f32))
            .collect();
        let inv = 1.0 / (k * k) as f32;
        let mut out = vec![0.0f32; n * n * 3];
        for (j, row) in out.chunks_exact_mut(n * 3).enumerate() {
            let start = origin + ey * j as f32;
            for (i, o) in row.chunks_exact_mut(3).enumerate() {
                let corner = start + ex * i as f32;
                let acc = sub.iter().fold(Vec4::ZERO, |acc, d| acc + tap(corner + *d)) * inv;
                let e = self.encode.apply([acc.x, acc.y, acc.z]);
                for ch in 0..3 {
                    o[ch] = self.lo + (self.hi - self.lo) * e[ch].clamp(0.0, 1.0);
                }
            }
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

/// The region of an image under a crop, reduced by `f` with an f×f box filter (pixels
/// outside the image count as black), and where its pixels sit in the image.
struct Reduced {
    /// RGB and a zero, so that a tap is four-wide arithmetic.
    px: Vec<Vec4>,
    w: usize,
    h: usize,
    /// Image position of reduced pixel (0, 0)'s block corner.
    x0: i64,
    y0: i64,
    f: usize,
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
        let inv = 1.0 / (f * f) as f32;
        let mut px = vec![Vec4::ZERO; w * h];
        // Each reduced row: its f image rows summed into one row, then its blocks of f.
        let (xa, xb) = (x0 as usize, x1.max(x0) as usize);
        let mut line = vec![[0.0f32; 3]; xb - xa];
        for (r, row) in px.chunks_mut(w.max(1)).enumerate() {
            line.fill([0.0; 3]);
            for y in (y0 as usize + r * f)..(y0 as usize + (r + 1) * f).min(ih) {
                // Flat f32 slices: one vector add per 4 or 8 values.
                let from = src[y * iw + xa..y * iw + xb].as_flattened();
                for (l, p) in line.as_flattened_mut().iter_mut().zip(from) {
                    *l += *p;
                }
            }
            for (o, block) in row.iter_mut().zip(line.chunks(f)) {
                let mut acc = [0.0f32; 3];
                for p in block {
                    for ch in 0..3 {
                        acc[ch] += p[ch];
                    }
                }
                *o = Vec4::new(acc[0], acc[1], acc[2], 0.0) * inv;
            }
        }
        Reduced { px, w, h, x0, y0, f }
    }

    /// Image point → reduced pixel coordinates (reduced pixel (i, j) is centred on the
    /// image point `(x0 + i f + (f − 1)/2, y0 + j f + (f − 1)/2)`).
    fn to_grid(&self, p: Vec2) -> Vec2 {
        let f = self.f as f32;
        let half = (f - 1.0) / 2.0;
        Vec2::new((p.x - self.x0 as f32 - half) / f, (p.y - self.y0 as f32 - half) / f)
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
    fn sampling_an_axis_aligned_crop_reads_the_pixels() {
        // A 4×4 sRGB image whose red channel is x/3; a crop equal to the image.
        let img = Image::from_fn(4, 4, ColourSpace::Srgb, |x, _| [x as f32 / 3.0, 0.0, 1.0]);
        let t = Crop::whole(4, 4).sample(&img, 4, 0.0, 1.0);
        for i in 0..4 {
            assert!((t[i * 3] - i as f32 / 3.0).abs() < 1e-5, "{i}: {}", t[i * 3]);
            assert!((t[i * 3 + 2] - 1.0).abs() < 1e-5);
        }
        // Letterboxed: a 4×2 image in a 4×4 square has black rows above and below.
        let wide = Image::from_fn(4, 2, ColourSpace::Srgb, |_, _| [1.0, 1.0, 1.0]);
        let t = Crop::whole(4, 2).sample(&wide, 4, -1.0, 1.0);
        assert_eq!(t[0], -1.0);
        assert!((t[(4 + 1) * 3] - 1.0).abs() < 1e-5, "{}", t[(4 + 1) * 3]);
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
    fn a_reduced_crop_samples_like_the_full_resolution_one() {
        // A smooth image (so the box pre-filter and the taps see the same values)
        // sampled by a turned crop 4× larger than the tensor (a 4× box, then 2×2 taps),
        // against the 4×4 bilinear average of the full-resolution image over the same
        // footprint.
        let img = Image::from_fn(400, 300, ColourSpace::LinRec709, |x, y| {
            let (x, y) = (x as f32, y as f32);
            [0.3 + 0.2 * (x * 0.02).sin(), 0.4 + 0.2 * (y * 0.03).cos(), 0.2 + 0.1 * ((x + y) * 0.01).sin()]
        });
        let crop = Crop { centre: Vec2::new(200.0, 150.0), side: 192.0, angle: 0.2 };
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
                        let v = bilinear_by(img.pixels(), 400, 300, p, |v: [f32; 3]| {
                            Vec4::from((v[0], v[1], v[2], 0.0))
                        });
                        for ch in 0..3 {
                            acc[ch] += v[ch] / 16.0;
                        }
                    }
                }
                for ch in 0..3 {
                    worst = worst.max((fast[(j * n + i) * 3 + ch] - linear_to_srgb(acc[ch])).abs());
                }
            }
        }
        assert!(worst < 2e-3, "{worst}");
    }
}
