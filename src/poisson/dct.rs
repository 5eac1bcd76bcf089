//! Exact solve of the whole-image screened Poisson problem `(λ + L) x = λ b + L g`
//! (Neumann border, λ > 0) by diagonalising the 5-point Laplacian with the DCT-II.
//!
//! With in-image neighbours only (peers README "Discretisation"), the 1-D operator
//! `n_p x_p − Σ_{q~p} x_q` on N cells has the DCT-II vectors `cos(π k (2n + 1) / 2N)`
//! as eigenvectors with eigenvalues `2 − 2 cos(π k / N)` (Strang, "The discrete cosine
//! transform", SIAM Review 41, 1999, §2). So `L = C⁻¹ diag(e_y + e_x) C` in 2-D, and
//! `x = g + C⁻¹ [C(λ (b − g)) / (λ + e_y + e_x)]`, the peers' `screened` formula.
//!
//! The transforms are Makhoul's (IEEE TASSP 28, 1980): a DCT-II of length N is one
//! complex FFT of length N of the reordered signal `(x_0, x_2, …, x_3, x_1)` and a
//! twiddle `Re(e^{−iπk/2N} V_k)`; its exact inverse is the twiddled spectrum
//! `e^{iπk/2N} (X_k − i X_{N−k})` through an inverse FFT. Two real rows share one
//! complex FFT (real part one row, imaginary part the other), so no FFT work is spent
//! on zeros. Rows are transformed in parallel (rayon), then the image is transposed in
//! tiles so that the columns are rows too. The FFTs are `rustfft` (mixed radix, so
//! 2160 = 2⁴·3³·5 is as cheap as a power of two; AVX when the CPU has it).

use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftNum, FftPlanner};
use std::sync::Arc;

/// The working precision of the transforms: f32 or f64.
pub(crate) trait Real: FftNum {
    fn of_f32(v: f32) -> Self;
    fn of_f64(v: f64) -> Self;
    fn to_f64(self) -> f64;
}

impl Real for f32 {
    fn of_f32(v: f32) -> Self {
        v
    }
    fn of_f64(v: f64) -> Self {
        v as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl Real for f64 {
    fn of_f32(v: f32) -> Self {
        f64::from(v)
    }
    fn of_f64(v: f64) -> Self {
        v
    }
    fn to_f64(self) -> f64 {
        self
    }
}

/// Row pairs per rayon task (one batched FFT call each).
const PAIRS_PER_TASK: usize = 8;
/// Tile edge of the transposes.
const TILE: usize = 32;

/// DCT-II and its exact inverse along rows of length `n`.
struct RowDct<T: Real> {
    n: usize,
    forward: Arc<dyn Fft<T>>,
    inverse: Arc<dyn Fft<T>>,
    /// `(cos, sin)(π k / 2N)` (Makhoul's twiddle).
    twiddle: Vec<(T, T)>,
}

impl<T: Real> RowDct<T> {
    fn new(n: usize, planner: &mut FftPlanner<T>) -> Self {
        let twiddle = (0..n)
            .map(|k| {
                let a = std::f64::consts::PI * k as f64 / (2.0 * n as f64);
                (T::of_f64(a.cos()), T::of_f64(a.sin()))
            })
            .collect();
        RowDct { n, forward: planner.plan_fft_forward(n), inverse: planner.plan_fft_inverse(n), twiddle }
    }

    fn scratch_len(&self) -> usize {
        self.forward.get_inplace_scratch_len().max(self.inverse.get_inplace_scratch_len())
    }

    /// Makhoul's reordering of two rows into one complex signal: `v_m = x_{2m}`,
    /// `v_{N−1−m} = x_{2m+1}`; row `a` in the real part, `b` in the imaginary part.
    fn pack(&self, a: &[T], b: &[T], z: &mut [Complex<T>]) {
        let n = self.n;
        for m in 0..n.div_ceil(2) {
            z[m] = Complex::new(a[2 * m], b[2 * m]);
        }
        for m in 0..n / 2 {
            z[n - 1 - m] = Complex::new(a[2 * m + 1], b[2 * m + 1]);
        }
    }

    /// The inverse of [`Self::pack`], scaled by `s` (the inverse FFT's 1/N).
    fn unpack(&self, z: &[Complex<T>], a: &mut [T], b: &mut [T], s: T) {
        let n = self.n;
        for m in 0..n.div_ceil(2) {
            a[2 * m] = z[m].re * s;
            b[2 * m] = z[m].im * s;
        }
        for m in 0..n / 2 {
            a[2 * m + 1] = z[n - 1 - m].re * s;
            b[2 * m + 1] = z[n - 1 - m].im * s;
        }
    }

    /// DCT-II spectra of both rows from the FFT `z` of their packed signal:
    /// `V_a = (Z_k + conj Z_{N−k}) / 2`, `V_b = (Z_k − conj Z_{N−k}) / 2i`, then
    /// `X_k = Re(e^{−iπk/2N} V_k)` (Makhoul 1980, Eq. 20).
    fn spectra(&self, z: &[Complex<T>], a: &mut [T], b: &mut [T]) {
        let n = self.n;
        let half = T::of_f64(0.5);
        for k in 0..n {
            let (zk, zn) = (z[k], z[(n - k) % n]);
            let (c, s) = self.twiddle[k];
            let (ar, ai) = ((zk.re + zn.re) * half, (zk.im - zn.im) * half);
            let (br, bi) = ((zk.im + zn.im) * half, (zn.re - zk.re) * half);
            a[k] = c * ar + s * ai;
            b[k] = c * br + s * bi;
        }
    }

    /// The FFT input whose inverse FFT is the packed signal of the rows with DCT-II
    /// spectra `a`, `b`: `V_k = e^{iπk/2N} (X_k − i X_{N−k})`, `X_N = 0` (the inverse
    /// of [`Self::spectra`], since `X_{N−k} = −Im(e^{−iπk/2N} V_k)` for a real signal).
    fn unspectra(&self, a: &[T], b: &[T], z: &mut [Complex<T>]) {
        let n = self.n;
        let zero = T::zero();
        for k in 0..n {
            let (c, s) = self.twiddle[k];
            let (ya, yb) = if k == 0 { (zero, zero) } else { (a[n - k], b[n - k]) };
            let (var, vai) = (c * a[k] + s * ya, s * a[k] - c * ya);
            let (vbr, vbi) = (c * b[k] + s * yb, s * b[k] - c * yb);
            z[k] = Complex::new(var - vbi, vai + vbr);
        }
    }

    /// DCT-II (`inverse` false) or its exact inverse of every row of `data`
    /// (rows of length n), in parallel.
    fn rows(&self, data: &mut [T], inverse: bool) {
        let n = self.n;
        let scratch_len = self.scratch_len();
        let scale = T::of_f64(1.0 / n as f64);
        data.par_chunks_mut(2 * n * PAIRS_PER_TASK).for_each(|chunk| {
            let rows = chunk.len() / n;
            let pairs = rows.div_ceil(2);
            let mut z = vec![Complex::new(T::zero(), T::zero()); pairs * n];
            let mut scratch = vec![Complex::new(T::zero(), T::zero()); scratch_len];
            // Stands in for the missing partner of an odd last row: zeros when read
            // first (a zero row, zero spectrum), overwritten by the second pass.
            let mut spare = vec![T::zero(); n];
            if inverse {
                pairs_of(chunk, &mut z, &mut spare, n, &mut |a, b, zp| self.unspectra(a, b, zp));
                self.inverse.process_with_scratch(&mut z, &mut scratch);
                pairs_of(chunk, &mut z, &mut spare, n, &mut |a, b, zp| self.unpack(zp, a, b, scale));
            } else {
                pairs_of(chunk, &mut z, &mut spare, n, &mut |a, b, zp| self.pack(a, b, zp));
                self.forward.process_with_scratch(&mut z, &mut scratch);
                pairs_of(chunk, &mut z, &mut spare, n, &mut |a, b, zp| self.spectra(zp, a, b));
            }
        });
    }
}

/// Calls `f(row 2p, row 2p + 1, z's p-th length-n block)` for each pair of rows of
/// `chunk`; an odd last row is paired with `spare`.
#[allow(clippy::type_complexity)]
fn pairs_of<T: Real>(
    chunk: &mut [T],
    z: &mut [Complex<T>],
    spare: &mut [T],
    n: usize,
    f: &mut dyn FnMut(&mut [T], &mut [T], &mut [Complex<T>]),
) {
    for (p, zp) in z.chunks_mut(n).enumerate() {
        let (lo, hi) = chunk.split_at_mut((2 * p + 1) * n);
        let a = &mut lo[2 * p * n..];
        let b = if hi.len() >= n { &mut hi[..n] } else { &mut *spare };
        f(a, b, zp);
    }
}

/// `out` (w rows of length h) = the transpose of `data` (h rows of length w), in
/// parallel over bands of output rows, in TILE×TILE tiles.
fn transpose<T: Real>(data: &[T], w: usize, h: usize, out: &mut [T]) {
    out.par_chunks_mut(h * TILE).enumerate().for_each(|(band, o)| {
        let x0 = band * TILE;
        let bw = o.len() / h;
        for y0 in (0..h).step_by(TILE) {
            for y in y0..(y0 + TILE).min(h) {
                let row = &data[y * w + x0..][..bw];
                for (dx, &v) in row.iter().enumerate() {
                    o[dx * h + y] = v;
                }
            }
        }
    });
}

/// A plan for one image size: both row transforms and the eigenvalues.
pub(crate) struct Plan<T: Real> {
    w: usize,
    h: usize,
    rows: RowDct<T>,
    cols: RowDct<T>,
    /// `2 − 2 cos(π k / N)` along x and y (the 1-D Neumann Laplacian's eigenvalues).
    ex: Vec<f64>,
    ey: Vec<f64>,
}

fn eigenvalues(n: usize) -> Vec<f64> {
    // 2 − 2 cos(π k / N) (module header; the peers' `solve_screened`).
    (0..n).map(|k| 2.0 - 2.0 * (std::f64::consts::PI * k as f64 / n as f64).cos()).collect()
}

impl<T: Real> Plan<T> {
    pub(crate) fn new(w: usize, h: usize) -> Self {
        let mut planner = FftPlanner::new();
        let rows = RowDct::new(w, &mut planner);
        let cols = RowDct::new(h, &mut planner);
        Plan { w, h, rows, cols, ex: eigenvalues(w), ey: eigenvalues(h) }
    }

    /// `x = g + C⁻¹ [C(λ (b − g)) / (λ + e_y + e_x)]` (module header) for one channel
    /// of `w`×`h` row-major f32 data; λ > 0.
    pub(crate) fn solve(&self, b: &[f32], g: &[f32], lambda: f32, x: &mut [f32]) {
        let (w, h) = (self.w, self.h);
        let lam = f64::from(lambda);
        let lt = T::of_f64(lam);
        let mut d: Vec<T> = vec![T::zero(); w * h];
        d.par_chunks_mut(w).zip(b.par_chunks(w).zip(g.par_chunks(w))).for_each(|(d, (b, g))| {
            for ((d, &b), &g) in d.iter_mut().zip(b).zip(g) {
                *d = lt * (T::of_f32(b) - T::of_f32(g));
            }
        });
        self.rows.rows(&mut d, false);
        let mut t = vec![T::zero(); w * h];
        transpose(&d, w, h, &mut t);
        self.cols.rows(&mut t, false);
        // Divide by the eigenvalues of λ + L; t's row kx holds the column spectrum.
        t.par_chunks_mut(h).zip(self.ex.par_iter()).for_each(|(row, &ex)| {
            for (v, &ey) in row.iter_mut().zip(&self.ey) {
                *v = T::of_f64(v.to_f64() / (lam + ey + ex));
            }
        });
        self.cols.rows(&mut t, true);
        transpose(&t, h, w, &mut d);
        self.rows.rows(&mut d, true);
        x.par_chunks_mut(w).zip(d.par_chunks(w).zip(g.par_chunks(w))).for_each(|(x, (d, g))| {
            for ((x, &d), &g) in x.iter_mut().zip(d).zip(g) {
                *x = (f64::from(g) + d.to_f64()) as f32;
            }
        });
    }
}

/// `‖rhs − A x‖ / ‖rhs‖` of `(λ + L) x = λ b + L g` over the whole `w`×`h` image
/// (Neumann border, peers README), f64, rows in parallel; `u ↦ L u` is
/// `n_p u_p − Σ_{q~p} u_q` with in-image neighbours only.
pub(crate) fn whole_residual(b: &[f32], g: &[f32], x: &[f32], lambda: f32, w: usize, h: usize) -> f64 {
    let lam = f64::from(lambda);
    let lap = |u: &[f32], xx: usize, y: usize| -> f64 {
        let p = y * w + xx;
        let up = f64::from(u[p]);
        let mut s = 0.0;
        if xx > 0 {
            s += up - f64::from(u[p - 1]);
        }
        if xx + 1 < w {
            s += up - f64::from(u[p + 1]);
        }
        if y > 0 {
            s += up - f64::from(u[p - w]);
        }
        if y + 1 < h {
            s += up - f64::from(u[p + w]);
        }
        s
    };
    let parts: Vec<(f64, f64)> = (0..h)
        .into_par_iter()
        .map(|y| {
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for xx in 0..w {
                let p = y * w + xx;
                // rhs = λ b + L g; A x = λ x + L x (module header).
                let rhs = lam * f64::from(b[p]) + lap(g, xx, y);
                let r = rhs - lam * f64::from(x[p]) - lap(x, xx, y);
                num += r * r;
                den += rhs * rhs;
            }
            (num, den)
        })
        .collect();
    let (num, den) = parts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    super::relative_norm(num, den)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// DCT-II from its definition, f64.
    fn naive_dct2(x: &[f64]) -> Vec<f64> {
        let n = x.len();
        (0..n)
            .map(|k| {
                (0..n)
                    .map(|m| {
                        x[m] * (std::f64::consts::PI * k as f64 * (2 * m + 1) as f64 / (2 * n) as f64).cos()
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn row_transform_matches_definition_and_inverts() {
        for n in [1usize, 2, 3, 5, 8, 15, 30] {
            for rows in [1usize, 2, 3, 17] {
                let data: Vec<f64> = (0..n * rows).map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.3).collect();
                let mut planner = FftPlanner::new();
                let dct = RowDct::<f64>::new(n, &mut planner);
                let mut t = data.clone();
                dct.rows(&mut t, false);
                for (r, row) in data.chunks(n).enumerate() {
                    let want = naive_dct2(row);
                    for k in 0..n {
                        assert!((t[r * n + k] - want[k]).abs() < 1e-10, "n {n} rows {rows} row {r} k {k}");
                    }
                }
                dct.rows(&mut t, true);
                for (a, b) in t.iter().zip(&data) {
                    assert!((a - b).abs() < 1e-12, "inverse n {n} rows {rows}");
                }
            }
        }
    }

    #[test]
    fn transpose_round_trip() {
        for (w, h) in [(1usize, 1usize), (33, 7), (5, 70), (64, 64)] {
            let data: Vec<f32> = (0..w * h).map(|i| i as f32).collect();
            let mut t = vec![0.0f32; w * h];
            transpose(&data, w, h, &mut t);
            for y in 0..h {
                for x in 0..w {
                    assert_eq!(t[x * h + y], data[y * w + x]);
                }
            }
            let mut back = vec![0.0f32; w * h];
            transpose(&t, h, w, &mut back);
            assert_eq!(back, data);
        }
    }
}
