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

/// Row pairs per rayon task in the row stages (one batched FFT call each).
const PAIRS_PER_TASK: usize = 8;
/// Columns per rayon task in the column stage: 16 f64 = two cache lines of each row.
const BLOCK: usize = 16;

/// Makhoul's position of sample `m` in the reordered signal: `v_j = x_{2j}`,
/// `v_{N−1−j} = x_{2j+1}`.
#[inline]
fn packed_index(m: usize, n: usize) -> usize {
    if m % 2 == 0 {
        m / 2
    } else {
        n - 1 - m / 2
    }
}

/// DCT-II and its exact inverse along signals of length `n`.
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

    /// Makhoul's reordering of two signals into one complex signal (`a` in the real
    /// part, `b` in the imaginary part; [`packed_index`]).
    #[inline]
    fn pack(&self, a: &[T], b: &[T], z: &mut [Complex<T>]) {
        let n = self.n;
        for m in 0..n.div_ceil(2) {
            z[m] = Complex::new(a[2 * m], b[2 * m]);
        }
        for m in 0..n / 2 {
            z[n - 1 - m] = Complex::new(a[2 * m + 1], b[2 * m + 1]);
        }
    }

    /// The inverse of [`Self::pack`], scaled by `s` (the inverse FFT's 1/N): calls
    /// `put(m, s·a_m, s·b_m)` for every sample `m`, in order.
    #[inline]
    fn unpack(&self, z: &[Complex<T>], s: T, mut put: impl FnMut(usize, T, T)) {
        let n = self.n;
        for m in 0..n {
            let v = z[packed_index(m, n)];
            put(m, v.re * s, v.im * s);
        }
    }

    /// DCT-II spectra of both signals from the FFT `z` of their packed signal:
    /// `V_a = (Z_k + conj Z_{N−k}) / 2`, `V_b = (Z_k − conj Z_{N−k}) / 2i`, then
    /// `X_k = Re(e^{−iπk/2N} V_k)` (Makhoul 1980, Eq. 20).
    #[inline]
    fn spectra(&self, z: &[Complex<T>], a: &mut [T], b: &mut [T]) {
        let half = T::of_f64(0.5);
        let one = |zk: Complex<T>, zn: Complex<T>, (c, s): (T, T)| {
            let (ar, ai) = ((zk.re + zn.re) * half, (zk.im - zn.im) * half);
            let (br, bi) = ((zk.im + zn.im) * half, (zn.re - zk.re) * half);
            (c * ar + s * ai, c * br + s * bi)
        };
        // Z_{N−k} for k = 0 is Z_0 itself (indices mod N).
        (a[0], b[0]) = one(z[0], z[0], self.twiddle[0]);
        let mirror = z[1..].iter().rev();
        for ((((zk, zn), &tw), a), b) in
            z[1..].iter().zip(mirror).zip(&self.twiddle[1..]).zip(&mut a[1..]).zip(&mut b[1..])
        {
            (*a, *b) = one(*zk, *zn, tw);
        }
    }

    /// The FFT input whose inverse FFT is the packed signal of the signals with DCT-II
    /// spectra `a`, `b`: `V_k = e^{iπk/2N} (X_k − i X_{N−k})`, `X_N = 0` (the inverse
    /// of [`Self::spectra`], since `X_{N−k} = −Im(e^{−iπk/2N} V_k)` for a real signal).
    #[inline]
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
    /// (rows of length n), in parallel (the tests' reference for the fused stages).
    #[cfg(test)]
    fn rows(&self, data: &mut [T], inverse: bool) {
        let n = self.n;
        let scratch_len = self.scratch_len();
        let scale = T::of_f64(1.0 / n as f64);
        data.par_chunks_mut(2 * n).for_each(|pair| {
            let mut z = vec![Complex::new(T::zero(), T::zero()); n];
            let mut scratch = vec![Complex::new(T::zero(), T::zero()); scratch_len];
            let (a, b) = pair.split_at_mut(n);
            // An odd last row is paired with zeros (a zero row has a zero spectrum).
            let mut spare = vec![T::zero(); n];
            let b: &mut [T] = if b.is_empty() { &mut spare } else { b };
            if inverse {
                self.unspectra(a, b, &mut z);
                self.inverse.process_with_scratch(&mut z, &mut scratch);
                self.unpack(&z, scale, |m, va, vb| {
                    a[m] = va;
                    b[m] = vb;
                });
            } else {
                self.pack(a, b, &mut z);
                self.forward.process_with_scratch(&mut z, &mut scratch);
                self.spectra(&z, a, b);
            }
        });
    }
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
    ///
    /// Three passes over memory: the row DCTs of `λ (b − g)` into `d`; per block of
    /// [`BLOCK`] columns, the column DCT, the division and the inverse column DCT, into
    /// `t` (column blocks stored one after the other, each `h` rows of its width); the
    /// inverse row DCTs of `t` plus `g` into `x`. No transposes, no whole-image
    /// temporaries beyond `d` and `t`.
    pub(crate) fn solve(&self, b: &[f32], g: &[f32], lambda: f32, x: &mut [f32]) {
        let (w, h) = (self.w, self.h);
        let lam = f64::from(lambda);
        let mut d: Vec<T> = vec![T::zero(); w * h];
        self.rows_forward(b, g, T::of_f64(lam), &mut d);
        let mut t: Vec<T> = vec![T::zero(); w * h];
        self.columns(&d, lam, &mut t);
        drop(d);
        self.rows_inverse(&t, g, x);
    }

    /// `d` = the DCT-II along rows of `λ (b − g)`.
    fn rows_forward(&self, b: &[f32], g: &[f32], lt: T, d: &mut [T]) {
        let (w, h) = (self.w, self.h);
        let scratch_len = self.rows.scratch_len();
        let zero = Complex::new(T::zero(), T::zero());
        d.par_chunks_mut(2 * w * PAIRS_PER_TASK).enumerate().for_each(|(ci, chunk)| {
            let y0 = ci * 2 * PAIRS_PER_TASK;
            let pairs = (chunk.len() / w).div_ceil(2);
            let mut z = vec![zero; pairs * w];
            let mut scratch = vec![zero; scratch_len];
            let (mut ra, mut rb) = (vec![T::zero(); w], vec![T::zero(); w]);
            for (p, zp) in z.chunks_mut(w).enumerate() {
                let fill = |r: &mut [T], y: usize| {
                    if y < h {
                        let (br, gr) = (&b[y * w..][..w], &g[y * w..][..w]);
                        for ((v, &bv), &gv) in r.iter_mut().zip(br).zip(gr) {
                            *v = lt * (T::of_f32(bv) - T::of_f32(gv));
                        }
                    } else {
                        r.fill(T::zero());
                    }
                };
                fill(&mut ra, y0 + 2 * p);
                fill(&mut rb, y0 + 2 * p + 1);
                self.rows.pack(&ra, &rb, zp);
            }
            self.rows.forward.process_with_scratch(&mut z, &mut scratch);
            for (p, zp) in z.chunks(w).enumerate() {
                self.rows.spectra(zp, &mut ra, &mut rb);
                chunk[2 * p * w..][..w].copy_from_slice(&ra);
                if let Some(row) = chunk.get_mut((2 * p + 1) * w..(2 * p + 2) * w) {
                    row.copy_from_slice(&rb);
                }
            }
        });
    }

    /// `t` = per block of columns of `d`: the inverse column DCT of (the column DCT of
    /// `d` divided by `λ + e_y + e_x`) (module header). Block `k` covers columns
    /// `k·BLOCK ..` and is stored at `t[k·BLOCK·h ..]` as `h` rows of its width.
    fn columns(&self, d: &[T], lam: f64, t: &mut [T]) {
        let (w, h) = (self.w, self.h);
        let scratch_len = self.cols.scratch_len();
        let zero = Complex::new(T::zero(), T::zero());
        t.par_chunks_mut(h * BLOCK).enumerate().for_each(|(k, block)| {
            let c0 = k * BLOCK;
            let bw = block.len() / h;
            let pairs = bw.div_ceil(2);
            let mut z = vec![zero; pairs * h];
            let mut scratch = vec![zero; scratch_len];
            // Gather: each row of d contributes one contiguous run of bw values.
            for y in 0..h {
                let row = &d[y * w + c0..][..bw];
                let py = packed_index(y, h);
                for p in 0..pairs {
                    let im = if 2 * p + 1 < bw { row[2 * p + 1] } else { T::zero() };
                    z[p * h + py] = Complex::new(row[2 * p], im);
                }
            }
            self.cols.forward.process_with_scratch(&mut z, &mut scratch);
            let (mut ca, mut cb) = (vec![T::zero(); h], vec![T::zero(); h]);
            for (p, zp) in z.chunks_mut(h).enumerate() {
                self.cols.spectra(zp, &mut ca, &mut cb);
                // Divide by the eigenvalues of λ + L (module header).
                let exa = self.ex[c0 + 2 * p];
                let exb = self.ex.get(c0 + 2 * p + 1).copied().unwrap_or(exa);
                for ((a, b), &ey) in ca.iter_mut().zip(cb.iter_mut()).zip(&self.ey) {
                    *a = T::of_f64(a.to_f64() / (lam + ey + exa));
                    *b = T::of_f64(b.to_f64() / (lam + ey + exb));
                }
                self.cols.unspectra(&ca, &cb, zp);
            }
            self.cols.inverse.process_with_scratch(&mut z, &mut scratch);
            let s = T::of_f64(1.0 / h as f64);
            for (p, zp) in z.chunks(h).enumerate() {
                let has_b = 2 * p + 1 < bw;
                self.cols.unpack(zp, s, |m, va, vb| {
                    block[m * bw + 2 * p] = va;
                    if has_b {
                        block[m * bw + 2 * p + 1] = vb;
                    }
                });
            }
        });
    }

    /// `x = g +` the inverse DCT-II along rows of `t` (in [`Self::columns`]' layout).
    fn rows_inverse(&self, t: &[T], g: &[f32], x: &mut [f32]) {
        let (w, h) = (self.w, self.h);
        let scratch_len = self.rows.scratch_len();
        let zero = Complex::new(T::zero(), T::zero());
        let s = T::of_f64(1.0 / w as f64);
        x.par_chunks_mut(2 * w * PAIRS_PER_TASK).enumerate().for_each(|(ci, chunk)| {
            let y0 = ci * 2 * PAIRS_PER_TASK;
            let pairs = (chunk.len() / w).div_ceil(2);
            let mut z = vec![zero; pairs * w];
            let mut scratch = vec![zero; scratch_len];
            let (mut ra, mut rb) = (vec![T::zero(); w], vec![T::zero(); w]);
            let gather = |r: &mut [T], y: usize| {
                if y >= h {
                    r.fill(T::zero());
                    return;
                }
                for (k, seg) in r.chunks_mut(BLOCK).enumerate() {
                    let bw = seg.len();
                    seg.copy_from_slice(&t[k * BLOCK * h + y * bw..][..bw]);
                }
            };
            for (p, zp) in z.chunks_mut(w).enumerate() {
                gather(&mut ra, y0 + 2 * p);
                gather(&mut rb, y0 + 2 * p + 1);
                self.rows.unspectra(&ra, &rb, zp);
            }
            self.rows.inverse.process_with_scratch(&mut z, &mut scratch);
            for (p, zp) in z.chunks(w).enumerate() {
                let (ya, yb) = (y0 + 2 * p, y0 + 2 * p + 1);
                let (lo, hi) = chunk.split_at_mut((2 * p + 1) * w);
                let xa = &mut lo[2 * p * w..];
                let ga = &g[ya * w..][..w];
                if yb < h {
                    let (xb, gb) = (&mut hi[..w], &g[yb * w..][..w]);
                    self.rows.unpack(zp, s, |m, va, vb| {
                        xa[m] = (f64::from(ga[m]) + va.to_f64()) as f32;
                        xb[m] = (f64::from(gb[m]) + vb.to_f64()) as f32;
                    });
                } else {
                    self.rows.unpack(zp, s, |m, va, _| xa[m] = (f64::from(ga[m]) + va.to_f64()) as f32);
                }
            }
        });
    }
}

/// `‖rhs − A x‖ / ‖rhs‖` of `(λ + L) x = λ b + L g` over the whole `w`×`h` image
/// (Neumann border, peers README), f64, rows in parallel; `u ↦ L u` is
/// `n_p u_p − Σ_{q~p} u_q` with in-image neighbours only.
pub(crate) fn whole_residual(b: &[f32], g: &[f32], x: &[f32], lambda: f32, w: usize, h: usize) -> f64 {
    let lam = f64::from(lambda);
    // out = L u on row y (module header), branch-free inner loops.
    let lap_row = |u: &[f32], y: usize, out: &mut [f64]| {
        let row = &u[y * w..][..w];
        out.iter_mut().for_each(|o| *o = 0.0);
        for (o, pair) in out.iter_mut().zip(row.windows(2)) {
            *o += f64::from(pair[0]) - f64::from(pair[1]);
        }
        for (o, pair) in out[1..].iter_mut().zip(row.windows(2)) {
            *o += f64::from(pair[1]) - f64::from(pair[0]);
        }
        for ny in [y.wrapping_sub(1), y + 1] {
            if ny < h {
                let nb = &u[ny * w..][..w];
                for ((o, &c), &n) in out.iter_mut().zip(row).zip(nb) {
                    *o += f64::from(c) - f64::from(n);
                }
            }
        }
    };
    let parts: Vec<(f64, f64)> = (0..h)
        .into_par_iter()
        .map_init(
            || (vec![0.0f64; w], vec![0.0f64; w]),
            |(lg, lx), y| {
                lap_row(g, y, lg);
                lap_row(x, y, lx);
                let (br, xr) = (&b[y * w..][..w], &x[y * w..][..w]);
                let (mut num, mut den) = (0.0f64, 0.0f64);
                for (((&bv, &xv), &lgv), &lxv) in br.iter().zip(xr).zip(lg.iter()).zip(lx.iter()) {
                    // rhs = λ b + L g; A x = λ x + L x (module header).
                    let rhs = lam * f64::from(bv) + lgv;
                    let r = rhs - lam * f64::from(xv) - lxv;
                    num += r * r;
                    den += rhs * rhs;
                }
                (num, den)
            },
        )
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

    /// The 2-D solve by whole-image row transforms and explicit transposes, f64.
    fn reference_solve(b: &[f32], g: &[f32], lam: f64, w: usize, h: usize) -> Vec<f64> {
        let mut planner = FftPlanner::new();
        let (rows, cols) = (RowDct::<f64>::new(w, &mut planner), RowDct::<f64>::new(h, &mut planner));
        let transpose = |d: &[f64], w: usize, h: usize| {
            let mut t = vec![0.0; w * h];
            for y in 0..h {
                for x in 0..w {
                    t[x * h + y] = d[y * w + x];
                }
            }
            t
        };
        let mut d: Vec<f64> = b.iter().zip(g).map(|(&b, &g)| lam * (f64::from(b) - f64::from(g))).collect();
        rows.rows(&mut d, false);
        let mut t = transpose(&d, w, h);
        cols.rows(&mut t, false);
        let (ex, ey) = (eigenvalues(w), eigenvalues(h));
        for kx in 0..w {
            for ky in 0..h {
                t[kx * h + ky] /= lam + ey[ky] + ex[kx];
            }
        }
        cols.rows(&mut t, true);
        let mut d = transpose(&t, h, w);
        rows.rows(&mut d, true);
        d.iter().zip(g).map(|(&d, &g)| d + f64::from(g)).collect()
    }

    #[test]
    fn fused_stages_match_the_row_transform_reference() {
        // Widths below, at and across BLOCK, odd row and column counts, one-pixel sides.
        for (w, h) in [(1usize, 1usize), (1, 9), (9, 1), (33, 7), (5, 70), (16, 16), (17, 35), (48, 3)] {
            let b: Vec<f32> = (0..w * h).map(|i| ((i * 31 % 17) as f32) * 0.1 + 0.2).collect();
            let g: Vec<f32> = (0..w * h).map(|i| ((i * 7 % 13) as f32) * 0.05).collect();
            let want = reference_solve(&b, &g, 0.05, w, h);
            let mut x = vec![0.0f32; w * h];
            Plan::<f64>::new(w, h).solve(&b, &g, 0.05, &mut x);
            for (i, (&got, &want)) in x.iter().zip(&want).enumerate() {
                assert!(
                    (f64::from(got) - want).abs() <= 1e-6 * want.abs().max(1.0),
                    "{w}x{h} pixel {i}: {got} vs {want}"
                );
            }
            let rr = whole_residual(&b, &g, &x, 0.05, w, h);
            assert!(rr < 1e-5, "{w}x{h}: relative residual {rr}");
        }
    }
}
