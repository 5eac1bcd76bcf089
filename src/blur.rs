//! Gaussian low-pass filters on planes (used for feathering masks, the illumination
//! ratio S of DESIGN.md "Cover" and the face-median scales).
//!
//! Small σ: an exact separable kernel (±3σ). Large σ: three successive box filters
//! whose widths match the Gaussian's variance (Kovesi 2010, "Fast almost-Gaussian
//! filtering"), O(1) per pixel whatever σ. Edges replicate the border value.

use crate::image::Plane;
use rayon::prelude::*;

/// Gaussian blur of `src` with standard deviation `sigma` pixels.
pub fn gaussian(src: &Plane, sigma: f32) -> Plane {
    if sigma.is_nan() || sigma <= 0.0 {
        return src.clone();
    }
    let (w, h) = (src.width(), src.height());
    let rows = blur_rows(src.data(), w, h, sigma);
    let t = transpose(&rows, w, h);
    let cols = blur_rows(&t, h, w, sigma);
    Plane::from_vec(w, h, transpose(&cols, h, w)).expect("size")
}

/// Normalised convolution: the Gaussian-weighted mean of `values` where `weights`
/// are high, `blur(v·w) / blur(w)`; `fallback` where the weights vanish.
pub fn masked_gaussian(values: &Plane, weights: &Plane, sigma: f32, fallback: f32) -> Plane {
    let vw = Plane::from_vec(
        values.width(),
        values.height(),
        values.data().iter().zip(weights.data()).map(|(v, w)| v * w).collect(),
    )
    .expect("size");
    let num = gaussian(&vw, sigma);
    let den = gaussian(weights, sigma);
    let data =
        num.data().iter().zip(den.data()).map(|(n, d)| if *d > 1e-6 { n / d } else { fallback }).collect();
    Plane::from_vec(values.width(), values.height(), data).expect("size")
}

fn transpose(src: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut out = vec![0.0; w * h];
    const B: usize = 32;
    out.par_chunks_mut(h * B).enumerate().for_each(|(bx, chunk)| {
        let x0 = bx * B;
        for y0 in (0..h).step_by(B) {
            for x in x0..(x0 + B).min(w) {
                for y in y0..(y0 + B).min(h) {
                    chunk[(x - x0) * h + y] = src[y * w + x];
                }
            }
        }
    });
    out
}

fn blur_rows(src: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let mut out = vec![0.0; w * h];
    if sigma < 3.0 {
        let r = (3.0 * sigma).ceil() as usize;
        let k: Vec<f32> =
            (0..=2 * r).map(|i| (-((i as f32 - r as f32).powi(2)) / (2.0 * sigma * sigma)).exp()).collect();
        let s: f32 = k.iter().sum();
        let k: Vec<f32> = k.iter().map(|v| v / s).collect();
        out.par_chunks_mut(w).zip(src.par_chunks(w)).for_each(|(o, row)| {
            for (x, ov) in o.iter_mut().enumerate() {
                let mut acc = 0.0;
                for (i, kv) in k.iter().enumerate() {
                    let xx = (x as i64 + i as i64 - r as i64).clamp(0, w as i64 - 1) as usize;
                    acc += kv * row[xx];
                }
                *ov = acc;
            }
        });
    } else {
        let boxes = box_widths(sigma);
        out.par_chunks_mut(w).zip(src.par_chunks(w)).for_each(|(o, row)| {
            let mut a = row.to_vec();
            let mut b = vec![0.0; w];
            for &r in &boxes {
                box_row(&a, &mut b, r);
                std::mem::swap(&mut a, &mut b);
            }
            o.copy_from_slice(&a);
        });
    }
    out
}

/// Radii of three boxes whose summed variance is σ² (Kovesi 2010, Eq. 4–6).
fn box_widths(sigma: f32) -> [usize; 3] {
    let n = 3.0f32;
    let wi = ((12.0 * sigma * sigma / n) + 1.0).sqrt();
    let mut wl = wi.floor() as i64;
    if wl % 2 == 0 {
        wl -= 1;
    }
    let wu = wl + 2;
    let m = ((12.0 * sigma * sigma - n * (wl * wl) as f32 - 4.0 * n * wl as f32 - 3.0 * n)
        / (-4.0 * wl as f32 - 4.0))
        .round() as i64;
    std::array::from_fn(|i| (if (i as i64) < m { wl } else { wu } as usize - 1) / 2)
}

/// Box mean of radius `r` with replicated edges, by a running sum.
fn box_row(src: &[f32], dst: &mut [f32], r: usize) {
    let w = src.len();
    let at = |i: i64| src[i.clamp(0, w as i64 - 1) as usize] as f64;
    let norm = 1.0 / (2 * r + 1) as f64;
    let mut acc: f64 = (-(r as i64)..=r as i64).map(at).sum();
    // Interior samples need no clamping: split the loop where both taps are in range.
    let lo = r.min(w);
    let hi = w.saturating_sub(r + 1).max(lo);
    for x in 0..lo {
        dst[x] = (acc * norm) as f32;
        acc += at(x as i64 + r as i64 + 1) - at(x as i64 - r as i64);
    }
    for x in lo..hi {
        dst[x] = (acc * norm) as f32;
        acc += src[x + r + 1] as f64 - src[x - r] as f64;
    }
    for x in hi..w {
        dst[x] = (acc * norm) as f32;
        acc += at(x as i64 + r as i64 + 1) - at(x as i64 - r as i64);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preserves_constants_and_mass() {
        let p = Plane::filled(40, 30, 2.5);
        for s in [0.7, 2.0, 5.0, 20.0] {
            let b = gaussian(&p, s);
            assert!(b.data().iter().all(|v| (v - 2.5).abs() < 1e-5), "sigma {s}");
        }
    }

    #[test]
    fn impulse_has_the_right_variance() {
        for sigma in [1.5f32, 6.0, 12.0] {
            let n = 201;
            let mut p = Plane::zeros(n, 1);
            p.set(100, 0, 1.0);
            let b = gaussian(&p, sigma);
            let mean: f32 = (0..n).map(|x| x as f32 * b.get(x, 0)).sum();
            let var: f32 = (0..n).map(|x| (x as f32 - mean).powi(2) * b.get(x, 0)).sum();
            assert!((mean - 100.0).abs() < 1e-3);
            assert!((var.sqrt() - sigma).abs() < 0.08 * sigma, "sigma {sigma}: got {}", var.sqrt());
        }
    }
}
