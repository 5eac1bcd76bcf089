//! Foreground and background colours from an image and its α: **multi-level
//! foreground estimation** (Germer, Uelwer, Conrad, Harmeling, "Fast Multi-Level
//! Foreground Estimation", ICPR 2020; pymatting's `estimate_foreground_ml`).
//!
//! # Method (Germer et al. §3)
//! F and B minimise `Σ_i ‖α_i F_i + (1 − α_i) B_i − I_i‖²` plus, for every pair of
//! 4-neighbours, `(ε_r + ω |α_i − α_j|)(‖F_i − F_j‖² + ‖B_i − B_j‖²)` (their eq. 4;
//! ε_r = 1e-5, ω = 1). Each pixel's 2×2 system in (F_i, B_i) is solved with its
//! neighbours fixed (their eq. 6), sweeping coarse to fine: the image and α are
//! resampled (nearest) to sizes `round(W^(l/L)), round(H^(l/L))`, l = 0..L,
//! L = ⌈log₂ max(W, H)⌉; 10 sweeps on levels up to 32 px, 2 above; each level
//! starts from the previous level's F, B.
//!
//! Here the sweeps are red–black (checkerboard) Gauss–Seidel, so rows run in parallel
//! and the result does not depend on the thread count; F, B are clamped at 0 (linear
//! light has no upper bound, Germer's [0, 1] clamp is for display-referred images);
//! and the estimate runs on the bounding box of the unknown pixels grown by
//! [`MARGIN`] px. Known pixels keep F = B = their colour.

use super::TrimapLabels;
use crate::error::Result;
use crate::image::{Image, Plane};
use rayon::prelude::*;

/// ε_r of Germer et al. eq. 4.
const REGULARIZATION: f32 = 1e-5;
/// ω of Germer et al. eq. 4.
const GRADIENT_WEIGHT: f32 = 1.0;
/// Levels up to this size get [`SMALL_SWEEPS`], larger ones [`BIG_SWEEPS`].
const SMALL_SIZE: usize = 32;
const SMALL_SWEEPS: usize = 10;
const BIG_SWEEPS: usize = 2;
/// Known pixels around the unknown region that inform F and B (px).
const MARGIN: usize = 16;

/// F and B (module docs) for the pixels of `trimap`'s unknown region, given α.
/// Errors: size mismatch; unknown pixels but no known foreground or background.
pub fn estimate_foreground_background(img: &Image, alpha: &Plane, trimap: &Plane) -> Result<(Image, Image)> {
    let labels = TrimapLabels::new(img, trimap)?;
    estimate_foreground_background_labels(img, alpha, &labels)
}

/// Nearest-neighbour resampling of a `sw`×`sh` grid to `dw`×`dh` (Germer et al.).
fn resize_nearest<T: Copy + Send + Sync>(src: &[T], sw: usize, sh: usize, dw: usize, dh: usize) -> Vec<T> {
    (0..dw * dh)
        .into_par_iter()
        .map(|k| {
            let (x, y) = (k % dw, k / dw);
            src[(y * sh / dh).min(sh - 1) * sw + (x * sw / dw).min(sw - 1)]
        })
        .collect()
}

pub(super) fn estimate_foreground_background_labels(
    img: &Image,
    alpha: &Plane,
    labels: &TrimapLabels,
) -> Result<(Image, Image)> {
    let (w, h) = img.dimensions();
    let mut fg = img.pixels().to_vec();
    let mut bg = img.pixels().to_vec();
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, k) in labels.known.iter().enumerate() {
        if !k {
            let (x, y) = (i % w, i / w);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
    }
    if x0 == usize::MAX {
        return Ok((Image::from_rgb(w, h, fg, img.space)?, Image::from_rgb(w, h, bg, img.space)?));
    }
    let (x0, y0) = (x0.saturating_sub(MARGIN), y0.saturating_sub(MARGIN));
    let (x1, y1) = ((x1 + MARGIN).min(w - 1), (y1 + MARGIN).min(h - 1));
    let (cw, ch) = (x1 - x0 + 1, y1 - y0 + 1);
    let s = labels.scale as f32;
    let fin = |v: f32| if v.is_finite() { v } else { 0.0 };
    let image: Vec<[f32; 3]> =
        (0..cw * ch).map(|k| img.get(x0 + k % cw, y0 + k / cw).map(|v| fin(v) / s)).collect();
    let a_full: Vec<f32> =
        (0..cw * ch).map(|k| alpha.get(x0 + k % cw, y0 + k / cw).clamp(0.0, 1.0)).collect();
    // F and B together: [F; B]. Level 0 (1×1) starts from the mean colour.
    let mean = image.iter().fold([0.0f32; 3], |a, p| std::array::from_fn(|c| a[c] + p[c] / (cw * ch) as f32));
    let mut fb = vec![[mean[0], mean[1], mean[2], mean[0], mean[1], mean[2]]];
    let (mut pw, mut ph) = (1usize, 1usize);
    let levels = (cw.max(ch) as f64).log2().ceil().max(0.0) as u32;
    for l in 0..=levels {
        let t = if levels == 0 { 1.0 } else { l as f64 / levels as f64 };
        let lw = ((cw as f64).powf(t).round() as usize).clamp(1, cw);
        let lh = ((ch as f64).powf(t).round() as usize).clamp(1, ch);
        let im = resize_nearest(&image, cw, ch, lw, lh);
        let al = resize_nearest(&a_full, cw, ch, lw, lh);
        fb = resize_nearest(&fb, pw, ph, lw, lh);
        (pw, ph) = (lw, lh);
        let sweeps = if lw <= SMALL_SIZE && lh <= SMALL_SIZE { SMALL_SWEEPS } else { BIG_SWEEPS };
        for _ in 0..sweeps {
            for parity in 0..2 {
                let prev = fb.clone();
                fb.par_chunks_mut(lw).enumerate().for_each(|(y, row)| {
                    for (x, out) in row.iter_mut().enumerate() {
                        if (x + y) % 2 != parity {
                            continue;
                        }
                        let i = y * lw + x;
                        let a0 = al[i];
                        let a1 = 1.0 - a0;
                        let (mut a00, a01, mut a11) = (a0 * a0, a0 * a1, a1 * a1);
                        let c = im[i];
                        let mut b0: [f32; 3] = std::array::from_fn(|k| a0 * c[k]);
                        let mut b1: [f32; 3] = std::array::from_fn(|k| a1 * c[k]);
                        let nb = [
                            (x.saturating_sub(1), y),
                            ((x + 1).min(lw - 1), y),
                            (x, y.saturating_sub(1)),
                            (x, (y + 1).min(lh - 1)),
                        ];
                        for (nx, ny) in nb {
                            let j = ny * lw + nx;
                            // Germer et al. eq. 4: neighbour weight ε_r + ω|α_i − α_j|.
                            let da = REGULARIZATION + GRADIENT_WEIGHT * (a0 - al[j]).abs();
                            a00 += da;
                            a11 += da;
                            for k in 0..3 {
                                b0[k] += da * prev[j][k];
                                b1[k] += da * prev[j][k + 3];
                            }
                        }
                        // Germer et al. eq. 6: the 2×2 system [a00 a01; a01 a11][F; B] = [b0; b1].
                        let inv = 1.0 / (a00 * a11 - a01 * a01);
                        for k in 0..3 {
                            out[k] = (inv * (a11 * b0[k] - a01 * b1[k])).max(0.0);
                            out[k + 3] = (inv * (a00 * b1[k] - a01 * b0[k])).max(0.0);
                        }
                    }
                });
            }
        }
    }
    for y in y0..=y1 {
        for x in x0..=x1 {
            let i = y * w + x;
            if !labels.known[i] {
                let v = fb[(y - y0) * cw + (x - x0)];
                fg[i] = [v[0] * s, v[1] * s, v[2] * s];
                bg[i] = [v[3] * s, v[4] * s, v[5] * s];
            }
        }
    }
    Ok((Image::from_rgb(w, h, fg, img.space)?, Image::from_rgb(w, h, bg, img.space)?))
}
