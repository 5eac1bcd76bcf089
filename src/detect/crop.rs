//! A rotated square region of an image and its sampling into a network input.
//!
//! Coordinates are the project's (0-based pixel centres, x right, y down; see
//! [`crate::landmarks`]). A crop of side `side` centred on `centre` and turned by `angle`
//! maps a normalised crop point `q ∈ [0, 1]²` to the image point
//! `centre + R(angle) · (q − ½) · side` (MediaPipe's rotated ROI, "face_landmark_front"
//! graph: the ROI's x axis runs along the line through the eyes).

use crate::colour::{linear_to_srgb, ColourSpace, Conversion};
use crate::image::Image;
use glam::Vec2;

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
    /// When the crop is larger than `n` pixels each output pixel averages a k×k grid of
    /// bilinear samples (k ≈ side / n, at most 6) so that the reduction does not alias.
    /// For a reduction by 2 or more the samples are taken from a box-filtered copy of
    /// the crop's region reduced by `f = 2^⌊log2(side / n)⌋` ([`Reduced`]), with
    /// k ≈ side / (n f): the same average over the same footprint, in a few taps.
    pub fn sample(&self, image: &Image, n: usize, lo: f32, hi: f32) -> Vec<f32> {
        let ratio = self.side / n as f32;
        let f = if ratio >= 4.0 { 1usize << (ratio.log2().floor() as u32 - 1).min(8) } else { 1 };
        let reduced = (f > 1).then(|| Reduced::new(image, self, f));
        let k = ((ratio / f as f32).round() as usize).clamp(1, 6);
        let (s, c) = self.angle.sin_cos();
        let step = self.side / n as f32;
        // Image position of crop pixel (i, j) sub-sample (a, b): linear in i, j.
        let ex = Vec2::new(c, s) * step;
        let ey = Vec2::new(-s, c) * step;
        let origin = self.centre - (ex + ey) * (n as f32 / 2.0);
        let encode = Encoder::new(image.space);
        let mut out = vec![0.0f32; n * n * 3];
        let inv = 1.0 / (k * k) as f32;
        for j in 0..n {
            for i in 0..n {
                let mut acc = [0.0f32; 3];
                for b in 0..k {
                    for a in 0..k {
                        let u = i as f32 + (a as f32 + 0.5) / k as f32;
                        let v = j as f32 + (b as f32 + 0.5) / k as f32;
                        let p = origin + ex * u + ey * v;
                        let s = match &reduced {
                            Some(r) => r.bilinear(p),
                            None => bilinear(image.pixels(), image.width(), image.height(), p),
                        };
                        for ch in 0..3 {
                            acc[ch] += s[ch];
                        }
                    }
                }
                let e = encode.apply([acc[0] * inv, acc[1] * inv, acc[2] * inv]);
                let o = (j * n + i) * 3;
                for ch in 0..3 {
                    out[o + ch] = lo + (hi - lo) * e[ch].clamp(0.0, 1.0);
                }
            }
        }
        out
    }
}

/// Bilinear sample of `px` (`w`×`h`, pixel centres at integers) at `p`; outside is black.
#[inline]
fn bilinear(px: &[[f32; 3]], w: usize, h: usize, p: Vec2) -> [f32; 3] {
    let x0 = p.x.floor();
    let y0 = p.y.floor();
    let (fx, fy) = (p.x - x0, p.y - y0);
    let (xi, yi) = (x0 as i64, y0 as i64);
    let mut acc = [0.0f32; 3];
    if xi >= 0 && yi >= 0 && xi + 1 < w as i64 && yi + 1 < h as i64 {
        // The whole 2×2 footprint inside: no per-tap checks.
        let i = yi as usize * w + xi as usize;
        let (p00, p10, p01, p11) = (px[i], px[i + 1], px[i + w], px[i + w + 1]);
        for ch in 0..3 {
            let top = p00[ch] + fx * (p10[ch] - p00[ch]);
            let bottom = p01[ch] + fx * (p11[ch] - p01[ch]);
            acc[ch] = top + fy * (bottom - top);
        }
        return acc;
    }
    for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
        for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
            let (x, y) = (xi + dx, yi + dy);
            if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                continue;
            }
            let v = px[y as usize * w + x as usize];
            for ch in 0..3 {
                acc[ch] += wx * wy * v[ch];
            }
        }
    }
    acc
}

/// The region of an image under a crop, reduced by `f` with an f×f box filter (pixels
/// outside the image count as black), and where its pixels sit in the image.
struct Reduced {
    px: Vec<[f32; 3]>,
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
        let margin = 2 * f as i64;
        let x0 = (lo.x.floor() as i64 - margin).max(0);
        let y0 = (lo.y.floor() as i64 - margin).max(0);
        let x1 = (hi.x.ceil() as i64 + margin).min(iw as i64);
        let y1 = (hi.y.ceil() as i64 + margin).min(ih as i64);
        let w = ((x1 - x0).max(0) as usize).div_ceil(f);
        let h = ((y1 - y0).max(0) as usize).div_ceil(f);
        let src = image.pixels();
        let inv = 1.0 / (f * f) as f32;
        let mut px = vec![[0.0f32; 3]; w * h];
        for (r, row) in px.chunks_mut(w.max(1)).enumerate() {
            let ys = (y0 as usize + r * f)..(y0 as usize + (r + 1) * f).min(ih);
            for (q, o) in row.iter_mut().enumerate() {
                let xs = (x0 as usize + q * f)..(x0 as usize + (q + 1) * f).min(iw);
                let mut acc = [0.0f32; 3];
                for y in ys.clone() {
                    for p in &src[y * iw + xs.start..y * iw + xs.end] {
                        for ch in 0..3 {
                            acc[ch] += p[ch];
                        }
                    }
                }
                *o = acc.map(|v| v * inv);
            }
        }
        Reduced { px, w, h, x0, y0, f }
    }

    /// Bilinear sample at image point `p` (reduced pixel (i, j) is centred on the
    /// image point `(x0 + i f + (f − 1)/2, y0 + j f + (f − 1)/2)`).
    fn bilinear(&self, p: Vec2) -> [f32; 3] {
        let f = self.f as f32;
        let half = (f - 1.0) / 2.0;
        let q = Vec2::new((p.x - self.x0 as f32 - half) / f, (p.y - self.y0 as f32 - half) / f);
        bilinear(&self.px, self.w, self.h, q)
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
        // A smooth image (so the box pre-filter and the k×k taps see the same values)
        // sampled by a turned crop 4× larger than the tensor, against the k×k bilinear
        // average of the full-resolution image the reduction stands for.
        let img = Image::from_fn(400, 300, ColourSpace::LinRec709, |x, y| {
            let (x, y) = (x as f32, y as f32);
            [0.3 + 0.2 * (x * 0.02).sin(), 0.4 + 0.2 * (y * 0.03).cos(), 0.2 + 0.1 * ((x + y) * 0.01).sin()]
        });
        let crop = Crop { centre: Vec2::new(200.0, 150.0), side: 192.0, angle: 0.2 };
        let n = 48;
        let fast = crop.sample(&img, n, 0.0, 1.0);
        // Reference: the same taps on the full image (k = 4, no reduction).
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
                        let v = bilinear(img.pixels(), 400, 300, p);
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
