//! A rotated square region of an image and its sampling into a network input.
//!
//! Coordinates are the project's (0-based pixel centres, x right, y down; see
//! [`crate::landmarks`]). A crop of side `side` centred on `centre` and turned by `angle`
//! maps a normalised crop point `q ∈ [0, 1]²` to the image point
//! `centre + R(angle) · (q − ½) · side` (MediaPipe's rotated ROI, "face_landmark_front"
//! graph: the ROI's x axis runs along the line through the eyes).

use crate::colour::{ColourSpace, Conversion};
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
    pub fn sample(&self, image: &Image, n: usize, lo: f32, hi: f32) -> Vec<f32> {
        let conv = Conversion::new(image.space, ColourSpace::Srgb);
        let ratio = self.side / n as f32;
        let k = (ratio.round() as usize).clamp(1, 6);
        let (w, h) = image.dimensions();
        let px = image.pixels();
        let (s, c) = self.angle.sin_cos();
        let step = self.side / n as f32;
        // Image position of crop pixel (i, j) sub-sample (a, b): linear in i, j.
        let ex = Vec2::new(c, s) * step;
        let ey = Vec2::new(-s, c) * step;
        let origin = self.centre - (ex + ey) * (n as f32 / 2.0);
        let bilinear = |p: Vec2| -> [f32; 3] {
            let x0 = p.x.floor();
            let y0 = p.y.floor();
            let fx = p.x - x0;
            let fy = p.y - y0;
            let mut acc = [0.0f32; 3];
            for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
                for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
                    let xi = x0 as i64 + dx;
                    let yi = y0 as i64 + dy;
                    if xi < 0 || yi < 0 || xi >= w as i64 || yi >= h as i64 {
                        continue;
                    }
                    let v = px[yi as usize * w + xi as usize];
                    let wt = wx * wy;
                    for ch in 0..3 {
                        acc[ch] += wt * v[ch];
                    }
                }
            }
            acc
        };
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
                        let s = bilinear(p);
                        for ch in 0..3 {
                            acc[ch] += s[ch];
                        }
                    }
                }
                let e = conv.apply([acc[0] * inv, acc[1] * inv, acc[2] * inv]);
                let o = (j * n + i) * 3;
                for ch in 0..3 {
                    out[o + ch] = lo + (hi - lo) * e[ch].clamp(0.0, 1.0);
                }
            }
        }
        out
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
}
