//! Exact solve of the whole-image screened Poisson problem `(λ + L) x = λ b + L g`
//! (Neumann border, λ > 0): a DCT-II along the rows, then one tridiagonal solve per
//! column.
//!
//! With in-image neighbours only (peers README "Discretisation"), the 1-D operator
//! `n_p x_p − Σ_{q~p} x_q` on N cells has the DCT-II vectors `cos(π k (2n + 1) / 2N)`
//! as eigenvectors with eigenvalues `2 − 2 cos(π k / N)` (Strang, "The discrete cosine
//! transform", SIAM Review 41, 1999, §2). So `L = L_y + C_x⁻¹ diag(e_x) C_x`, and after
//! the row transform C_x the problem splits into one tridiagonal system per frequency
//! k_x: `(λ + e_x[k_x] + L_y) u = C_x(λ (b − g))[·, k_x]`, and `x = g + C_x⁻¹ u`
//! (Hockney, "A fast direct solution of Poisson's equation using Fourier analysis",
//! J. ACM 12, 1965). This is the same exact solution as the peers' `screened` formula
//! `g + C⁻¹ [C(λ (b − g)) / (λ + e_y + e_x)]` (diagonalising L_y too), at half the
//! transforms: the column DCT, division and inverse column DCT are replaced by one
//! elimination down and up each column, which streams the rows in memory order.
//!
//! The transforms are Makhoul's (IEEE TASSP 28, 1980): a DCT-II of length N is one
//! complex FFT of length N of the reordered signal `(x_0, x_2, …, x_3, x_1)` and a
//! twiddle `Re(e^{−iπk/2N} V_k)`; its exact inverse is the twiddled spectrum
//! `e^{iπk/2N} (X_k − i X_{N−k})` through an inverse FFT. Two real rows share one
//! complex FFT (real part one row, imaginary part the other), so no FFT work is spent
//! on zeros. Rows are transformed in parallel (rayon), the column systems in parallel
//! blocks of columns. The FFTs are `rustfft` (mixed radix, so any width works; AVX
//! when the CPU has it).

use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftNum, FftPlanner};
use std::sync::Arc;

use crate::simd::wide;

/// The working precision of a row transform: f32 (forward) or f64 (inverse), see [`Plan`].
pub(crate) trait Real: FftNum {
    fn of_f64(v: f64) -> Self;
}

impl Real for f32 {
    fn of_f64(v: f64) -> Self {
        v as f32
    }
}

impl Real for f64 {
    fn of_f64(v: f64) -> Self {
        v
    }
}

/// Row pairs per rayon task in the row stages (one batched FFT call each).
const PAIRS_PER_TASK: usize = 8;
/// Columns per rayon task in the column stage: 32 f64 = four cache lines of each row;
/// a block's pivots (2160 rows: 550 KB) stay in L2.
const BLOCK: usize = 32;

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
    #[inline(always)]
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
    #[inline(always)]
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
    #[inline(always)]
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
    #[inline(always)]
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

/// Per-worker buffers of the row stages (reused across the chunks a worker takes).
struct Buffers<T: Real> {
    /// `PAIRS_PER_TASK` packed row pairs, then the FFT's scratch.
    z: Vec<Complex<T>>,
    scratch: Vec<Complex<T>>,
    /// Two real rows.
    ra: Vec<T>,
    rb: Vec<T>,
}

impl<T: Real> Buffers<T> {
    fn new(w: usize, scratch_len: usize) -> Self {
        let zero = Complex::new(T::zero(), T::zero());
        Buffers {
            z: vec![zero; PAIRS_PER_TASK * w],
            scratch: vec![zero; scratch_len],
            ra: vec![T::zero(); w],
            rb: vec![T::zero(); w],
        }
    }
}

/// A plan for one image size: the row transforms and the eigenvalues along x. The
/// forward row DCT runs in f32, the elimination and the inverse row DCT in f64: the
/// forward transform's rounding is smoothed by the solve, while the inverse's lands on
/// x unsmoothed, where the Laplacian in the residual amplifies it. Measured on the
/// peers' 1024² inputs (max |x − exact| / relative residual): f64 throughout 6.0e-8 /
/// 1.22e-6; f32 forward 6.0e-8 / 1.22e-6; f32 inverse 1.5e-7 / 1.9e-6; f32 both
/// 1.8e-7 / 1.9e-6. 1.2e-6 is the rounding floor of any f32 x (module header of
/// `poisson`, "Precision").
pub(crate) struct Plan {
    w: usize,
    h: usize,
    forward: RowDct<f32>,
    inverse: RowDct<f64>,
    /// `2 − 2 cos(π k / N)` along x (the 1-D Neumann Laplacian's eigenvalues).
    ex: Vec<f64>,
}

fn eigenvalues(n: usize) -> Vec<f64> {
    // 2 − 2 cos(π k / N) (module header; the peers' `solve_screened`).
    (0..n).map(|k| 2.0 - 2.0 * (std::f64::consts::PI * k as f64 / n as f64).cos()).collect()
}

impl Plan {
    pub(crate) fn new(w: usize, h: usize) -> Self {
        let mut planner = FftPlanner::new();
        let forward = RowDct::new(w, &mut planner);
        let inverse = RowDct::new(w, &mut FftPlanner::new());
        Plan { w, h, forward, inverse, ex: eigenvalues(w) }
    }

    /// `x = g + C_x⁻¹ [(λ + e_x + L_y)⁻¹ C_x(λ (b − g))]` (module header) for every
    /// channel of `w`×`h` row-major pixels (one f32 per pixel, or interleaved RGB); λ > 0.
    /// `x` holds `b` on entry: the first pass reads all of `b` before the last one writes
    /// `x`, so no copy of `b` is needed.
    ///
    /// Three passes over memory: the row DCTs of `λ (b − g)` into `d` (channel-major
    /// rows); per block of [`BLOCK`] columns, one tridiagonal solve per column and
    /// channel, into `t`; the inverse row DCTs of `t` plus `g` into `x`. No transposes,
    /// no whole-image temporaries beyond `d` and `t`. The channels share the
    /// elimination's pivots and the FFT batches.
    pub(crate) fn solve_in_place<P: Pixel>(&self, x: &mut [P], g: &[P], lambda: f32) {
        let t = self.spectral_solve(x, g, lambda);
        self.rows_inverse(&t, g, x);
    }

    /// The first two passes of [`Plan::solve_in_place`]: `t`, the column solves of the row
    /// spectra.
    fn spectral_solve<P: Pixel>(&self, b: &[P], g: &[P], lambda: f32) -> Vec<f64> {
        let n = self.w * self.h;
        let lam = f64::from(lambda);
        let mut d = vec![0.0f32; P::C * n];
        self.rows_forward(b, g, lambda, &mut d);
        let mut t = vec![0.0f64; P::C * n];
        self.columns::<P>(&d, lam, &mut t);
        t
    }

    /// `d` = the DCT-II along rows of `λ (b − g)`; row `c·h + y` of `d` is row y of
    /// channel c.
    fn rows_forward<P: Pixel>(&self, b: &[P], g: &[P], lt: f32, d: &mut [f32]) {
        let (w, h) = (self.w, self.h);
        let nrows = P::C * h;
        let scratch_len = self.forward.scratch_len();
        let init = || Buffers::new(w, scratch_len);
        d.par_chunks_mut(2 * w * PAIRS_PER_TASK).enumerate().for_each_init(init, |buf, (ci, chunk)| {
            wide(
                #[inline(always)]
                || {
                    let r0 = ci * 2 * PAIRS_PER_TASK;
                    let pairs = (chunk.len() / w).div_ceil(2);
                    let Buffers { z, scratch, ra, rb } = buf;
                    let z = &mut z[..pairs * w];
                    for (p, zp) in z.chunks_mut(w).enumerate() {
                        let fill = |out: &mut [f32], r: usize| {
                            if r < nrows {
                                let (c, y) = (r / h, r % h);
                                let (br, gr) = (&b[y * w..][..w], &g[y * w..][..w]);
                                for ((v, bv), gv) in out.iter_mut().zip(br).zip(gr) {
                                    *v = lt * (bv.get(c) - gv.get(c));
                                }
                            } else {
                                out.fill(0.0);
                            }
                        };
                        fill(ra, r0 + 2 * p);
                        fill(rb, r0 + 2 * p + 1);
                        self.forward.pack(ra, rb, zp);
                    }
                    self.forward.forward.process_with_scratch(z, scratch);
                    for (p, zp) in z.chunks(w).enumerate() {
                        self.forward.spectra(zp, ra, rb);
                        chunk[2 * p * w..][..w].copy_from_slice(ra);
                        if let Some(row) = chunk.get_mut((2 * p + 1) * w..(2 * p + 2) * w) {
                            row.copy_from_slice(rb);
                        }
                    }
                },
            )
        });
    }

    /// `t` = per block of columns of `d` (row spectra, column `k` = frequency `k_x`)
    /// and per channel: the solution `u` of `(λ + e_x[k_x] + L_y) u = d[·, k_x]` along
    /// every column, where `L_y` is the 1-D Neumann Laplacian (tridiagonal: `n_y` on
    /// the diagonal, −1 off it) — after the row DCT the problem decouples into one such
    /// system per `k_x` (Hockney, J. ACM 12, 1965: Fourier analysis in one direction,
    /// tridiagonal elimination in the other). The systems are strictly diagonally
    /// dominant (λ > 0), so elimination without pivoting is stable. Block `k` covers
    /// columns `k·BLOCK ..` and is stored at `t[k·BLOCK·h·C ..]` as C channels of `h`
    /// rows of its width; the elimination runs in f64 on a per-block scratch.
    fn columns<P: Pixel>(&self, d: &[f32], lam: f64, t: &mut [f64]) {
        let (w, h) = (self.w, self.h);
        // The pivots' scratch is reused across the blocks a worker takes.
        t.par_chunks_mut(P::C * h * BLOCK).enumerate().for_each_init(
            Vec::new,
            |m: &mut Vec<f64>, (k, block)| {
                wide(
                    #[inline(always)]
                    || {
                        let c0 = k * BLOCK;
                        let bw = block.len() / (P::C * h);
                        // Diagonal without its n_y part: λ + e_x (module header).
                        let mut base = [0.0f64; BLOCK];
                        for (b, &ex) in base.iter_mut().zip(&self.ex[c0..c0 + bw]) {
                            *b = lam + ex;
                        }
                        // Thomas elimination with unit off-diagonals −1 (Hockney 1965): the pivot
                        // inverse m_y = 1 / (λ + e_x + n_y − m_{y−1}), d'_y = (d_y + d'_{y−1}) m_y,
                        // then u_{h−1} = d'_{h−1}, u_y = d'_y + m_y u_{y+1}. The pivots depend on
                        // the operator only, so all channels share them; d' is kept in the output
                        // block (T = f64 in the solver, so nothing is rounded in between).
                        m.resize(h * bw, 0.0);
                        let mut mprev = [0.0f64; BLOCK];
                        for y in 0..h {
                            // n_y = in-image vertical neighbours (peers README "Discretisation").
                            let ny = f64::from(u8::from(y > 0) + u8::from(y + 1 < h));
                            let mr = &mut m[y * bw..][..bw];
                            for j in 0..bw {
                                mr[j] = 1.0 / (base[j] + ny - mprev[j]);
                                mprev[j] = mr[j];
                            }
                        }
                        for (c, out) in block.chunks_exact_mut(h * bw).enumerate() {
                            let mut dprev = [0.0f64; BLOCK];
                            for y in 0..h {
                                let row = &d[(c * h + y) * w + c0..][..bw];
                                let (mr, o) = (&m[y * bw..][..bw], &mut out[y * bw..][..bw]);
                                for j in 0..bw {
                                    dprev[j] = (f64::from(row[j]) + dprev[j]) * mr[j];
                                    o[j] = dprev[j];
                                }
                            }
                            let mut next = [0.0f64; BLOCK];
                            for y in (0..h).rev() {
                                let (mr, o) = (&m[y * bw..][..bw], &mut out[y * bw..][..bw]);
                                for j in 0..bw {
                                    // u_{h−1} = d'_{h−1}: next is 0 there.
                                    next[j] = o[j] + mr[j] * next[j];
                                    o[j] = next[j];
                                }
                            }
                        }
                    },
                )
            },
        );
    }

    /// `x = g +` the inverse DCT-II along rows of `t` (in [`Self::columns`]' layout),
    /// every channel.
    fn rows_inverse<P: Pixel>(&self, t: &[f64], g: &[P], x: &mut [P]) {
        let (w, h) = (self.w, self.h);
        let scratch_len = self.inverse.scratch_len();
        let s = 1.0 / w as f64;
        let init = || Buffers::new(w, scratch_len);
        x.par_chunks_mut(2 * w * PAIRS_PER_TASK).enumerate().for_each_init(init, |buf, (ci, chunk)| {
            wide(
                #[inline(always)]
                || {
                    let y0 = ci * 2 * PAIRS_PER_TASK;
                    let rows = chunk.len() / w;
                    let pairs = rows.div_ceil(2);
                    let Buffers { z, scratch, ra, rb } = buf;
                    let z = &mut z[..pairs * w];
                    for c in 0..P::C {
                        // Row y of channel c of t (block layout of `columns`); zeros past the end.
                        let gather = |r: &mut [f64], y: usize| {
                            if y >= y0 + rows {
                                r.fill(0.0);
                                return;
                            }
                            for (k, seg) in r.chunks_mut(BLOCK).enumerate() {
                                let bw = seg.len();
                                seg.copy_from_slice(&t[k * BLOCK * h * P::C + (c * h + y) * bw..][..bw]);
                            }
                        };
                        for (p, zp) in z.chunks_mut(w).enumerate() {
                            gather(ra, y0 + 2 * p);
                            gather(rb, y0 + 2 * p + 1);
                            self.inverse.unspectra(ra, rb, zp);
                        }
                        self.inverse.inverse.process_with_scratch(z, scratch);
                        for (p, zp) in z.chunks(w).enumerate() {
                            let (ya, yb) = (y0 + 2 * p, y0 + 2 * p + 1);
                            let (lo, hi) = chunk.split_at_mut((2 * p + 1) * w);
                            let xa = &mut lo[2 * p * w..];
                            let ga = &g[ya * w..][..w];
                            if yb < y0 + rows {
                                let (xb, gb) = (&mut hi[..w], &g[yb * w..][..w]);
                                self.inverse.unpack(zp, s, |m, va, vb| {
                                    xa[m].set(c, (f64::from(ga[m].get(c)) + va) as f32);
                                    xb[m].set(c, (f64::from(gb[m].get(c)) + vb) as f32);
                                });
                            } else {
                                self.inverse.unpack(zp, s, |m, va, _| {
                                    xa[m].set(c, (f64::from(ga[m].get(c)) + va) as f32)
                                });
                            }
                        }
                    }
                },
            )
        });
    }
}

/// A pixel the DCT solve works on: one channel (`f32`) or interleaved RGB (`[f32; 3]`,
/// the layout of [`crate::Image`], so the three channels need no copies).
pub(crate) trait Pixel: Copy + Send + Sync {
    /// Channels per pixel (at most 3).
    const C: usize;
    fn get(&self, c: usize) -> f32;
    fn set(&mut self, c: usize, v: f32);
    /// The pixels as one f32 slice, channels interleaved (for `whole_residual`).
    #[cfg(test)]
    fn flat(s: &[Self]) -> &[f32];
}

impl Pixel for f32 {
    const C: usize = 1;
    #[inline]
    fn get(&self, _: usize) -> f32 {
        *self
    }
    #[inline]
    fn set(&mut self, _: usize, v: f32) {
        *self = v;
    }
    #[cfg(test)]
    fn flat(s: &[Self]) -> &[f32] {
        s
    }
}

impl Pixel for [f32; 3] {
    const C: usize = 3;
    #[inline]
    fn get(&self, c: usize) -> f32 {
        self[c]
    }
    #[inline]
    fn set(&mut self, c: usize, v: f32) {
        self[c] = v;
    }
    #[cfg(test)]
    fn flat(s: &[Self]) -> &[f32] {
        s.as_flattened()
    }
}

/// `‖rhs − A x‖ / ‖rhs‖` per channel of `(λ + L) x = λ b + L g` over the whole
/// `w`×`h` image (Neumann border, peers README), f64, rows in parallel. One pass over
/// the interleaved rows (all channels at once, neighbours C floats apart): with a
/// missing (out-of-image) neighbour replaced by the pixel itself, `L u` is
/// `Σ_{4 neighbours} (u_p − u_q)`, which is `n_p u_p − Σ_{q~p} u_q`; and
/// `rhs − A x = λ (b − x) + L (g − x)`, with `g − x` exact in f64.
#[cfg(test)]
pub(crate) fn whole_residual<P: Pixel>(
    b: &[P],
    g: &[P],
    x: &[P],
    lambda: f32,
    w: usize,
    h: usize,
) -> Vec<f64> {
    let lam = f64::from(lambda);
    let c = P::C;
    let (b, g, x) = (P::flat(b), P::flat(g), P::flat(x));
    let rw = c * w;
    let parts: Vec<[(f64, f64); 3]> = (0..h)
        .into_par_iter()
        .map(|y| {
            fn row(v: &[f32], yy: usize, rw: usize) -> &[f32] {
                &v[yy * rw..][..rw]
            }
            // Missing rows above / below: the row itself (contributes u_p − u_p = 0).
            let (yu, yd) = (y.saturating_sub(1), (y + 1).min(h - 1));
            let (gc, gu, gd) = (row(g, y, rw), row(g, yu, rw), row(g, yd, rw));
            let (xc, xu, xd) = (row(x, y, rw), row(x, yu, rw), row(x, yd, rw));
            let bc = row(b, y, rw);
            let mut acc = [(0.0f64, 0.0f64); 3];
            for k in 0..rw {
                // West / east neighbour in the same channel, or the pixel itself.
                let kw = if k >= c { k - c } else { k };
                let ke = if k + c < rw { k + c } else { k };
                let (g0, x0) = (f64::from(gc[k]), f64::from(xc[k]));
                let u0 = g0 - x0;
                let nb = [(gc[kw], xc[kw]), (gc[ke], xc[ke]), (gu[k], xu[k]), (gd[k], xd[k])];
                let (mut lg, mut lu) = (0.0f64, 0.0f64);
                for (gq, xq) in nb {
                    let gq = f64::from(gq);
                    lg += g0 - gq;
                    lu += u0 - (gq - f64::from(xq));
                }
                let bv = f64::from(bc[k]);
                // rhs = λ b + L g; rhs − A x = λ (b − x) + L (g − x) (module header).
                let rhs = lam * bv + lg;
                let r = lam * (bv - x0) + lu;
                let a = &mut acc[k % c];
                a.0 += r * r;
                a.1 += rhs * rhs;
            }
            acc
        })
        .collect();
    (0..c)
        .map(|ch| {
            let (num, den) = parts.iter().fold((0.0, 0.0), |a, p| (a.0 + p[ch].0, a.1 + p[ch].1));
            super::relative_norm(num, den)
        })
        .collect()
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
            let mut x = b.clone();
            Plan::new(w, h).solve_in_place(&mut x, &g, 0.05);
            for (i, (&got, &want)) in x.iter().zip(&want).enumerate() {
                assert!(
                    (f64::from(got) - want).abs() <= 1e-6 * want.abs().max(1.0),
                    "{w}x{h} pixel {i}: {got} vs {want}"
                );
            }
            let rr = whole_residual(&b, &g, &x, 0.05, w, h)[0];
            assert!(rr < 1e-5, "{w}x{h}: relative residual {rr}");
        }
    }

    #[test]
    fn interleaved_rgb_matches_the_reference_per_channel() {
        // Odd heights pair rows of different channels in one FFT; widths across BLOCK.
        for (w, h) in [(1usize, 1usize), (7, 1), (1, 6), (33, 7), (17, 36), (40, 9)] {
            let chan = |c: usize, k: usize, s: f32| -> Vec<f32> {
                (0..w * h).map(|i| (((i + 5 * c) * k % 19) as f32) * s + 0.1 * c as f32).collect()
            };
            let (bs, gs): (Vec<Vec<f32>>, Vec<Vec<f32>>) =
                (0..3).map(|c| (chan(c, 31, 0.1), chan(c, 7, 0.05))).unzip();
            let px = |v: &[Vec<f32>]| -> Vec<[f32; 3]> {
                (0..w * h).map(|i| [v[0][i], v[1][i], v[2][i]]).collect()
            };
            let (b, g) = (px(&bs), px(&gs));
            let mut x = b.clone();
            Plan::new(w, h).solve_in_place(&mut x, &g, 0.05);
            let rr = whole_residual(&b, &g, &x, 0.05, w, h);
            for c in 0..3 {
                let want = reference_solve(&bs[c], &gs[c], 0.05, w, h);
                for (i, want) in want.iter().enumerate() {
                    let got = f64::from(x[i][c]);
                    assert!(
                        (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                        "{w}x{h} c {c} pixel {i}: {got} vs {want}"
                    );
                }
                let xc: Vec<f32> = x.iter().map(|p| p[c]).collect();
                let single = whole_residual(&bs[c], &gs[c], &xc, 0.05, w, h)[0];
                assert_eq!(rr[c], single, "{w}x{h} c {c}: residual per channel");
                assert!(rr[c] < 1e-5, "{w}x{h} c {c}: relative residual {}", rr[c]);
            }
        }
    }
}
