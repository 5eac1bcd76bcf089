//! Before/after exposure and white-balance matching (DESIGN.md "Pre-processing";
//! the paper assumes A and A* were shot under the same light, §3.1).
//!
//! A and A* of one example share their geometry, but a camera's auto-exposure or
//! white balance may differ between the two shots. Where make-up does not touch the
//! face (hair, background, clothes, and most of the skin under a light foundation)
//! `a* = g·a` per channel, so the per-channel gain `g` is the **mode** of the log
//! ratios `ln(a*/a)` over those pixels: make-up moves its pixels' ratios away from
//! the mode, clipped and noise-level pixels are excluded before.
//!
//! Estimator per channel:
//! 1. valid pixels: `untouched > 0.5`, both values finite, above a relative noise
//!    floor (2 % of the channel's median over the candidates) and below a relative
//!    clip level (99.5 % of the channel's maximum in that image);
//! 2. the half-sample mode of the log ratios (Bickel & Frühwirth 2006), robust to
//!    up to half of the samples being make-up or misregistered;
//! 3. a robust scale σ = 1.4826·MAD about the mode (Hampel 1974), and the mean of
//!    the samples within 2.5σ of the centre, re-centred twice (a trimmed mean that
//!    averages the noise down once the outliers are gone).
//!
//! Exposure: everything is a function of ratios and of relative thresholds, so
//! scaling A and A* by the same k leaves the gain unchanged, and scaling A* alone by
//! k multiplies it by k.

use crate::error::{Error, Result};
use crate::image::{Image, Plane};
use rayon::prelude::*;

/// Upper bound on the samples used per channel (a deterministic stride above it).
const MAX_SAMPLES: usize = 1 << 20;

/// A per-channel gain estimate with its diagnostics.
#[derive(Clone, Debug, PartialEq)]
pub struct GainEstimate {
    /// `a* ≈ gain · a` per channel (R, G, B).
    pub gain: [f32; 3],
    /// Valid samples per channel.
    pub samples: [usize; 3],
    /// Samples inside the final trimming window per channel.
    pub inliers: [usize; 3],
    /// Robust spread (σ of the log ratio) per channel.
    pub log_sigma: [f32; 3],
}

/// Per-channel gain `a* ≈ g·a` (module docs); `1.0` for a channel without valid
/// pixels, and `[1, 1, 1]` when the sizes differ. [`gain_estimate`] reports those
/// cases as errors instead.
pub fn estimate_gain(a: &Image, a_star: &Image, untouched: &Plane) -> [f32; 3] {
    match gain_estimate(a, a_star, untouched) {
        Ok(g) => g.gain,
        Err(_) => {
            let mut g = [1.0; 3];
            if a.dimensions() == a_star.dimensions()
                && (untouched.width(), untouched.height()) == a.dimensions()
            {
                for (c, gc) in g.iter_mut().enumerate() {
                    if let Some((m, _, _, _)) = channel_gain(a, a_star, untouched, c) {
                        *gc = m;
                    }
                }
            }
            g
        }
    }
}

/// [`estimate_gain`] with diagnostics; an error when the sizes differ or a channel
/// has fewer than 16 valid pixels.
pub fn gain_estimate(a: &Image, a_star: &Image, untouched: &Plane) -> Result<GainEstimate> {
    if a.dimensions() != a_star.dimensions() {
        return Err(Error::parameter(format!(
            "A is {}x{} but A* is {}x{}",
            a.width(),
            a.height(),
            a_star.width(),
            a_star.height()
        )));
    }
    if (untouched.width(), untouched.height()) != a.dimensions() {
        return Err(Error::parameter("the untouched mask does not have A's size"));
    }
    let mut out = GainEstimate { gain: [1.0; 3], samples: [0; 3], inliers: [0; 3], log_sigma: [0.0; 3] };
    let per_channel: Vec<_> = (0..3).into_par_iter().map(|c| channel_gain(a, a_star, untouched, c)).collect();
    for (c, found) in per_channel.into_iter().enumerate() {
        let (g, n, k, s) = found.ok_or_else(|| {
            Error::parameter(format!("too few valid pixels to match channel {c} of A and A*"))
        })?;
        out.gain[c] = g;
        out.samples[c] = n;
        out.inliers[c] = k;
        out.log_sigma[c] = s;
    }
    Ok(out)
}

/// Median of a non-empty slice (reorders it; O(n) selection, the same order
/// statistics as a sort).
fn median(v: &mut [f32]) -> f32 {
    let n = v.len();
    let (below, &mut upper, _) = v.select_nth_unstable_by(n / 2, f32::total_cmp);
    if n % 2 == 1 {
        upper
    } else {
        // The lower middle is the largest value below the upper one.
        0.5 * (below.iter().copied().fold(f32::NEG_INFINITY, f32::max) + upper)
    }
}

/// Half-sample mode of sorted data (Bickel & Frühwirth 2006): repeatedly keep the
/// shortest interval holding half of the samples; the mode of 1–3 points is their
/// closest pair's midpoint.
fn half_sample_mode(sorted: &[f32]) -> f32 {
    let mut s = sorted;
    while s.len() > 3 {
        let h = s.len().div_ceil(2);
        let mut best = 0;
        let mut width = f32::INFINITY;
        for i in 0..=s.len() - h {
            let d = s[i + h - 1] - s[i];
            if d < width {
                width = d;
                best = i;
            }
        }
        s = &s[best..best + h];
    }
    match s.len() {
        1 => s[0],
        2 => 0.5 * (s[0] + s[1]),
        _ => {
            if s[1] - s[0] < s[2] - s[1] {
                0.5 * (s[0] + s[1])
            } else if s[1] - s[0] > s[2] - s[1] {
                0.5 * (s[1] + s[2])
            } else {
                s[1]
            }
        }
    }
}

/// `(gain, samples, inliers, σ)` of one channel, `None` below 16 valid samples.
fn channel_gain(a: &Image, b: &Image, untouched: &Plane, c: usize) -> Option<(f32, usize, usize, f32)> {
    let cand: Vec<usize> = (0..a.len())
        .into_par_iter()
        .filter(|&i| {
            let (x, y) = (a.pixels()[i][c], b.pixels()[i][c]);
            untouched.data()[i] > 0.5 && x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0
        })
        .collect();
    if cand.len() < 16 {
        return None;
    }
    let stats = |img: &Image| {
        let mut v: Vec<f32> = cand.iter().map(|&i| img.pixels()[i][c]).collect();
        let med = median(&mut v);
        let max = img.pixels().par_iter().map(|p| p[c]).filter(|v| v.is_finite()).reduce(|| 0.0f32, f32::max);
        // Noise floor 2 % of the median, clip level 99.5 % of the maximum (module docs).
        (0.02 * med, 0.995 * max)
    };
    let (fa, ca) = stats(a);
    let (fb, cb) = stats(b);
    let stride = cand.len().div_ceil(MAX_SAMPLES).max(1);
    let mut r: Vec<f32> = cand
        .iter()
        .step_by(stride)
        .filter_map(|&i| {
            let (x, y) = (a.pixels()[i][c], b.pixels()[i][c]);
            // Log ratio ln(a*/a): the per-channel gain model a* = g·a (module docs).
            (x > fa && x < ca && y > fb && y < cb).then(|| (y / x).ln())
        })
        .collect();
    if r.len() < 16 {
        return None;
    }
    r.par_sort_unstable_by(f32::total_cmp);
    let mode = half_sample_mode(&r);
    let mut dev: Vec<f32> = r.iter().map(|v| (v - mode).abs()).collect();
    // σ = 1.4826·MAD (Hampel 1974), floored so identical ratios still work.
    let sigma = (1.4826 * median(&mut dev)).max(1e-6);
    let mut centre = mode as f64;
    let mut inliers = 0;
    for _ in 0..3 {
        let (mut s, mut n) = (0.0f64, 0usize);
        for v in &r {
            if ((*v as f64) - centre).abs() <= 2.5 * sigma as f64 {
                s += *v as f64;
                n += 1;
            }
        }
        if n == 0 {
            break;
        }
        centre = s / n as f64;
        inliers = n;
    }
    Some((centre.exp() as f32, r.len(), inliers, sigma))
}

/// Multiplies each channel by `gain` (e.g. A* by `1/g` to match A).
pub fn apply_gain(img: &Image, gain: [f32; 3]) -> Image {
    let mut out = img.clone();
    for p in out.pixels_mut() {
        for c in 0..3 {
            p[c] *= gain[c];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;

    fn hash(x: usize, y: usize, c: usize) -> f32 {
        let mut s =
            (x as u32).wrapping_mul(0x9e37_79b9) ^ (y as u32).wrapping_mul(0x85eb_ca6b) ^ (c as u32 + 7);
        s ^= s >> 16;
        s = s.wrapping_mul(0x7feb_352d);
        s ^= s >> 15;
        s ^= s >> 7;
        s = s.wrapping_mul(0x846c_a68b);
        s ^= s >> 16;
        s as f32 / u32::MAX as f32 - 0.5
    }

    /// A: a textured scene with a clipped window; A*: `gain`·A, with make-up of
    /// varied colour ratios over an elliptical face (35 % of the image), 1 % noise on
    /// both, and the window clipped at 1 again.
    fn pair(gain: [f32; 3]) -> (Image, Image) {
        let (w, h) = (160, 120);
        let base = |x: usize, y: usize, c: usize| {
            let t = 0.25
                + 0.2 * ((x as f32 * 0.07 + c as f32).sin() + (y as f32 * 0.05).cos())
                + 0.1 * hash(x, y, c);
            if x > 140 && y < 20 {
                1.0 // a clipped window
            } else {
                t.max(0.02)
            }
        };
        let face = |x: usize, y: usize| {
            let (dx, dy) = ((x as f32 - 70.0) / 45.0, (y as f32 - 60.0) / 50.0);
            dx * dx + dy * dy < 1.0
        };
        let a = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
            [0, 1, 2].map(|c| (base(x, y, c) * (1.0 + 0.01 * hash(x + 1000, y, c))).min(1.0))
        });
        let b = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
            [0, 1, 2].map(|c| {
                let makeup = if face(x, y) {
                    // Foundation, blush and lipstick: ratios 0.55–1.35, varying in space.
                    0.95 + 0.4 * (x as f32 * 0.11).sin() * (y as f32 * 0.09 + c as f32).cos()
                } else {
                    1.0
                };
                (base(x, y, c) * gain[c] * makeup * (1.0 + 0.01 * hash(x + 2000, y, c))).min(1.0)
            })
        });
        (a, b)
    }

    #[test]
    fn recovers_exposure_gain_under_makeup() {
        let (a, b) = pair([1.06; 3]);
        let all = Plane::filled(a.width(), a.height(), 1.0);
        let g = gain_estimate(&a, &b, &all).unwrap();
        for c in 0..3 {
            let err = (g.gain[c] / 1.06 - 1.0).abs();
            eprintln!(
                "channel {c}: gain {} (rel err {err:.2e}), {} / {} inliers",
                g.gain[c], g.inliers[c], g.samples[c]
            );
            assert!(err < 0.002, "channel {c}: {}", g.gain[c]);
        }
    }

    #[test]
    fn recovers_white_balance_gains_with_a_face_mask() {
        let gains = [1.08, 1.01, 0.93];
        let (a, b) = pair(gains);
        // Untouched: outside the face (what the pipeline passes).
        let untouched = Plane::from_fn(a.width(), a.height(), |x, y| {
            let (dx, dy) = ((x as f32 - 70.0) / 47.0, (y as f32 - 60.0) / 52.0);
            if dx * dx + dy * dy < 1.0 {
                0.0
            } else {
                1.0
            }
        });
        let g = estimate_gain(&a, &b, &untouched);
        for c in 0..3 {
            assert!((g[c] / gains[c] - 1.0).abs() < 0.002, "channel {c}: {} vs {}", g[c], gains[c]);
        }
    }

    #[test]
    fn exposure_invariant() {
        let (a, b) = pair([1.06; 3]);
        let all = Plane::filled(a.width(), a.height(), 1.0);
        let g0 = estimate_gain(&a, &b, &all);
        let g1 = estimate_gain(&a.scaled(5.0), &b.scaled(5.0), &all);
        let g2 = estimate_gain(&a, &b.scaled(0.5), &all);
        for c in 0..3 {
            assert!((g0[c] - g1[c]).abs() < 1e-4 * g0[c]);
            assert!((g2[c] - 0.5 * g0[c]).abs() < 1e-4 * g0[c]);
        }
    }

    #[test]
    fn bad_input_is_an_error_and_the_convenience_falls_back() {
        let (a, _) = pair([1.0; 3]);
        let small = Image::new(10, 10, ColourSpace::LinRec709);
        let all = Plane::filled(a.width(), a.height(), 1.0);
        assert!(gain_estimate(&a, &small, &all).is_err());
        assert_eq!(estimate_gain(&a, &small, &all), [1.0; 3]);
        let none = Plane::zeros(a.width(), a.height());
        assert!(gain_estimate(&a, &a, &none).is_err());
        assert_eq!(estimate_gain(&a, &a, &all), [1.0; 3]);
    }

    #[test]
    fn half_sample_mode_finds_the_dense_cluster() {
        let mut v: Vec<f32> = (0..300).map(|i| 0.5 + 0.001 * (i % 7) as f32).collect();
        v.extend((0..200).map(|i| i as f32 * 0.01));
        v.sort_unstable_by(f32::total_cmp);
        assert!((half_sample_mode(&v) - 0.503).abs() < 0.004);
    }
}

#[cfg(test)]
mod props {
    use super::*;
    use crate::colour::ColourSpace;
    use proptest::prelude::*;

    use crate::test_support::uniform_f32 as f;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// A* = g·A exactly (any image, any gains) ⇒ the estimate is g; and scaling
        /// both by k changes nothing.
        #[test]
        fn exact_gains_are_recovered(
            vals in proptest::collection::vec(f(0.01, 10.0), 20 * 20 * 3),
            g in (f(0.2, 5.0), f(0.2, 5.0), f(0.2, 5.0)),
            k in f(0.01, 100.0),
        ) {
            let px: Vec<[f32; 3]> = vals.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
            let a = Image::from_rgb(20, 20, px, ColourSpace::LinRec709).unwrap();
            let gain = [g.0, g.1, g.2];
            let b = apply_gain(&a, gain);
            let all = Plane::filled(20, 20, 1.0);
            let e = estimate_gain(&a, &b, &all);
            let e2 = estimate_gain(&a.scaled(k), &b.scaled(k), &all);
            for c in 0..3 {
                prop_assert!((e[c] / gain[c] - 1.0).abs() < 1e-4, "{:?} vs {:?}", e, gain);
                prop_assert!((e2[c] / e[c] - 1.0).abs() < 1e-4);
            }
        }
    }
}
