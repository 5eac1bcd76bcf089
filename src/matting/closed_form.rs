//! **Closed-form matting** (Levin, Lischinski, Weiss, "A Closed-Form Solution to
//! Natural Image Matting", PAMI 2008), solved on the trimap's unknown pixels only.
//!
//! # Method
//! In every 3×3 window `w_k` the matte is assumed an affine function of the colour,
//! `α_i ≈ aₖᵀ I_i + b_k` (Levin eq. 4, the colour line model). Eliminating `a`, `b`
//! leaves a quadratic cost `αᵀ L α` with the *matting Laplacian* (Levin eq. 12)
//!
//! `L_ij = Σ_{k | i,j ∈ w_k} (δ_ij − (1 + (I_i − μ_k)ᵀ (Σ_k + ε/|w_k| I₃)⁻¹ (I_j − μ_k)) / |w_k|)`,
//!
//! `μ_k`, `Σ_k` the mean and covariance of the window's colours, `|w_k| = 9`, `ε`
//! the regulariser (1e-7 as in Levin's code and pymatting, but of the normalised colour,
//! see below: pymatting's 1e-7 on raw colours is ours 1e-7/m², m the mean known colour;
//! with that ε, `examples/matting_npy.rs --peer-eps`, our α is within 2e-3 of pymatting's
//! on its 512² and 1024² inputs, README "Performance"). With α fixed on the known
//! pixels `k` the minimiser solves `L_uu α_u = −L_uk α_k` on the unknown pixels `u`
//! (Levin §3.1 with hard constraints, the λ → ∞ limit of their eq. 14). Only windows
//! that touch an unknown pixel enter, so the cost follows the unknown band, not the
//! image. Windows lie fully inside the image (as Levin's and pymatting's code).
//!
//! `L_uu` (≤ 25 entries a row, symmetric positive definite when every unknown
//! component touches a known pixel) is assembled once and solved by conjugate
//! gradients (Saad, *Iterative Methods for Sparse Linear Systems*, alg. 9.1)
//! preconditioned by incomplete Cholesky IC(0) (Saad §10.3.4), with a diagonal shift
//! when a pivot fails (as pymatting's `ichol`), to a relative residual of 1e-5.
//! Measured: Jacobi needed ~400 iterations on the 1 700-unknown report patches and
//! ~10× the time, IC(0) 40–80; stopping at 1e-5 instead of 1e-6 moved α by at most
//! 0.01 (SAD/1000 0.01 of 18.7) on the 1024² bench face, 1e-4 by up to 0.14.
//!
//! # Cascade
//! Levels with more than [`CASCADE_MIN`] unknowns first solve the half-resolution
//! problem (2×2 mean colours) and start CG from its bilinear upsampling (cascadic
//! CG, Bornemann & Deuflhard 1996): on the bench face 460 → 365 fine iterations
//! (at a relative residual of 1e-6).
//! Only the matrix–vector product runs in parallel (row by row); the triangular
//! solves and the sums are sequential, so the result does not depend on the thread
//! count.
//!
//! Colours are divided by the mean known colour first ([`super::TrimapLabels`]), so
//! α does not depend on exposure; F and B come from
//! [`super::estimate_foreground_background`].

use super::foreground::estimate_foreground_background_labels;
use super::{Matte, TrimapLabels};
use crate::error::{Error, Result};
use crate::image::{Image, Plane};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// Parameters of [`closed_form_alpha`].
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedFormOptions {
    /// ε of the matting Laplacian (Levin eq. 12), in units of the normalised colour
    /// (mean known colour = 1).
    pub epsilon: f64,
    /// CG stops when ‖r‖ ≤ tolerance · ‖b‖.
    pub tolerance: f64,
    /// Most CG iterations.
    pub max_iterations: usize,
}

impl Default for ClosedFormOptions {
    fn default() -> Self {
        ClosedFormOptions { epsilon: 1e-7, tolerance: 1e-5, max_iterations: 4000 }
    }
}

/// Window radius (3×3 windows, Levin §3).
const R: usize = 1;
/// Pixels per window, `|w_k|`.
const WIN: f64 = ((2 * R + 1) * (2 * R + 1)) as f64;
/// Side of a row's stencil: pixels sharing a window with pixel i lie within 2R.
const SIDE: usize = 4 * R + 1;
/// Entries of a row's stencil.
const STENCIL: usize = SIDE * SIDE;

/// Rows per rayon task of the matrix–vector product (smaller systems stay on one thread).
const PAR_MIN: usize = 4096;

/// Sum of `f(i)` over `0..n`, sequential (a fixed order: the result does not depend
/// on the thread count).
fn sum_chunks(n: usize, f: impl Fn(usize) -> f64) -> f64 {
    (0..n).map(f).sum()
}

/// `L_uu` (rows of unknown pixels, columns indexed as the unknown list; known
/// neighbours have weight 0 and point at the row itself) and `−L_uk α_k`.
struct System {
    cols: Vec<[u32; STENCIL]>,
    vals: Vec<[f64; STENCIL]>,
    rhs: Vec<f64>,
}

impl System {
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        y.par_iter_mut().zip(self.cols.par_iter().zip(&self.vals)).with_min_len(PAR_MIN).for_each(
            |(y, (c, v))| {
                let mut s = 0.0;
                for k in 0..STENCIL {
                    s += v[k] * x[c[k] as usize];
                }
                *y = s;
            },
        );
    }
}

/// Mean and `(Σ + ε/|w| I)⁻¹` of the 3×3 window centred at `(x, y)` (Levin eq. 12).
fn window_stats(col: &[DVec3], w: usize, x: usize, y: usize, eps: f64) -> (DVec3, DMat3) {
    let mut mean = DVec3::ZERO;
    for yy in y - R..=y + R {
        for xx in x - R..=x + R {
            mean += col[yy * w + xx];
        }
    }
    mean /= WIN;
    let mut cov = DMat3::ZERO;
    for yy in y - R..=y + R {
        for xx in x - R..=x + R {
            let d = col[yy * w + xx] - mean;
            cov += DMat3::from_cols(d * d.x, d * d.y, d * d.z);
        }
    }
    let cov = cov * (1.0 / WIN) + DMat3::IDENTITY * (eps / WIN);
    (mean, cov.inverse())
}

/// α by closed-form matting (module docs) of `img` with a trimap (`≤ 0.01`
/// background, `≥ 0.99` foreground, anything between unknown). Known pixels keep
/// their label; α is clamped to [0, 1].
///
/// Errors: size mismatch, unknown pixels but no known foreground or background,
/// ε not finite and > 0, or CG not converging (an unknown region that touches no
/// known pixel, e.g. an image whose border is all unknown).
pub fn closed_form_alpha(img: &Image, trimap: &Plane, opts: &ClosedFormOptions) -> Result<Plane> {
    let labels = TrimapLabels::new(img, trimap)?;
    closed_form_alpha_labels(img, &labels, opts)
}

fn closed_form_alpha_labels(img: &Image, labels: &TrimapLabels, opts: &ClosedFormOptions) -> Result<Plane> {
    let (w, h) = img.dimensions();
    if !(opts.epsilon.is_finite() && opts.epsilon > 0.0 && opts.tolerance > 0.0) {
        return Err(Error::parameter("closed-form matting: epsilon and tolerance must be finite and > 0"));
    }
    let col: Vec<DVec3> = img
        .pixels()
        .par_iter()
        .map(|p| {
            let c = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) / labels.scale;
            if c.is_finite() {
                c
            } else {
                DVec3::ZERO
            }
        })
        .collect();
    let alpha = solve_level(&col, w, h, &labels.known, &labels.alpha, opts)?;
    Ok(Plane::from_vec(w, h, alpha).expect("size"))
}

/// Unknown pixels above which a level first solves its half-resolution copy for the
/// initial guess (module docs, "Cascade").
const CASCADE_MIN: usize = 4000;

/// Initial guess for the unknowns of a `w`×`h` level: the solution of the
/// half-resolution problem (2×2 mean colours; a coarse pixel is known where its four
/// pixels carry the same label), bilinearly upsampled; ½ when the level is small or
/// the coarse solve fails.
fn cascade_guess(
    col: &[DVec3],
    w: usize,
    h: usize,
    known: &[bool],
    alpha: &[f32],
    unknown: &[usize],
    opts: &ClosedFormOptions,
) -> Vec<f64> {
    let flat = vec![0.5; unknown.len()];
    if unknown.len() < CASCADE_MIN || w < 16 || h < 16 {
        return flat;
    }
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let mut ccol = vec![DVec3::ZERO; cw * ch];
    let mut cknown = vec![false; cw * ch];
    let mut calpha = vec![0.0f32; cw * ch];
    for cy in 0..ch {
        for cx in 0..cw {
            let (mut sum, mut n, mut all_known, mut lab) = (DVec3::ZERO, 0.0, true, None);
            for y in 2 * cy..(2 * cy + 2).min(h) {
                for x in 2 * cx..(2 * cx + 2).min(w) {
                    let i = y * w + x;
                    sum += col[i];
                    n += 1.0;
                    if known[i] {
                        all_known &= lab.is_none_or(|l| l == alpha[i]);
                        lab = Some(alpha[i]);
                    } else {
                        all_known = false;
                    }
                }
            }
            let c = cy * cw + cx;
            ccol[c] = sum / n;
            if all_known {
                cknown[c] = true;
                calpha[c] = lab.unwrap_or(0.0);
            }
        }
    }
    let Ok(coarse) = solve_level(&ccol, cw, ch, &cknown, &calpha, opts) else {
        return flat;
    };
    unknown
        .iter()
        .map(|&i| {
            // Pixel centres: fine x ↔ coarse (x + ½)/2 − ½.
            let fx = (((i % w) as f64 + 0.5) / 2.0 - 0.5).clamp(0.0, (cw - 1) as f64);
            let fy = (((i / w) as f64 + 0.5) / 2.0 - 0.5).clamp(0.0, (ch - 1) as f64);
            let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(cw - 1), (y0 + 1).min(ch - 1));
            let (tx, ty) = (fx - x0 as f64, fy - y0 as f64);
            let g = |x: usize, y: usize| coarse[y * cw + x] as f64;
            (g(x0, y0) * (1.0 - tx) + g(x1, y0) * tx) * (1.0 - ty)
                + (g(x0, y1) * (1.0 - tx) + g(x1, y1) * tx) * ty
        })
        .collect()
}

/// α of one level: known pixels keep `alpha`, the unknown ones solve
/// `L_uu α_u = −L_uk α_k` (module docs).
fn solve_level(
    col: &[DVec3],
    w: usize,
    h: usize,
    known: &[bool],
    alpha: &[f32],
    opts: &ClosedFormOptions,
) -> Result<Vec<f32>> {
    let mut out = alpha.to_vec();
    let unknown: Vec<usize> = (0..w * h).filter(|i| !known[*i]).collect();
    if unknown.is_empty() {
        return Ok(out);
    }
    let mut index = vec![u32::MAX; w * h];
    for (k, i) in unknown.iter().enumerate() {
        index[*i] = k as u32;
    }
    // Windows fully inside the image with an unknown pixel in them.
    let interior = |x: usize, y: usize| x >= R && y >= R && x + R < w && y + R < h;
    let mut centre = vec![u32::MAX; w * h];
    let mut centres = Vec::new();
    for &i in &unknown {
        let (x, y) = (i % w, i / w);
        for cy in y.saturating_sub(R)..=(y + R).min(h - 1) {
            for cx in x.saturating_sub(R)..=(x + R).min(w - 1) {
                let c = cy * w + cx;
                if interior(cx, cy) && centre[c] == u32::MAX {
                    centre[c] = centres.len() as u32;
                    centres.push(c);
                }
            }
        }
    }
    let stats: Vec<(DVec3, DMat3)> =
        centres.par_iter().map(|&c| window_stats(col, w, c % w, c / w, opts.epsilon)).collect();

    // Rows of L (Levin eq. 12) for the unknown pixels, accumulated window by window.
    // Collected straight into the three arrays (one pass, no intermediate row list).
    let (cols, (vals, rhs)): (Vec<_>, (Vec<_>, Vec<_>)) = unknown
        .par_iter()
        .enumerate()
        .map(|(k, &i)| {
            let (x, y) = (i % w, i / w);
            let mut vals = [0.0f64; STENCIL];
            for cy in y.saturating_sub(R)..=(y + R).min(h - 1) {
                for cx in x.saturating_sub(R)..=(x + R).min(w - 1) {
                    let ci = centre[cy * w + cx];
                    if ci == u32::MAX {
                        continue;
                    }
                    let (mean, inv) = stats[ci as usize];
                    let u = inv * (col[i] - mean);
                    for jy in cy - R..=cy + R {
                        for jx in cx - R..=cx + R {
                            let s = (jy + 2 * R - y) * SIDE + (jx + 2 * R - x);
                            // δ_ij − (1 + (I_i − μ)ᵀ(Σ + ε/|w| I)⁻¹(I_j − μ))/|w| (Levin eq. 12).
                            let d = if (jx, jy) == (x, y) { 1.0 } else { 0.0 };
                            vals[s] += d - (1.0 + u.dot(col[jy * w + jx] - mean)) / WIN;
                        }
                    }
                }
            }
            let mut cols = [k as u32; STENCIL];
            let mut rhs = 0.0;
            for dy in 0..SIDE {
                for dx in 0..SIDE {
                    let s = dy * SIDE + dx;
                    if vals[s] == 0.0 {
                        continue;
                    }
                    let (jx, jy) = ((x + dx) as isize - 2 * R as isize, (y + dy) as isize - 2 * R as isize);
                    let j = jy as usize * w + jx as usize;
                    if index[j] == u32::MAX {
                        // −L_uk α_k: the known neighbour moves to the right-hand side.
                        rhs -= vals[s] * alpha[j] as f64;
                        vals[s] = 0.0;
                    } else {
                        cols[s] = index[j];
                    }
                }
            }
            (cols, (vals, rhs))
        })
        .unzip();
    let sys = System { cols, vals, rhs };
    let centre_slot = 2 * R * SIDE + 2 * R;
    let diag: Vec<f64> = sys.vals.iter().map(|v| v[centre_slot]).collect();
    if diag.iter().any(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(Error::parameter(
            "closed-form matting: an unknown pixel lies in no 3×3 window inside the image \
             (unknown region at the image border or image smaller than 3×3)",
        ));
    }
    let x0 = cascade_guess(col, w, h, known, alpha, &unknown, opts);
    let x = pcg(&sys, x0, opts)?;
    for (k, &i) in unknown.iter().enumerate() {
        out[i] = x[k].clamp(0.0, 1.0) as f32;
    }
    Ok(out)
}

/// Incomplete Cholesky factor `L̃ L̃ᵀ ≈ A + shift·diag(A)` with the sparsity of A's
/// lower triangle (IC(0), Saad 2003 §10.3.4): rows of `L̃` below the diagonal, and
/// its diagonal.
struct IncompleteCholesky {
    start: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
    diag: Vec<f64>,
}

impl IncompleteCholesky {
    /// IC(0) of `sys`'s matrix; on a non-positive pivot the factorisation restarts
    /// with a larger diagonal shift (Manteuffel 1980, as pymatting's `ichol`).
    fn new(sys: &System) -> Option<IncompleteCholesky> {
        let n = sys.cols.len();
        let centre = 2 * R * SIDE + 2 * R;
        let mut start = Vec::with_capacity(n + 1);
        let mut col = Vec::new();
        let mut a = Vec::new();
        start.push(0);
        for (c, v) in sys.cols.iter().zip(&sys.vals) {
            // Slots before the centre are the earlier pixels in raster order, i.e. the
            // lower triangle with ascending columns (unknowns are indexed in raster order).
            for s in 0..centre {
                if v[s] != 0.0 {
                    col.push(c[s]);
                    a.push(v[s]);
                }
            }
            start.push(col.len());
        }
        let adiag: Vec<f64> = sys.vals.iter().map(|v| v[centre]).collect();
        for shift in [0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0] {
            let mut val = a.clone();
            let mut diag = vec![0.0f64; n];
            let mut ok = true;
            for i in 0..n {
                let (ri0, ri1) = (start[i], start[i + 1]);
                for p in ri0..ri1 {
                    let j = col[p] as usize;
                    // L̃_ij = (A_ij − Σ_{k<j} L̃_ik L̃_jk) / L̃_jj over the common pattern.
                    let (mut q, mut s) = (start[j], 0.0);
                    for pp in ri0..p {
                        let k = col[pp];
                        while q < start[j + 1] && col[q] < k {
                            q += 1;
                        }
                        if q < start[j + 1] && col[q] == k {
                            s += val[pp] * val[q];
                        }
                    }
                    val[p] = (val[p] - s) / diag[j];
                }
                // L̃_ii = √(A_ii(1 + shift) − Σ_{k<i} L̃_ik²).
                let d = adiag[i] * (1.0 + shift) - val[ri0..ri1].iter().map(|v| v * v).sum::<f64>();
                if !(d.is_finite() && d > 1e-12 * adiag[i]) {
                    ok = false;
                    break;
                }
                diag[i] = d.sqrt();
            }
            if ok {
                return Some(IncompleteCholesky { start, col, val, diag });
            }
        }
        None
    }

    /// z = (L̃ L̃ᵀ)⁻¹ r: forward then backward substitution.
    fn solve(&self, r: &[f64], z: &mut [f64]) {
        let n = r.len();
        for i in 0..n {
            let mut s = r[i];
            for p in self.start[i]..self.start[i + 1] {
                s -= self.val[p] * z[self.col[p] as usize];
            }
            z[i] = s / self.diag[i];
        }
        for i in (0..n).rev() {
            z[i] /= self.diag[i];
            let zi = z[i];
            for p in self.start[i]..self.start[i + 1] {
                z[self.col[p] as usize] -= self.val[p] * zi;
            }
        }
    }
}

/// Conjugate gradients preconditioned by incomplete Cholesky (Saad 2003, alg. 9.1)
/// from x = ½.
fn pcg(sys: &System, x0: Vec<f64>, opts: &ClosedFormOptions) -> Result<Vec<f64>> {
    let n = sys.rhs.len();
    let pre = IncompleteCholesky::new(sys)
        .ok_or_else(|| Error::parameter("closed-form matting: incomplete Cholesky failed at every shift"))?;
    let mut x = x0;
    let mut ax = vec![0.0; n];
    sys.apply(&x, &mut ax);
    let mut r: Vec<f64> = sys.rhs.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let bnorm = sum_chunks(n, |i| sys.rhs[i] * sys.rhs[i]).sqrt().max(1e-300);
    let mut z = vec![0.0; n];
    pre.solve(&r, &mut z);
    let mut p = z.clone();
    let mut rz = sum_chunks(n, |i| r[i] * z[i]);
    let mut q = vec![0.0; n];
    for _ in 0..opts.max_iterations {
        let rnorm = sum_chunks(n, |i| r[i] * r[i]).sqrt();
        if rnorm <= opts.tolerance * bnorm {
            return Ok(x);
        }
        sys.apply(&p, &mut q);
        let pq = sum_chunks(n, |i| p[i] * q[i]);
        if !(pq.is_finite() && pq > 0.0) {
            break;
        }
        let a = rz / pq;
        x.iter_mut().zip(&p).for_each(|(x, p)| *x += a * p);
        r.iter_mut().zip(&q).for_each(|(r, q)| *r -= a * q);
        pre.solve(&r, &mut z);
        let rz_new = sum_chunks(n, |i| r[i] * z[i]);
        let beta = rz_new / rz;
        rz = rz_new;
        p.iter_mut().zip(&z).for_each(|(p, z)| *p = z + beta * *p);
    }
    let rnorm = sum_chunks(n, |i| r[i] * r[i]).sqrt();
    if rnorm <= opts.tolerance * bnorm * 10.0 {
        return Ok(x);
    }
    Err(Error::parameter(format!(
        "closed-form matting: CG did not converge in {} iterations (relative residual {:.1e})",
        opts.max_iterations,
        rnorm / bnorm
    )))
}

/// Closed-form α ([`closed_form_alpha`]) with F and B from
/// [`super::estimate_foreground_background`].
pub fn closed_form_matte(img: &Image, trimap: &Plane, opts: &ClosedFormOptions) -> Result<Matte> {
    let labels = TrimapLabels::new(img, trimap)?;
    let alpha = closed_form_alpha_labels(img, &labels, opts)?;
    let (foreground, background) = estimate_foreground_background_labels(img, &alpha, &labels)?;
    Ok(Matte { alpha, foreground, background })
}

#[cfg(test)]
mod tests {
    use super::super::tests::{errors, soft_disk};
    use super::super::trimap_problem;
    use super::*;

    #[test]
    fn soft_disk_alpha_matches_truth() {
        // 224²: more unknowns than CASCADE_MIN, so CG starts from the half-resolution solve.
        let (img, trimap, truth) = soft_disk(224);
        let m = closed_form_matte(&img, &trimap, &ClosedFormOptions::default()).unwrap();
        let (sad, mse, n) = errors(&m.alpha, &truth, &trimap);
        assert!(n > CASCADE_MIN, "{n} unknowns");
        eprintln!("closed-form 224²: {n} unknown px, SAD/1000 {:.3}, MSE unknown {mse:.2e}", sad / 1000.0);
        // Measured: 7 179 unknowns, SAD/1000 0.139, MSE 9.9e-4 (at 128²: 0.047, 8.8e-4).
        assert!(sad / 1000.0 < 0.2 && mse < 1.5e-3, "SAD {sad}, MSE {mse}");
        for (a, t) in m.alpha.data().iter().zip(trimap.data()) {
            if *t == 1.0 || *t == 0.0 {
                assert_eq!(*a, *t);
            }
        }
        // F where α is well defined has the foreground's hue (R > G > B), B the background's (B > G > R).
        let (mut ok, mut tot) = (0, 0);
        for (i, a) in m.alpha.data().iter().enumerate() {
            if trimap.data()[i] == 0.5 && *a > 0.3 && *a < 0.7 {
                let (f, b) = (m.foreground.pixels()[i], m.background.pixels()[i]);
                tot += 1;
                ok += (f[0] > f[1] && f[1] > f[2] && b[2] > b[1] && b[1] > b[0]) as usize;
            }
        }
        assert!(tot > 100 && ok as f64 > 0.9 * tot as f64, "{ok}/{tot}");
    }

    #[test]
    fn bad_trimaps_are_errors() {
        let (img, _, _) = soft_disk(32);
        let o = ClosedFormOptions::default();
        let e = closed_form_matte(&img, &Plane::zeros(8, 8), &o).unwrap_err().to_string();
        assert!(e.contains("8x8") && e.contains("32x32"), "{e}");
        let only_bg = Plane::from_fn(32, 32, |x, _| if x < 16 { 0.0 } else { 0.5 });
        let e = closed_form_matte(&img, &only_bg, &o).unwrap_err().to_string();
        assert!(e.contains("foreground"), "{e}");
        assert!(closed_form_matte(&img, &Plane::filled(32, 32, 0.5), &o).is_err());
        // No unknown region: the library returns the labels, user trimaps are refused.
        let m = closed_form_matte(&img, &Plane::zeros(32, 32), &o).unwrap();
        assert!(m.alpha.data().iter().all(|a| *a == 0.0));
        let p = trimap_problem(&Plane::from_fn(32, 32, |x, _| (x < 16) as u8 as f32)).unwrap();
        assert!(p.contains("no unknown region"), "{p}");
        let bad = ClosedFormOptions { epsilon: f64::NAN, ..o };
        assert!(closed_form_alpha(&img, &Plane::filled(32, 32, 0.5), &bad).is_err());
    }

    /// On a small image the CG solution is the exact minimiser: it equals a dense
    /// Gaussian-elimination solve of the same `L_uu α_u = −L_uk α_k`.
    #[test]
    fn cg_solves_the_system() {
        let (img, trimap, _) = soft_disk(24);
        let labels = TrimapLabels::new(&img, &trimap).unwrap();
        let o = ClosedFormOptions { tolerance: 1e-10, ..ClosedFormOptions::default() };
        let a = closed_form_alpha(&img, &trimap, &o).unwrap();
        // Dense L from eq. 12 over all interior windows.
        let (w, h) = img.dimensions();
        let n = w * h;
        let col: Vec<DVec3> = img
            .pixels()
            .iter()
            .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) / labels.scale)
            .collect();
        let mut l = vec![vec![0.0f64; n]; n];
        for cy in 1..h - 1 {
            for cx in 1..w - 1 {
                let (mean, inv) = window_stats(&col, w, cx, cy, o.epsilon);
                let px: Vec<usize> =
                    (cy - 1..=cy + 1).flat_map(|y| (cx - 1..=cx + 1).map(move |x| y * w + x)).collect();
                for &i in &px {
                    for &j in &px {
                        let d = if i == j { 1.0 } else { 0.0 };
                        l[i][j] += d - (1.0 + (col[i] - mean).dot(inv * (col[j] - mean))) / 9.0;
                    }
                }
            }
        }
        let u: Vec<usize> = (0..n).filter(|i| !labels.known[*i]).collect();
        let mut m: Vec<Vec<f64>> = u.iter().map(|&i| u.iter().map(|&j| l[i][j]).collect()).collect();
        let mut b: Vec<f64> = u
            .iter()
            .map(|&i| {
                -(0..n).filter(|j| labels.known[*j]).map(|j| l[i][j] * labels.alpha[j] as f64).sum::<f64>()
            })
            .collect();
        let k = u.len();
        for c in 0..k {
            let p = (c..k).max_by(|x, y| m[*x][c].abs().total_cmp(&m[*y][c].abs())).unwrap();
            m.swap(c, p);
            b.swap(c, p);
            for r in c + 1..k {
                let f = m[r][c] / m[c][c];
                for q in c..k {
                    m[r][q] -= f * m[c][q];
                }
                b[r] -= f * b[c];
            }
        }
        let mut x = vec![0.0; k];
        for r in (0..k).rev() {
            x[r] = (b[r] - (r + 1..k).map(|q| m[r][q] * x[q]).sum::<f64>()) / m[r][r];
        }
        let maxd = u
            .iter()
            .zip(&x)
            .map(|(&i, v)| (a.data()[i] as f64 - v.clamp(0.0, 1.0)).abs())
            .fold(0.0, f64::max);
        assert!(k > 30 && maxd < 1e-3, "{k} unknowns, max difference {maxd}");
    }
}
