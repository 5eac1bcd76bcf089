//! Geometric multigrid on the masked domain: the level hierarchy, the red-black
//! Gauss–Seidel smoother (rows in parallel), grid transfers, the V-cycle and the
//! multigrid-preconditioned conjugate gradient driver. See the module header of
//! [`super`] for the method and the measurements.

// Index loops over neighbouring cells read more clearly than iterator chains here.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use crate::simd::wide;

/// Coarsening stops once a level has at most this many cells; that level is solved
/// exactly by a dense Cholesky factorisation.
const COARSEST_CELLS: usize = 256;
/// Levels smaller than this many cells are processed on one thread.
const PARALLEL_CELLS: usize = 1 << 14;
/// Pre- and post-smoothing red-black sweeps per V-cycle on level 0 and on the coarse
/// levels. Measured on the peers' 1024² inputs (PCG iterations Dirichlet disk /
/// screened whole image, CPU s for 3 channels): (2, 2) 10 / 5, 0.28–0.38 / 0.50–0.55;
/// (1, 1) 15 / 6–7, 0.32 / 0.46; (1, 3) 11 / 6, 0.28 / 0.48; (2, 3) 8–9 / 4–5,
/// 0.26–0.27 / 0.48–0.49; (2, 4) 8 / 4–5, 0.26 / 0.50. Coarse sweeps are cheap and
/// make the coarse-grid correction better on the irregular Dirichlet boundary.
/// Rechecked on 2026-12-14 after the smoother's vectorised store (CPU s per 3-channel
/// solve at 1024² / 2048², PCG iterations; (fine, level 1, coarser)): (2, 3, 3) 0.22 /
/// 1.02, 9 / 10; (2, 2, 2) 0.22 / 1.22, 10 / 11–12; (3, 3, 3) 0.21 / 1.02, 8–9 / 9;
/// (1, 2, 2) 0.21 / 1.16, 12 / 13; (1, 3, 3) 0.24 / 1.20; (2, 3, 2) 0.26 / 1.02.
/// (3, 3, 3) ties but stopped further from the exact answer at 2048² (max 1.6e-5 vs 1.0e-5).
const SWEEPS_FINE: usize = 2;
const SWEEPS_COARSE: usize = 3;

fn sweeps(level: usize) -> usize {
    if level == 0 {
        SWEEPS_FINE
    } else {
        SWEEPS_COARSE
    }
}

/// One grid of the hierarchy: a variable-coefficient 5-point operator
/// `(A x)_p = diag_p x_p − Σ_{q~p} w_pq x_q` on the active cells (a weighted graph
/// Laplacian plus a positive diagonal: mass λ and Dirichlet "leak" to inactive cells).
pub(crate) struct Level {
    pub w: usize,
    pub h: usize,
    /// Diagonal of A; 0 for inactive (Dirichlet) cells.
    pub diag: Vec<f32>,
    /// 1 / diag on active cells, 0 on inactive ones.
    pub inv: Vec<f32>,
    /// Weight of the edge (p, p + 1); 0 where either end is inactive or at the last column.
    pub we: Vec<f32>,
    /// Weight of the edge (p, p + w); 0 where either end is inactive or at the last row.
    pub ws: Vec<f32>,
    /// A row of zeros, standing in for the missing row above the first / below the last.
    zero: Vec<f32>,
    /// [`parity_masks`] of the row width.
    sel: Vec<u32>,
    /// Level 0 only: the stiffness part n_p of the diagonal (exact small integers) and
    /// λ, so that [`residual64`] uses the exact `λ + n_p` (in f32, 4.05 is off by
    /// 6e-8 relative, which on image data is a 1e-6 relative residual).
    kdiag: Vec<f32>,
    lambda: f64,
    /// Level 0: every edge between unknowns has weight 1 and x is kept 0 off the
    /// unknowns, so the hot loops read no weights (only `inv`, `diag`).
    uniform: bool,
}

impl Level {
    /// A level from its diagonal and edge weights; `exact` = level 0's (n_p, λ) (see
    /// `kdiag`), which also marks the level as uniform.
    fn new(
        w: usize,
        h: usize,
        diag: Vec<f32>,
        we: Vec<f32>,
        ws: Vec<f32>,
        exact: Option<(Vec<f32>, f64)>,
    ) -> Self {
        let inv = diag.iter().map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 }).collect();
        let uniform = exact.is_some();
        let (kdiag, lambda) = exact.unwrap_or((Vec::new(), 0.0));
        Level { w, h, diag, inv, we, ws, zero: vec![0.0; w], sel: parity_masks(w), kdiag, lambda, uniform }
    }

    fn n(&self) -> usize {
        self.w * self.h
    }
}

/// The coefficients of one row of a general (coarse) level.
struct Coefs<'a> {
    we: &'a [f32],
    ws: &'a [f32],
    wn: &'a [f32],
}

/// Row `y` of a general level as [`Coefs`].
fn row_coefs(lv: &Level, y: usize) -> Coefs<'_> {
    let (w, base) = (lv.w, y * lv.w);
    let wn = if y > 0 { &lv.ws[base - w..base] } else { &lv.zero[..] };
    Coefs { we: &lv.we[base..base + w], ws: &lv.ws[base..base + w], wn }
}

/// Per-dimension cell-centred linear interpolation from a coarse grid of `nc` cells to
/// a fine grid of `nf` cells: fine i lies in coarse i/2 (weight 3/4) next to coarse
/// i/2 ± 1 (weight 1/4); at the ends the whole weight goes to i/2 (standard
/// cell-centred bilinear prolongation, e.g. Trottenberg et al., "Multigrid", §2.8.4).
#[derive(Clone, Copy)]
struct Interp {
    c: usize,
    cn: usize,
    wc: f32,
    wn: f32,
}

fn interp_table(nf: usize, nc: usize) -> Vec<Interp> {
    (0..nf)
        .map(|i| {
            let c = i / 2;
            let n = if i % 2 == 0 { c.checked_sub(1) } else { (c + 1 < nc).then_some(c + 1) };
            match n {
                Some(n) => Interp { c, cn: n, wc: 0.75, wn: 0.25 },
                None => Interp { c, cn: c, wc: 1.0, wn: 0.0 },
            }
        })
        .collect()
}

/// The transpose of [`interp_table`]: for each coarse cell, the fine cells and weights
/// that restrict onto it (restriction R = Pᵀ keeps the V-cycle symmetric, so it can
/// precondition CG).
fn restrict_table(table: &[Interp], nc: usize) -> Vec<Vec<(usize, f32)>> {
    let mut out = vec![Vec::with_capacity(4); nc];
    for (i, t) in table.iter().enumerate() {
        out[t.c].push((i, t.wc));
        if t.wn != 0.0 {
            out[t.cn].push((i, t.wn));
        }
    }
    out
}

/// Transfer tables between level l (fine) and level l + 1.
struct Transfer {
    px: Vec<Interp>,
    py: Vec<Interp>,
    rx: Vec<Vec<(usize, f32)>>,
    ry: Vec<Vec<(usize, f32)>>,
}

/// Dense Cholesky factor of the coarsest operator on its active cells.
struct Coarsest {
    idx: Vec<usize>,
    l: Vec<f64>,
}

/// The whole hierarchy; built once per (mask, λ) and shared by the channels.
pub(crate) struct Hierarchy {
    pub levels: Vec<Level>,
    transfers: Vec<Transfer>,
    coarsest: Coarsest,
    /// Work arrays of finished solves, for the next channel's [`pcg`]: a channel's solve
    /// touches seven level-0 arrays, and fresh ones are fresh pages that the kernel
    /// zeroes on first touch (10–25 % of a 1024² solve's time in `perf`, as
    /// `clear_page_erms`). Every array is written before it is read, so a reused one
    /// needs no clearing (see [`Work`]).
    pool: std::sync::Mutex<Vec<Work>>,
}

/// Builds level 0 from the masked crop: `active[p]` = p is an unknown, `count[p]` =
/// n_p, the number of in-image 4-neighbours (peers README "Discretisation").
pub(crate) fn fine_level(
    w: usize,
    h: usize,
    active: &[bool],
    count: &[u8],
    lambda: f32,
) -> (Level, Vec<f32>) {
    let n = w * h;
    let mut we = vec![0.0f32; n];
    let mut ws = vec![0.0f32; n];
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            // Edge weight 1 between two unknowns (5-point Laplacian, peers README).
            if x + 1 < w && active[p] && active[p + 1] {
                we[p] = 1.0;
            }
            if y + 1 < h && active[p] && active[p + w] {
                ws[p] = 1.0;
            }
        }
    }
    let mut diag = vec![0.0f32; n];
    let mut leak = vec![0.0f32; n];
    for p in 0..n {
        if active[p] {
            // Diagonal λ + n_p (peers README: "(λ + n_p) x_p − Σ_{q masked} x_q").
            diag[p] = lambda + f32::from(count[p]);
            let x = p % w;
            let y = p / w;
            let mut links = we[p] + ws[p];
            if x > 0 {
                links += we[p - 1];
            }
            if y > 0 {
                links += ws[p - w];
            }
            // Leak = n_p − (masked neighbours) = unmasked in-image neighbours (Dirichlet).
            leak[p] = f32::from(count[p]) - links;
        }
    }
    let kdiag = (0..n).map(|p| if active[p] { f32::from(count[p]) } else { 0.0 }).collect();
    let level = Level::new(w, h, diag, we, ws, Some((kdiag, f64::from(lambda))));
    (level, leak)
}

/// Rediscretises level l on the grid of half resolution: a coarse cell is active when
/// any child is (mask OR). Coefficients come from aggregating the fine operator
/// (piecewise-constant Galerkin PᵀAP, mass summed) with the stiffness part (edges and
/// Dirichlet leak) halved, which on the regular interior is exactly the coarse 5-point
/// operator `4λ + L_2h` in fine units — i.e. a rediscretisation that also knows where
/// the irregular Dirichlet boundary and the Neumann image border are.
fn coarsen(f: &Level, fmass: &[f32], fleak: &[f32]) -> (Level, Vec<f32>, Vec<f32>) {
    let (wf, hf) = (f.w, f.h);
    let (w, h) = (wf.div_ceil(2), hf.div_ceil(2));
    let n = w * h;
    let mut mass = vec![0.0f32; n];
    let mut leak = vec![0.0f32; n];
    let mut active = vec![false; n];
    let mut we = vec![0.0f32; n];
    let mut ws = vec![0.0f32; n];
    for yc in 0..h {
        for xc in 0..w {
            let p = yc * w + xc;
            for yf in 2 * yc..(2 * yc + 2).min(hf) {
                for xf in 2 * xc..(2 * xc + 2).min(wf) {
                    let q = yf * wf + xf;
                    if f.diag[q] > 0.0 {
                        active[p] = true;
                        // Mass term λ‖x − b‖² aggregates by area (Galerkin, not halved).
                        mass[p] += fmass[q];
                        // Stiffness halves per coarsening (see fn doc).
                        leak[p] += 0.5 * fleak[q];
                    }
                }
            }
            let xf = 2 * xc + 1;
            if xc + 1 < w && xf + 1 < wf {
                for yf in 2 * yc..(2 * yc + 2).min(hf) {
                    we[p] += 0.5 * f.we[yf * wf + xf];
                }
            }
            let yf = 2 * yc + 1;
            if yc + 1 < h && yf + 1 < hf {
                for xf in 2 * xc..(2 * xc + 2).min(wf) {
                    ws[p] += 0.5 * f.ws[yf * wf + xf];
                }
            }
        }
    }
    let mut diag = vec![0.0f32; n];
    for p in 0..n {
        if active[p] {
            let (x, y) = (p % w, p / w);
            let mut d = mass[p] + leak[p] + we[p] + ws[p];
            if x > 0 {
                d += we[p - 1];
            }
            if y > 0 {
                d += ws[p - w];
            }
            diag[p] = d;
        }
    }
    let level = Level::new(w, h, diag, we, ws, None);
    (level, mass, leak)
}

fn factor_coarsest(lv: &Level) -> Coarsest {
    let idx: Vec<usize> = (0..lv.n()).filter(|&p| lv.diag[p] > 0.0).collect();
    let m = idx.len();
    let mut pos = vec![usize::MAX; lv.n()];
    for (k, &p) in idx.iter().enumerate() {
        pos[p] = k;
    }
    let mut a = vec![0.0f64; m * m];
    for (k, &p) in idx.iter().enumerate() {
        a[k * m + k] = f64::from(lv.diag[p]);
        let (x, y) = (p % lv.w, p / lv.w);
        let mut link = |q: usize, wgt: f32| {
            if wgt != 0.0 && pos[q] != usize::MAX {
                a[k * m + pos[q]] = -f64::from(wgt);
            }
        };
        if x + 1 < lv.w {
            link(p + 1, lv.we[p]);
        }
        if x > 0 {
            link(p - 1, lv.we[p - 1]);
        }
        if y + 1 < lv.h {
            link(p + lv.w, lv.ws[p]);
        }
        if y > 0 {
            link(p - lv.w, lv.ws[p - lv.w]);
        }
    }
    let dmax = (0..m).map(|k| a[k * m + k]).fold(0.0f64, f64::max);
    // In-place Cholesky A = L Lᵀ (lower triangle); a pivot floor guards the
    // numerically singular case (λ ≈ 0 with no Dirichlet cell).
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        let d = d.max(1e-12 * dmax).sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / d;
        }
    }
    Coarsest { idx, l: a }
}

impl Hierarchy {
    pub(crate) fn new(fine: Level, fleak: Vec<f32>, lambda: f32) -> Self {
        let mut mass: Vec<f32> = fine.diag.iter().map(|&d| if d > 0.0 { lambda } else { 0.0 }).collect();
        let mut leak = fleak;
        let mut levels = vec![fine];
        let mut transfers = Vec::new();
        while levels.last().is_some_and(|l| l.n() > COARSEST_CELLS) && levels.len() < 24 {
            let f = levels.last().expect("non-empty");
            let (c, m, lk) = coarsen(f, &mass, &leak);
            let px = interp_table(f.w, c.w);
            let py = interp_table(f.h, c.h);
            let rx = restrict_table(&px, c.w);
            let ry = restrict_table(&py, c.h);
            transfers.push(Transfer { px, py, rx, ry });
            levels.push(c);
            mass = m;
            leak = lk;
        }
        let coarsest = factor_coarsest(levels.last().expect("non-empty"));
        Hierarchy { levels, transfers, coarsest, pool: std::sync::Mutex::new(Vec::new()) }
    }
}

fn bands(lv: &Level) -> usize {
    if lv.n() < PARALLEL_CELLS {
        1
    } else {
        let t = rayon::current_num_threads().max(1);
        (8 * t).min(lv.h).max(1)
    }
}

/// Updates the cells of one colour ((x + y) % 2 == colour) of row `y` in place.
/// `tmp` is a scratch row of length w.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn smooth_row(
    lv: &Level,
    y: usize,
    colour: usize,
    up: &[f32],
    cur: &mut [f32],
    down: &[f32],
    f: &[f32],
    tmp: &mut [f32],
) {
    let w = lv.w;
    let base = y * w;
    let (f, inv) = (&f[base..base + w], &lv.inv[base..base + w]);
    let (up, down, tmp) = (&up[..w], &down[..w], &mut tmp[..w]);
    // Gauss–Seidel update x_p = (f_p + Σ_q w_pq x_q) / diag_p (paper Eq. 2 solved "by
    // Gauss–Seidel", here on the 5-point system of the peers README). All cells of the
    // row are computed from the unchanged other colour (vectorisable loops), then the
    // cells of this colour are stored. Inactive cells have inv = 0 and stay 0. On
    // level 0 every weight between unknowns is 1 and x = 0 off the unknowns, so
    // Σ_{q masked} x_q = Σ_q x_q and no weights are read.
    let general = if lv.uniform { None } else { Some(row_coefs(lv, y)) };
    let vert = |i: usize| match &general {
        None => up[i] + down[i],
        Some(c) => c.wn[i] * up[i] + c.ws[i] * down[i],
    };
    let we = |i: usize| general.as_ref().map_or(1.0, |c| c.we[i]);
    if w == 1 {
        if (colour + y) % 2 == 0 {
            cur[0] = (f[0] + vert(0)) * inv[0];
        }
        return;
    }
    let l = w - 1;
    tmp[0] = (f[0] + vert(0) + we(0) * cur[1]) * inv[0];
    tmp[l] = (f[l] + vert(l) + we(l - 1) * cur[l - 1]) * inv[l];
    if w > 2 {
        // Interior cells 1..w−1 in one pass: the west + east sum is formed inside the
        // update, in the order a separate pass had, so the bits are unchanged.
        let m = l - 1;
        let (t, fi, u, d, iv) = (&mut tmp[1..l], &f[1..l], &up[1..l], &down[1..l], &inv[1..l]);
        let (xw, xe) = (&cur[..m], &cur[2..m + 2]);
        match &general {
            None => {
                for k in 0..m {
                    t[k] = (fi[k] + u[k] + d[k] + (xw[k] + xe[k])) * iv[k];
                }
            }
            Some(c) => {
                let (wn, ws) = (&c.wn[1..l], &c.ws[1..l]);
                let (ww, we) = (&c.we[..m], &c.we[1..m + 1]);
                for k in 0..m {
                    let hz = ww[k] * xw[k] + we[k] * xe[k];
                    t[k] = (fi[k] + wn[k] * u[k] + ws[k] * d[k] + hz) * iv[k];
                }
            }
        }
    }
    // Store this colour, the cells x with x % 2 == (colour + y) % 2, by a bit-mask blend
    // (a branch-free loop the compiler vectorises; the strided pair stores it replaces
    // did not vectorise).
    let odd = (colour + y) % 2;
    let sel = &lv.sel[odd..odd + w];
    for ((c, &t), &m) in cur.iter_mut().zip(tmp.iter()).zip(sel) {
        *c = f32::from_bits((t.to_bits() & m) | (c.to_bits() & !m));
    }
}

/// `w + 1` alternating bit masks, all ones at even indices: `sel[o..o + w]` selects
/// the cells x with x % 2 == o (see [`smooth_row`]).
fn parity_masks(w: usize) -> Vec<u32> {
    (0..=w).map(|k| if k % 2 == 0 { u32::MAX } else { 0 }).collect()
}

/// One colour of a red-black Gauss–Seidel sweep, rows in parallel. Bands of rows are
/// updated in place; the row just outside each band is copied first (only its other
/// colour is read, and that colour does not change during this half-sweep).
#[cfg_attr(not(test), allow(dead_code))] // the reference the fused sweep is tested against
pub(crate) fn half_sweep(lv: &Level, x: &mut [f32], f: &[f32], colour: usize) {
    let (w, h) = (lv.w, lv.h);
    let rows = band_rows(lv);
    if rows >= h {
        let nrows = h;
        let mut tmp = vec![0.0f32; w];
        for r in 0..nrows {
            let (up, cur, down) = row_split(x, w, r, &lv.zero, &lv.zero);
            smooth_row(lv, r, colour, up, cur, down, f, &mut tmp);
        }
        return;
    }
    let halo = halos(x, w, h, rows);
    x.par_chunks_mut(rows * w).zip(halo.par_chunks(2 * w)).enumerate().for_each(|(k, (band, hl))| {
        let mut tmp = vec![0.0f32; w];
        for r in 0..band.len() / w {
            let (up, cur, down) = row_split(band, w, r, &hl[..w], &hl[w..]);
            smooth_row(lv, k * rows + r, colour, up, cur, down, f, &mut tmp);
        }
    });
}

/// A full red-black sweep (colour `c0`, then `1 − c0`) fused into one pass over memory:
/// in each band of rows, row r gets colour c0 and then row r − 1 gets colour c1 (all
/// its c0 neighbours are final by then), so every row is read once instead of twice.
/// The c1 update of each band's first and last rows needs c0 values of the
/// neighbouring bands; it runs in a second, short parallel phase. The result is
/// exactly that of `half_sweep(c0)` followed by `half_sweep(c1)`.
pub(crate) fn sweep_pair(lv: &Level, x: &mut [f32], f: &[f32], c0: usize) {
    let (w, h) = (lv.w, lv.h);
    let c1 = 1 - c0;
    let rows = band_rows(lv);
    if rows >= h {
        // One band (small level): phase 1 and 2 in sequence on the whole grid.
        let mut tmp = vec![0.0f32; w];
        wide(
            #[inline(always)]
            || {
                fused_band(lv, x, f, 0, &lv.zero, &lv.zero, c0, &mut tmp);
                for r in [0, h - 1] {
                    if r == 0 || h > 1 {
                        let (up, cur, down) = row_split(x, w, r, &lv.zero, &lv.zero);
                        smooth_row(lv, r, c1, up, cur, down, f, &mut tmp);
                    }
                }
            },
        );
        return;
    }
    // Phase 1. The halo rows' c1 cells are not touched in this phase (each band defers
    // c1 on its first and last rows), and c0 updates read only c1 cells.
    let halo = halos(x, w, h, rows);
    x.par_chunks_mut(rows * w).zip(halo.par_chunks(2 * w)).enumerate().for_each(|(k, (band, hl))| {
        let mut tmp = vec![0.0f32; w];
        wide(
            #[inline(always)]
            || fused_band(lv, band, f, k * rows, &hl[..w], &hl[w..], c0, &mut tmp),
        );
    });
    // Phase 2: c1 on the first and last row of every band (c0 is final everywhere).
    let halo = halos(x, w, h, rows);
    x.par_chunks_mut(rows * w).zip(halo.par_chunks(2 * w)).enumerate().for_each(|(k, (band, hl))| {
        let mut tmp = vec![0.0f32; w];
        let nrows = band.len() / w;
        wide(
            #[inline(always)]
            || {
                for r in [0, nrows - 1] {
                    if r == 0 || nrows > 1 {
                        let (up, cur, down) = row_split(band, w, r, &hl[..w], &hl[w..]);
                        smooth_row(lv, k * rows + r, c1, up, cur, down, f, &mut tmp);
                    }
                }
            },
        );
    });
}

/// Phase 1 of [`sweep_pair`] on one band: c0 on every row, c1 on rows 1..n−1 lagging.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn fused_band(
    lv: &Level,
    band: &mut [f32],
    f: &[f32],
    y0: usize,
    top: &[f32],
    bottom: &[f32],
    c0: usize,
    tmp: &mut [f32],
) {
    let w = lv.w;
    let nrows = band.len() / w;
    for r in 0..nrows {
        let (up, cur, down) = row_split(band, w, r, top, bottom);
        smooth_row(lv, y0 + r, c0, up, cur, down, f, tmp);
        if r >= 2 {
            let (up, cur, down) = row_split(band, w, r - 1, top, bottom);
            smooth_row(lv, y0 + r - 1, 1 - c0, up, cur, down, f, tmp);
        }
    }
}

/// Rows per parallel band (all rows when the level is small).
fn band_rows(lv: &Level) -> usize {
    lv.h.div_ceil(bands(lv))
}

/// Copies of the row above and below every band of `rows` rows (zeros at the grid edge).
fn halos(x: &[f32], w: usize, h: usize, rows: usize) -> Vec<f32> {
    let nb = h.div_ceil(rows);
    let mut halo = vec![0.0f32; 2 * nb * w];
    for k in 0..nb {
        let y0 = k * rows;
        let y1 = ((k + 1) * rows).min(h);
        if y0 > 0 {
            halo[2 * k * w..(2 * k + 1) * w].copy_from_slice(&x[(y0 - 1) * w..y0 * w]);
        }
        if y1 < h {
            halo[(2 * k + 1) * w..(2 * k + 2) * w].copy_from_slice(&x[y1 * w..(y1 + 1) * w]);
        }
    }
    halo
}

/// (row r − 1, row r mutable, row r + 1) of a band, with `top` / `bottom` beyond it.
fn row_split<'a>(
    band: &'a mut [f32],
    w: usize,
    r: usize,
    top: &'a [f32],
    bottom: &'a [f32],
) -> (&'a [f32], &'a mut [f32], &'a [f32]) {
    let nrows = band.len() / w;
    let (before, rest) = band.split_at_mut(r * w);
    let (cur, after) = rest.split_at_mut(w);
    let up = if r == 0 { top } else { &before[(r - 1) * w..] };
    let down = if r + 1 == nrows { bottom } else { &after[..w] };
    (up, cur, down)
}

/// `out = f − A x` on level `lv` (0 on inactive cells): the unfused form
/// [`restrict_residual`] is tested against.
#[cfg(test)]
fn residual(lv: &Level, x: &[f32], f: &[f32], out: &mut [f32]) {
    for (y, o) in out.chunks_mut(lv.w).enumerate() {
        residual_row(lv, y, x, f, o);
    }
}

/// Row `y` of `o = f − A x` (0 on inactive cells).
#[inline(always)]
fn residual_row(lv: &Level, y: usize, x: &[f32], f: &[f32], o: &mut [f32]) {
    let w = lv.w;
    // r_p = f_p − (diag_p x_p − Σ w_pq x_q) (the 5-point system, peers README).
    stencil_row(lv, y, x, o);
    for (o, &f) in o.iter_mut().zip(&f[y * w..(y + 1) * w]) {
        *o = f - *o;
    }
}

/// Row `y` of `o = A x` (diag_p x_p − Σ w_pq x_q); 0 on inactive cells (diag 0,
/// weights 0; on level 0 the unit-weight sum is masked by `diag ≠ 0`, which is where
/// `inv ≠ 0`: reading `diag` alone saves a whole-level stream per residual and per CG
/// product).
#[inline(always)]
fn stencil_row(lv: &Level, y: usize, x: &[f32], o: &mut [f32]) {
    let w = lv.w;
    let base = y * w;
    let up = if y > 0 { &x[base - w..base] } else { &lv.zero[..] };
    let down = if y + 1 < lv.h { &x[base + w..base + 2 * w] } else { &lv.zero[..] };
    let cur = &x[base..base + w];
    let diag = &lv.diag[base..base + w];
    let o = &mut o[..w];
    let general = if lv.uniform { None } else { Some(row_coefs(lv, y)) };
    if general.is_none() && w > 2 {
        // Level 0 (unit weights) in one pass per cell: the sums below in the same order
        // (vertical, then horizontal; 1·x = x), so the bits are the general path's.
        let l = w - 1;
        let masked = |i: usize, s: f32| if diag[i] != 0.0 { diag[i] * cur[i] - s } else { 0.0 };
        o[0] = masked(0, (up[0] + down[0]) + cur[1]);
        o[l] = masked(l, (up[l] + down[l]) + cur[l - 1]);
        let (oi, u, d, xw, xc, xe) =
            (&mut o[1..l], &up[1..l], &down[1..l], &cur[..l - 1], &cur[1..l], &cur[2..]);
        let dg = &diag[1..l];
        for k in 0..l - 1 {
            let v = dg[k] * xc[k] - ((u[k] + d[k]) + (xw[k] + xe[k]));
            oi[k] = if dg[k] != 0.0 { v } else { 0.0 };
        }
        return;
    }
    // Σ_q w_pq x_q over the vertical neighbours, then the horizontal ones.
    match &general {
        None => {
            for i in 0..w {
                o[i] = up[i] + down[i];
            }
        }
        Some(c) => {
            for i in 0..w {
                o[i] = c.wn[i] * up[i] + c.ws[i] * down[i];
            }
        }
    }
    let we = |i: usize| general.as_ref().map_or(1.0, |c| c.we[i]);
    if w > 1 {
        let l = w - 1;
        o[0] += we(0) * cur[1];
        o[l] += we(l - 1) * cur[l - 1];
    }
    if w > 2 {
        let l = w - 1;
        let (oi, xw, xe) = (&mut o[1..l], &cur[..l - 1], &cur[2..]);
        match &general {
            None => {
                for k in 0..l - 1 {
                    oi[k] += xw[k] + xe[k];
                }
            }
            Some(c) => {
                let (ww, we) = (&c.we[..l - 1], &c.we[1..l]);
                for k in 0..l - 1 {
                    oi[k] += ww[k] * xw[k] + we[k] * xe[k];
                }
            }
        }
    }
    // o = diag x − Σ w x, masked to the unknowns (needed on level 0 only).
    for i in 0..w {
        let v = diag[i] * cur[i] - o[i];
        o[i] = if diag[i] != 0.0 { v } else { 0.0 };
    }
}

/// `out = A x`; returns xᵀ A x in f64 (for CG's pᵀAp).
fn apply(lv: &Level, x: &[f32], out: &mut [f32]) -> f64 {
    let w = lv.w;
    out.par_chunks_mut(w)
        .enumerate()
        .map(|(y, o)| {
            wide(
                #[inline(always)]
                || {
                    stencil_row(lv, y, x, o);
                    dot64(o, &x[y * w..(y + 1) * w])
                },
            )
        })
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// `fc = Pᵀ r` (restriction), zero on inactive coarse cells. Rows of r are combined
/// first (`tmp`), then each coarse cell sums its fine cells from `t.rx` in table order;
/// the interior cells (fine 2x−1 … 2x+2, weights ¼ ¾ ¾ ¼, the cell-centred bilinear
/// transpose) take an unrolled loop that adds in the same order, so the bits are the
/// table's (tested against [`restrict_reference`]).
#[cfg_attr(not(test), allow(dead_code))] // the unfused form `restrict_residual` is tested against
fn restrict(fine: &Level, coarse: &Level, t: &Transfer, r: &[f32], fc: &mut [f32]) {
    restrict_from(fine, coarse, t, Rows::Stored(r), fc);
}

/// `fc = Pᵀ (f − A x)`: the residual of level `fine` restricted without storing it.
/// Coarse rows go in bands (in parallel); each band computes the fine residual rows
/// it needs once, in order, in a ring of four rows (coarse row yc reads fine rows
/// 2yc − 1 ..= 2yc + 2), so only the first rows of a band are computed twice. Same
/// bits as [`residual`] followed by [`restrict`] (tested); saves writing and reading
/// back a whole fine-level array per V-cycle.
fn restrict_residual(fine: &Level, coarse: &Level, t: &Transfer, x: &[f32], f: &[f32], fc: &mut [f32]) {
    restrict_from(fine, coarse, t, Rows::Residual { x, f }, fc);
}

/// Where [`restrict_from`] takes the fine rows from.
#[derive(Clone, Copy)]
enum Rows<'a> {
    /// A stored fine-level array.
    Stored(&'a [f32]),
    /// The residual `f − A x`, row by row as [`residual`] computes it.
    Residual { x: &'a [f32], f: &'a [f32] },
}

/// Per-band scratch of [`restrict_from`]: the row sum `tmp` and the ring of fine rows
/// (`ring` row k holds fine row `have[k]`, k = yf mod 4).
struct RestrictScratch {
    tmp: Vec<f32>,
    ring: Vec<f32>,
    have: [usize; 4],
}

impl RestrictScratch {
    fn new(wf: usize) -> Self {
        RestrictScratch { tmp: vec![0.0; wf], ring: vec![0.0; 4 * wf], have: [usize::MAX; 4] }
    }
}

fn restrict_from(fine: &Level, coarse: &Level, t: &Transfer, src: Rows<'_>, fc: &mut [f32]) {
    let (wf, wc) = (fine.w, coarse.w);
    // Coarse cells 1..hi have the four interior fine cells 2x − 1 ..= 2x + 2.
    let hi = (wc.saturating_sub(1)).min(wf.saturating_sub(1) / 2).max(1);
    let body = |scratch: &mut RestrictScratch, yc0: usize, band: &mut [f32]| {
        wide(
            #[inline(always)]
            || {
                let RestrictScratch { tmp, ring, have } = scratch;
                *have = [usize::MAX; 4];
                for (j, o) in band.chunks_mut(wc).enumerate() {
                    let yc = yc0 + j;
                    tmp.fill(0.0);
                    for &(yf, wy) in &t.ry[yc] {
                        let row: &[f32] = match src {
                            Rows::Stored(r) => &r[yf * wf..(yf + 1) * wf],
                            Rows::Residual { x, f } => {
                                let k = yf % 4;
                                if have[k] != yf {
                                    residual_row(fine, yf, x, f, &mut ring[k * wf..(k + 1) * wf]);
                                    have[k] = yf;
                                }
                                &ring[k * wf..(k + 1) * wf]
                            }
                        };
                        for (a, &v) in tmp.iter_mut().zip(row) {
                            *a += wy * v;
                        }
                    }
                    let diag = &coarse.diag[yc * wc..(yc + 1) * wc];
                    let cell = |xc: usize| {
                        let s = t.rx[xc].iter().fold(0.0f32, |s, &(xf, wx)| s + wx * tmp[xf]);
                        if diag[xc] == 0.0 {
                            0.0
                        } else {
                            s
                        }
                    };
                    o[0] = cell(0);
                    if hi > 1 {
                        let src = &tmp[1..2 * hi + 1];
                        for ((out, q), &d) in
                            o[1..hi].iter_mut().zip(src.windows(4).step_by(2)).zip(&diag[1..hi])
                        {
                            // Pᵀ weights ¼ ¾ ¾ ¼ (interp_table), added in table order from 0.
                            let s = 0.0f32 + 0.25 * q[0] + 0.75 * q[1] + 0.75 * q[2] + 0.25 * q[3];
                            *out = if d == 0.0 { 0.0 } else { s };
                        }
                    }
                    for xc in hi..wc {
                        o[xc] = cell(xc);
                    }
                }
            },
        )
    };
    if fine.n() < PARALLEL_CELLS {
        body(&mut RestrictScratch::new(wf), 0, fc);
    } else {
        let rows = band_rows(coarse);
        fc.par_chunks_mut(rows * wc)
            .enumerate()
            .for_each_init(|| RestrictScratch::new(wf), |s, (k, band)| body(s, k * rows, band));
    }
}

/// The table-driven restriction (the reference [`restrict`] is tested against).
#[cfg(test)]
fn restrict_reference(fine: &Level, coarse: &Level, t: &Transfer, r: &[f32], fc: &mut [f32]) {
    let (wf, wc) = (fine.w, coarse.w);
    for (yc, o) in fc.chunks_mut(wc).enumerate() {
        let mut tmp = vec![0.0f32; wf];
        for &(yf, wy) in &t.ry[yc] {
            for (a, &v) in tmp.iter_mut().zip(&r[yf * wf..(yf + 1) * wf]) {
                *a += wy * v;
            }
        }
        for (xc, out) in o.iter_mut().enumerate() {
            let mut s = 0.0;
            for &(xf, wx) in &t.rx[xc] {
                s += wx * tmp[xf];
            }
            *out = if coarse.diag[yc * wc + xc] == 0.0 { 0.0 } else { s };
        }
    }
}

/// `z += P zc` (cell-centred bilinear prolongation) on active fine cells. Interior
/// fine cells 2c, 2c + 1 (c = 1 .. wc − 1) take ¾ of coarse c and ¼ of c ∓ 1 in an
/// unrolled loop with the table's expression (same bits), the ends go through `t.px`.
fn prolong_add(fine: &Level, coarse: &Level, t: &Transfer, zc: &[f32], z: &mut [f32]) {
    let (wf, wc) = (fine.w, coarse.w);
    let hi = wc.saturating_sub(1).max(1);
    let body = |tmp: &mut Vec<f32>, (yf, o): (usize, &mut [f32])| {
        wide(
            #[inline(always)]
            || {
                let iy = t.py[yf];
                let r0 = &zc[iy.c * wc..(iy.c + 1) * wc];
                let r1 = &zc[iy.cn * wc..(iy.cn + 1) * wc];
                for ((a, &u), &v) in tmp.iter_mut().zip(r0).zip(r1) {
                    *a = iy.wc * u + iy.wn * v;
                }
                // Active fine cells only (inv ≠ 0).
                let inv = &fine.inv[yf * wf..(yf + 1) * wf];
                let at = |xf: usize| {
                    let ix = t.px[xf];
                    ix.wc * tmp[ix.c] + ix.wn * tmp[ix.cn]
                };
                let ends = (0..2.min(wf)).chain((2 * hi).max(2)..wf);
                for xf in ends {
                    o[xf] += if inv[xf] != 0.0 { at(xf) } else { 0.0 };
                }
                if hi > 1 {
                    let (op, ip) = (&mut o[2..2 * hi], &inv[2..2 * hi]);
                    for (((pair, iv), q), _) in
                        op.chunks_exact_mut(2).zip(ip.chunks_exact(2)).zip(tmp.windows(3)).zip(1..hi)
                    {
                        // Fine 2c: ¾ coarse c + ¼ coarse c − 1; fine 2c + 1: ¾ c + ¼ c + 1 (interp_table).
                        let (a, b) = (0.75 * q[1] + 0.25 * q[0], 0.75 * q[1] + 0.25 * q[2]);
                        pair[0] += if iv[0] != 0.0 { a } else { 0.0 };
                        pair[1] += if iv[1] != 0.0 { b } else { 0.0 };
                    }
                }
            },
        )
    };
    if fine.n() < PARALLEL_CELLS {
        let mut tmp = vec![0.0f32; wc];
        z.chunks_mut(wf).enumerate().for_each(|row| body(&mut tmp, row));
    } else {
        z.par_chunks_mut(wf).enumerate().for_each_init(|| vec![0.0f32; wc], body);
    }
}

/// The table-driven prolongation (the reference [`prolong_add`] is tested against).
#[cfg(test)]
fn prolong_add_reference(fine: &Level, coarse: &Level, t: &Transfer, zc: &[f32], z: &mut [f32]) {
    let (wf, wc) = (fine.w, coarse.w);
    for (yf, o) in z.chunks_mut(wf).enumerate() {
        let iy = t.py[yf];
        let tmp: Vec<f32> = (0..wc).map(|x| iy.wc * zc[iy.c * wc + x] + iy.wn * zc[iy.cn * wc + x]).collect();
        for (xf, out) in o.iter_mut().enumerate() {
            let ix = t.px[xf];
            let v = ix.wc * tmp[ix.c] + ix.wn * tmp[ix.cn];
            *out += if fine.inv[yf * wf + xf] != 0.0 { v } else { 0.0 };
        }
    }
}

/// Work arrays of one channel's solve. Every one is written before it is read (the
/// V-cycle clears z and restricts into f; CG sets p from z and q by `apply`; [`pcg`]
/// writes r by `residual64` and clears e), so a reused `Work` needs no clearing.
pub(crate) struct Work {
    /// Per level ≥ 1: right-hand side, correction.
    f: Vec<Vec<f32>>,
    z: Vec<Vec<f32>>,
    /// CG vectors z, p, q on level 0.
    cz: Vec<f32>,
    cp: Vec<f32>,
    cq: Vec<f32>,
    /// [`pcg`]'s true residual and correction on level 0.
    r: Vec<f32>,
    e: Vec<f32>,
}

impl Work {
    pub(crate) fn new(h: &Hierarchy) -> Self {
        let sizes: Vec<usize> = h.levels.iter().map(Level::n).collect();
        Work {
            // Level 0 uses the caller's vectors.
            f: sizes.iter().enumerate().map(|(l, &n)| vec![0.0; if l == 0 { 0 } else { n }]).collect(),
            z: sizes.iter().enumerate().map(|(l, &n)| vec![0.0; if l == 0 { 0 } else { n }]).collect(),
            cz: vec![0.0; sizes[0]],
            cp: vec![0.0; sizes[0]],
            cq: vec![0.0; sizes[0]],
            r: vec![0.0; sizes[0]],
            e: vec![0.0; sizes[0]],
        }
    }

    /// A finished solve's arrays from `h`'s pool, or new ones.
    fn take(h: &Hierarchy) -> Self {
        let reused = h.pool.lock().ok().and_then(|mut p| p.pop());
        reused.unwrap_or_else(|| Work::new(h))
    }

    /// Gives the arrays back to `h`'s pool.
    fn give(self, h: &Hierarchy) {
        if let Ok(mut p) = h.pool.lock() {
            p.push(self);
        }
    }
}

fn coarse_solve(h: &Hierarchy, f: &[f32], z: &mut [f32]) {
    let c = &h.coarsest;
    let m = c.idx.len();
    let mut y: Vec<f64> = c.idx.iter().map(|&p| f64::from(f[p])).collect();
    for i in 0..m {
        let mut s = y[i];
        for k in 0..i {
            s -= c.l[i * m + k] * y[k];
        }
        y[i] = s / c.l[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = y[i];
        for k in i + 1..m {
            s -= c.l[k * m + i] * y[k];
        }
        y[i] = s / c.l[i * m + i];
    }
    z.fill(0.0);
    for (k, &p) in c.idx.iter().enumerate() {
        z[p] = y[k] as f32;
    }
}

/// Symmetric V-cycle approximating `z = A_l⁻¹ f` from z = 0: red→black pre-smoothing,
/// coarse-grid correction with R = Pᵀ, black→red post-smoothing.
fn vcycle(h: &Hierarchy, l: usize, f: &[f32], z: &mut [f32], work: &mut Work) {
    if l + 1 == h.levels.len() {
        coarse_solve(h, f, z);
        return;
    }
    let lv = &h.levels[l];
    z.fill(0.0);
    for _ in 0..sweeps(l) {
        sweep_pair(lv, z, f, 0);
    }
    let mut fc = std::mem::take(&mut work.f[l + 1]);
    let mut zc = std::mem::take(&mut work.z[l + 1]);
    restrict_residual(lv, &h.levels[l + 1], &h.transfers[l], z, f, &mut fc);
    vcycle(h, l + 1, &fc, &mut zc, work);
    prolong_add(lv, &h.levels[l + 1], &h.transfers[l], &zc, z);
    work.f[l + 1] = fc;
    work.z[l + 1] = zc;
    for _ in 0..sweeps(l) {
        sweep_pair(lv, z, f, 1);
    }
}

/// `Σ a_i b_i` in f64 with four partial sums (i mod 4), added as (s0 + s1) + (s2 + s3):
/// one running sum is bound by the latency of the f64 add, four vectorise.
#[inline(always)]
fn dot64(a: &[f32], b: &[f32]) -> f64 {
    let mut s = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 =
        ca.remainder().iter().zip(cb.remainder()).map(|(&x, &y)| f64::from(x) * f64::from(y)).sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            s[k] += f64::from(x[k]) * f64::from(y[k]);
        }
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.par_chunks(4096)
        .zip(b.par_chunks(4096))
        .map(|(a, b)| {
            wide(
                #[inline(always)]
                || dot64(a, b),
            )
        })
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// Level 0 only. `out = f − A x` accumulated in f64 per cell (then stored f32); returns ‖out‖² in
/// f64. Used for the convergence test of the outer loop: in f32 the cancellation in
/// `f − A x` (|A x| ≈ 2, |f| ≈ 0.05 on image data) would be of the order of the
/// residual we want to detect.
///
/// Also returns `floor²`, the expected ‖A δ‖² when every x_p carries its f32 rounding
/// error δ_p (variance ≈ (ε |x_p|)²/12, ε = 2⁻²³): E‖Aδ‖² = Σ_p σ_p² ‖A e_p‖², with
/// ‖A e_p‖² = diag_p² + Σ_q w_pq². No f32 x has a residual much below that floor.
pub(crate) fn residual64(lv: &Level, x: &[f32], f: &[f32], out: &mut [f32]) -> (f64, f64) {
    let w = lv.w;
    let parts: Vec<(f64, f64)> = out
        .par_chunks_mut(w)
        .enumerate()
        .map_init(
            || (vec![0.0f64; w], vec![0.0f64; w]),
            |(ss, fl), (y, o)| {
                wide(
                    #[inline(always)]
                    || residual64_row(lv, y, x, f, o, ss, fl),
                )
            },
        )
        .collect();
    parts.iter().fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
}

/// Row `y` of [`residual64`]: stores `o`, returns the row's (Σ r², Σ floor²). Branch-free
/// so that it vectorises: a missing neighbour (grid edge) is a zero weight times a zero
/// value, which adds exactly 0 to the f64 sums, so `o` is what the per-neighbour tests
/// gave. The per-cell squares go through `ss` and `fl` and are summed in four partial
/// sums ([`sum64`]).
#[inline(always)]
fn residual64_row(
    lv: &Level,
    y: usize,
    x: &[f32],
    f: &[f32],
    o: &mut [f32],
    ss: &mut [f64],
    fl: &mut [f64],
) -> (f64, f64) {
    let (w, h) = (lv.w, lv.h);
    let base = y * w;
    let zero = &lv.zero[..];
    let (wn, xu) = if y > 0 { (&lv.ws[base - w..base], &x[base - w..base]) } else { (zero, zero) };
    let (wsr, xd) =
        if y + 1 < h { (&lv.ws[base..base + w], &x[base + w..base + 2 * w]) } else { (zero, zero) };
    let (we, xc, fr) = (&lv.we[base..base + w], &x[base..base + w], &f[base..base + w]);
    let (dg, kd) = (&lv.diag[base..base + w], &lv.kdiag[base..base + w]);
    let (lam, eps) = (lv.lambda, f64::from(f32::EPSILON));
    // r_p = f_p − (diag_p x_p − Σ w_pq x_q) (the 5-point system, peers README), with the
    // exact diagonal λ + n_p (see `Level::kdiag`); floor as in the fn doc of residual64.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn cell(
        lam: f64,
        eps: f64,
        k: f32,
        fp: f32,
        xp: f32,
        nb: [(f32, f32); 4],
        active: bool,
    ) -> (f32, f64, f64) {
        let d = lam + f64::from(k);
        let mut col2 = d * d;
        let mut s = f64::from(fp) - d * f64::from(xp);
        for (c, v) in nb {
            let c = f64::from(c);
            s += c * f64::from(v);
            col2 += c * c;
        }
        let u = eps * f64::from(xp).abs();
        if active {
            (s as f32, s * s, col2 * u * u * (1.0 / 12.0))
        } else {
            (0.0, 0.0, 0.0)
        }
    }
    let at = |i: usize, west: (f32, f32), east: (f32, f32)| {
        cell(lam, eps, kd[i], fr[i], xc[i], [(wn[i], xu[i]), (wsr[i], xd[i]), west, east], dg[i] != 0.0)
    };
    let mut put = |i: usize, v: (f32, f64, f64)| {
        (o[i], ss[i], fl[i]) = v;
    };
    if w == 1 {
        put(0, at(0, (0.0, 0.0), (0.0, 0.0)));
    } else {
        let l = w - 1;
        put(0, at(0, (0.0, 0.0), (we[0], xc[1])));
        put(l, at(l, (we[l - 1], xc[l - 1]), (0.0, 0.0)));
        // Interior cells 1..l: west (we[i − 1], x[i − 1]), east (we[i], x[i + 1]).
        let m = l - 1;
        let (oi, si, fi) = (&mut o[1..l], &mut ss[1..l], &mut fl[1..l]);
        let (kk, ff, xx, ddg) = (&kd[1..l], &fr[1..l], &xc[1..l], &dg[1..l]);
        let (nn, xn, sw, xs) = (&wn[1..l], &xu[1..l], &wsr[1..l], &xd[1..l]);
        let (cw, xw, ce, xe) = (&we[..m], &xc[..m], &we[1..l], &xc[2..]);
        for k in 0..m {
            let nb = [(nn[k], xn[k]), (sw[k], xs[k]), (cw[k], xw[k]), (ce[k], xe[k])];
            (oi[k], si[k], fi[k]) = cell(lam, eps, kk[k], ff[k], xx[k], nb, ddg[k] != 0.0);
        }
    }
    (sum64(ss), sum64(fl))
}

/// `Σ a_i` in f64 with four partial sums (as [`dot64`]).
#[inline(always)]
fn sum64(a: &[f64]) -> f64 {
    let mut s = [0.0f64; 4];
    let c = a.chunks_exact(4);
    let tail: f64 = c.remainder().iter().sum();
    for v in c {
        for k in 0..4 {
            s[k] += v[k];
        }
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// Multigrid-preconditioned conjugate gradients on `A e = r` from e = 0, until
/// ‖r − A e‖ ≤ `target` (recurrence residual) or `max_iter` iterations; returns the
/// iterations used.
fn pcg_inner(
    h: &Hierarchy,
    r: &mut [f32],
    e: &mut [f32],
    target: f64,
    max_iter: usize,
    work: &mut Work,
) -> usize {
    let lv = &h.levels[0];
    // z is cleared by the V-cycle, p set from z and q by `apply` before either is read.
    let (mut z, mut p, mut q) =
        (std::mem::take(&mut work.cz), std::mem::take(&mut work.cp), std::mem::take(&mut work.cq));
    let mut rho_old = 0.0f64;
    let mut it = 0;
    while it < max_iter {
        it += 1;
        vcycle(h, 0, r, &mut z, work);
        let rho = dot(r, &z);
        if it == 1 {
            p.copy_from_slice(&z);
        } else {
            // CG direction update p = z + β p, β = ρ_k / ρ_{k−1} (Hestenes–Stiefel).
            let beta = (rho / rho_old) as f32;
            p.par_chunks_mut(4096).zip(z.par_chunks(4096)).for_each(|(p, z)| {
                wide(
                    #[inline(always)]
                    || {
                        for (p, &z) in p.iter_mut().zip(z) {
                            *p = z + beta * *p;
                        }
                    },
                )
            });
        }
        rho_old = rho;
        let pq = apply(lv, &p, &mut q);
        if pq.is_nan() || pq <= 0.0 {
            break;
        }
        // Step α = ρ / pᵀAp; e += α p, r −= α A p.
        let alpha = (rho / pq) as f32;
        let rr: f64 = e
            .par_chunks_mut(4096)
            .zip(r.par_chunks_mut(4096))
            .zip(p.par_chunks(4096).zip(q.par_chunks(4096)))
            .map(|((e, r), (p, q))| {
                wide(
                    #[inline(always)]
                    || {
                        for i in 0..e.len() {
                            e[i] += alpha * p[i];
                            r[i] -= alpha * q[i];
                        }
                        dot64(r, r)
                    },
                )
            })
            .collect::<Vec<f64>>()
            .iter()
            .sum();
        if rr.sqrt() <= target {
            break;
        }
    }
    (work.cz, work.cp, work.cq) = (z, p, q);
    it
}

/// Solves `A x = f` on level 0 from the start in `x` (0 on inactive cells) by
/// multigrid-preconditioned CG with iterative refinement: the true residual is
/// recomputed in f64, CG solves for the correction from 0, and x += e, until
/// ‖f − A x‖ ≤ max(tol ‖f‖, FLOOR_FACTOR · f32 rounding floor of x) (see
/// [`residual64`]), the true residual stops improving, or `max_iter` V-cycles. The
/// refinement makes the answer independent of the start (a start far from the
/// solution would otherwise leave f32 rounding of its own size in x).
/// Returns (V-cycles used, final true ‖f − A x‖ / ‖f‖).
pub(crate) fn pcg(h: &Hierarchy, f: &[f32], x: &mut [f32], tol: f64, max_iter: usize) -> (usize, f64) {
    let lv = &h.levels[0];
    let n = lv.n();
    let fnorm = dot(f, f).sqrt();
    if fnorm == 0.0 {
        x.fill(0.0);
        return (0, 0.0);
    }
    let mut work = Work::take(h);
    let (mut r, mut e) = (std::mem::take(&mut work.r), std::mem::take(&mut work.e));
    debug_assert!(r.len() == n && e.len() == n);
    let mut total = 0;
    let mut prev = f64::INFINITY;
    loop {
        let (rr, floor2) = residual64(lv, x, f, &mut r);
        let (res, floor) = (rr.sqrt(), floor2.sqrt());
        let target = (tol * fnorm).max(FLOOR_FACTOR * floor);
        if res <= target || total >= max_iter || res > 0.5 * prev {
            (work.r, work.e) = (r, e);
            work.give(h);
            return (total, res / fnorm);
        }
        prev = res;
        e.fill(0.0);
        total += pcg_inner(h, &mut r, &mut e, target, max_iter - total, &mut work);
        x.par_chunks_mut(4096).zip(e.par_chunks(4096)).for_each(|(x, e)| {
            for (x, &e) in x.iter_mut().zip(e) {
                *x += e;
            }
        });
    }
}

/// How far above the f32 rounding floor of x the multigrid stops (see [`pcg`]).
/// Measured at 1024² (iterations Dirichlet / whole image; Dirichlet error vs spsolve
/// rms / max): 1.0 → 8–9 / 4–5, 4.6e-7 / 1.8e-6; 1.5 → 8 / 4, 8.1e-7 / 2.9e-6;
/// 2.0 → 7 / 4, 2.6e-6 / 1.3e-5 (worse than pyamg). Accuracy first: 1.0.
const FLOOR_FACTOR: f64 = 1.0;

/// `iterations` red-black Gauss–Seidel sweeps on level 0 (the paper's solver).
/// Returns the final ‖f − A x‖ / ‖f‖ (0 when f = 0 and x solves it).
pub(crate) fn gauss_seidel(h: &Level, f: &[f32], x: &mut [f32], iterations: usize) -> f64 {
    for _ in 0..iterations {
        sweep_pair(h, x, f, 0);
    }
    let mut r = vec![0.0f32; h.n()];
    let (rr, _) = residual64(h, x, f, &mut r);
    let fnorm = dot(f, f).sqrt();
    if fnorm > 0.0 {
        rr.sqrt() / fnorm
    } else if rr == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transfers_match_the_tables_bit_for_bit() {
        // Odd and even sides, thin grids, levels above and below PARALLEL_CELLS.
        for (w, h) in
            [(203usize, 151usize), (301, 259), (300, 3), (3, 300), (129, 130), (64, 64), (65, 33), (260, 1)]
        {
            let active: Vec<bool> = (0..w * h).map(|p| p * 7919 % 13 != 0).collect();
            let count: Vec<u8> = (0..w * h)
                .map(|p| {
                    let (x, y) = (p % w, p / w);
                    u8::from(x > 0) + u8::from(x + 1 < w) + u8::from(y > 0) + u8::from(y + 1 < h)
                })
                .collect();
            let (fine, leak) = fine_level(w, h, &active, &count, 0.05);
            let hier = Hierarchy::new(fine, leak, 0.05);
            assert!(!hier.transfers.is_empty(), "{w}x{h}: no coarse level");
            for (l, t) in hier.transfers.iter().enumerate() {
                let (f, c) = (&hier.levels[l], &hier.levels[l + 1]);
                let val = |i: usize, k: usize| ((i * k % 101) as f32 - 50.0) * 0.013;
                let r: Vec<f32> = (0..f.n()).map(|i| val(i, 37)).collect();
                let (mut a, mut b) = (vec![1.0f32; c.n()], vec![2.0f32; c.n()]);
                restrict(f, c, t, &r, &mut a);
                restrict_reference(f, c, t, &r, &mut b);
                assert!(
                    a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "restrict {w}x{h} level {l}"
                );
                // The fused residual + restriction against the two steps.
                let xf: Vec<f32> =
                    (0..f.n()).map(|i| if f.inv[i] != 0.0 { val(i, 29) } else { 0.0 }).collect();
                let mut res = vec![0.0f32; f.n()];
                residual(f, &xf, &r, &mut res);
                restrict_reference(f, c, t, &res, &mut b);
                a.fill(3.0);
                restrict_residual(f, c, t, &xf, &r, &mut a);
                assert!(
                    a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "restrict_residual {w}x{h} level {l}"
                );
                let zc: Vec<f32> = (0..c.n()).map(|i| val(i, 53)).collect();
                let z0: Vec<f32> = (0..f.n()).map(|i| val(i, 11)).collect();
                let (mut a, mut b) = (z0.clone(), z0);
                prolong_add(f, c, t, &zc, &mut a);
                prolong_add_reference(f, c, t, &zc, &mut b);
                assert!(
                    a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "prolong {w}x{h} level {l}"
                );
            }
        }
    }
}
