//! Geometric multigrid on the masked domain: the level hierarchy, the red-black
//! Gauss–Seidel smoother (rows in parallel), grid transfers, the V-cycle and the
//! multigrid-preconditioned conjugate gradient driver. See the module header of
//! [`super`] for the method and the measurements.

// Index loops over neighbouring cells read more clearly than iterator chains here.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

/// Coarsening stops once a level has at most this many cells; that level is solved
/// exactly by a dense Cholesky factorisation.
const COARSEST_CELLS: usize = 256;
/// Levels smaller than this many cells are processed on one thread.
const PARALLEL_CELLS: usize = 1 << 14;
/// Pre- and post-smoothing red-black sweeps per level of a V-cycle.
const PRE_SWEEPS: usize = 2;
const POST_SWEEPS: usize = 2;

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
}

impl Level {
    fn n(&self) -> usize {
        self.w * self.h
    }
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
    let inv = diag.iter().map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 }).collect();
    (Level { w, h, diag, inv, we, ws, zero: vec![0.0; w] }, leak)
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
    let inv = diag.iter().map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 }).collect();
    (Level { w, h, diag, inv, we, ws, zero: vec![0.0; w] }, mass, leak)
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
        Hierarchy { levels, transfers, coarsest }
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
#[inline]
#[allow(clippy::too_many_arguments)]
fn smooth_row(lv: &Level, y: usize, colour: usize, up: &[f32], cur: &mut [f32], down: &[f32], f: &[f32]) {
    let w = lv.w;
    let base = y * w;
    let inv = &lv.inv[base..base + w];
    let we = &lv.we[base..base + w];
    let ws = &lv.ws[base..base + w];
    let wn = if y > 0 { &lv.ws[base - w..base] } else { &lv.zero[..] };
    let f = &f[base..base + w];
    let mut i = (colour + y) % 2;
    while i < w {
        let d = inv[i];
        if d != 0.0 {
            // Gauss–Seidel update x_p = (f_p + Σ w_pq x_q) / diag_p (paper Eq. 2 solved
            // "by Gauss–Seidel", here on the 5-point system of the peers README).
            let mut s = f[i] + wn[i] * up[i] + ws[i] * down[i];
            if i > 0 {
                s += we[i - 1] * cur[i - 1];
            }
            if i + 1 < w {
                s += we[i] * cur[i + 1];
            }
            cur[i] = s * d;
        }
        i += 2;
    }
}

/// One colour of a red-black Gauss–Seidel sweep, rows in parallel. Bands of rows are
/// updated in place; the row just outside each band is copied first (only its other
/// colour is read, and that colour does not change during this half-sweep).
pub(crate) fn half_sweep(lv: &Level, x: &mut [f32], f: &[f32], colour: usize) {
    let (w, h) = (lv.w, lv.h);
    let nb = bands(lv);
    let rows = h.div_ceil(nb);
    let nb = h.div_ceil(rows);
    if nb == 1 {
        sweep_band(lv, x, f, colour, 0, &lv.zero, &lv.zero);
        return;
    }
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
    x.par_chunks_mut(rows * w).zip(halo.par_chunks(2 * w)).enumerate().for_each(|(k, (band, hl))| {
        sweep_band(lv, band, f, colour, k * rows, &hl[..w], &hl[w..]);
    });
}

fn sweep_band(
    lv: &Level,
    band: &mut [f32],
    f: &[f32],
    colour: usize,
    y0: usize,
    top: &[f32],
    bottom: &[f32],
) {
    let w = lv.w;
    let nrows = band.len() / w;
    for r in 0..nrows {
        let (before, rest) = band.split_at_mut(r * w);
        let (cur, after) = rest.split_at_mut(w);
        let up = if r == 0 { top } else { &before[(r - 1) * w..] };
        let down = if r + 1 == nrows { bottom } else { &after[..w] };
        smooth_row(lv, y0 + r, colour, up, cur, down, f);
    }
}

/// `out = f − A x` on level `lv` (0 on inactive cells); returns ‖out‖² in f64.
pub(crate) fn residual(lv: &Level, x: &[f32], f: &[f32], out: &mut [f32]) -> f64 {
    let w = lv.w;
    let body = |(y, o): (usize, &mut [f32])| -> f64 {
        let base = y * w;
        let up = if y > 0 { &x[base - w..base] } else { &lv.zero[..] };
        let down = if y + 1 < lv.h { &x[base + w..base + 2 * w] } else { &lv.zero[..] };
        let wn = if y > 0 { &lv.ws[base - w..base] } else { &lv.zero[..] };
        let cur = &x[base..base + w];
        let mut acc = 0.0f64;
        for i in 0..w {
            let p = base + i;
            let d = lv.diag[p];
            if d == 0.0 {
                o[i] = 0.0;
                continue;
            }
            // r_p = f_p − (diag_p x_p − Σ w_pq x_q) (the 5-point system, peers README).
            let mut s = f[p] - d * cur[i] + wn[i] * up[i] + lv.ws[p] * down[i];
            if i > 0 {
                s += lv.we[p - 1] * cur[i - 1];
            }
            if i + 1 < w {
                s += lv.we[p] * cur[i + 1];
            }
            o[i] = s;
            acc += f64::from(s) * f64::from(s);
        }
        acc
    };
    // Row sums collected in order and added sequentially: deterministic (the same
    // bits on every run and thread count).
    let parts: Vec<f64> = if lv.n() < PARALLEL_CELLS {
        out.chunks_mut(w).enumerate().map(body).collect()
    } else {
        out.par_chunks_mut(w).enumerate().map(body).collect()
    };
    parts.iter().sum()
}

/// `out = A x`; returns xᵀ A x in f64 (for CG's pᵀAp).
fn apply(lv: &Level, x: &[f32], out: &mut [f32]) -> f64 {
    let w = lv.w;
    out.par_chunks_mut(w)
        .enumerate()
        .map(|(y, o)| {
            let base = y * w;
            let up = if y > 0 { &x[base - w..base] } else { &lv.zero[..] };
            let down = if y + 1 < lv.h { &x[base + w..base + 2 * w] } else { &lv.zero[..] };
            let wn = if y > 0 { &lv.ws[base - w..base] } else { &lv.zero[..] };
            let cur = &x[base..base + w];
            let mut acc = 0.0f64;
            for i in 0..w {
                let p = base + i;
                let d = lv.diag[p];
                if d == 0.0 {
                    o[i] = 0.0;
                    continue;
                }
                let mut s = d * cur[i] - wn[i] * up[i] - lv.ws[p] * down[i];
                if i > 0 {
                    s -= lv.we[p - 1] * cur[i - 1];
                }
                if i + 1 < w {
                    s -= lv.we[p] * cur[i + 1];
                }
                o[i] = s;
                acc += f64::from(s) * f64::from(cur[i]);
            }
            acc
        })
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// `fc = Pᵀ r` (restriction), zero on inactive coarse cells.
fn restrict(fine: &Level, coarse: &Level, t: &Transfer, r: &[f32], fc: &mut [f32]) {
    let (wf, wc) = (fine.w, coarse.w);
    let body = |(yc, o): (usize, &mut [f32])| {
        let mut tmp = vec![0.0f32; wf];
        for &(yf, wy) in &t.ry[yc] {
            let row = &r[yf * wf..(yf + 1) * wf];
            for (a, &v) in tmp.iter_mut().zip(row) {
                *a += wy * v;
            }
        }
        for (xc, out) in o.iter_mut().enumerate() {
            if coarse.diag[yc * wc + xc] == 0.0 {
                *out = 0.0;
                continue;
            }
            let mut s = 0.0;
            for &(xf, wx) in &t.rx[xc] {
                s += wx * tmp[xf];
            }
            *out = s;
        }
    };
    if fine.n() < PARALLEL_CELLS {
        fc.chunks_mut(wc).enumerate().for_each(body);
    } else {
        fc.par_chunks_mut(wc).enumerate().for_each(body);
    }
}

/// `z += P zc` (cell-centred bilinear prolongation) on active fine cells.
fn prolong_add(fine: &Level, coarse: &Level, t: &Transfer, zc: &[f32], z: &mut [f32]) {
    let (wf, wc) = (fine.w, coarse.w);
    let body = |(yf, o): (usize, &mut [f32])| {
        let iy = t.py[yf];
        let r0 = &zc[iy.c * wc..(iy.c + 1) * wc];
        let r1 = &zc[iy.cn * wc..(iy.cn + 1) * wc];
        let tmp: Vec<f32> = r0.iter().zip(r1).map(|(&a, &b)| iy.wc * a + iy.wn * b).collect();
        let inv = &fine.inv[yf * wf..(yf + 1) * wf];
        for (xf, out) in o.iter_mut().enumerate() {
            if inv[xf] != 0.0 {
                let ix = t.px[xf];
                *out += ix.wc * tmp[ix.c] + ix.wn * tmp[ix.cn];
            }
        }
    };
    if fine.n() < PARALLEL_CELLS {
        z.chunks_mut(wf).enumerate().for_each(body);
    } else {
        z.par_chunks_mut(wf).enumerate().for_each(body);
    }
}

/// Work arrays of one channel's solve.
pub(crate) struct Work {
    /// Per level ≥ 1: right-hand side, correction, residual.
    f: Vec<Vec<f32>>,
    z: Vec<Vec<f32>>,
    t: Vec<Vec<f32>>,
    /// Level-0 residual scratch of the V-cycle.
    t0: Vec<f32>,
}

impl Work {
    pub(crate) fn new(h: &Hierarchy) -> Self {
        let sizes: Vec<usize> = h.levels.iter().map(Level::n).collect();
        Work {
            f: sizes.iter().map(|&n| vec![0.0; n]).collect(),
            z: sizes.iter().map(|&n| vec![0.0; n]).collect(),
            t: sizes.iter().map(|&n| vec![0.0; n]).collect(),
            t0: vec![0.0; sizes[0]],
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
    for _ in 0..PRE_SWEEPS {
        half_sweep(lv, z, f, 0);
        half_sweep(lv, z, f, 1);
    }
    let mut t = if l == 0 { std::mem::take(&mut work.t0) } else { std::mem::take(&mut work.t[l]) };
    residual(lv, z, f, &mut t);
    let mut fc = std::mem::take(&mut work.f[l + 1]);
    let mut zc = std::mem::take(&mut work.z[l + 1]);
    restrict(lv, &h.levels[l + 1], &h.transfers[l], &t, &mut fc);
    vcycle(h, l + 1, &fc, &mut zc, work);
    prolong_add(lv, &h.levels[l + 1], &h.transfers[l], &zc, z);
    work.f[l + 1] = fc;
    work.z[l + 1] = zc;
    if l == 0 {
        work.t0 = t;
    } else {
        work.t[l] = t;
    }
    for _ in 0..POST_SWEEPS {
        half_sweep(lv, z, f, 1);
        half_sweep(lv, z, f, 0);
    }
}

fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.par_chunks(4096)
        .zip(b.par_chunks(4096))
        .map(|(a, b)| a.iter().zip(b).map(|(&x, &y)| f64::from(x) * f64::from(y)).sum::<f64>())
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// `out = f − A x` accumulated in f64 per cell (then stored f32); returns ‖out‖² in
/// f64. Used for the convergence test of the outer loop: in f32 the cancellation in
/// `f − A x` (|A x| ≈ 2, |f| ≈ 0.05 on image data) would be of the order of the
/// residual we want to detect.
fn residual64(lv: &Level, x: &[f32], f: &[f32], out: &mut [f32]) -> f64 {
    let w = lv.w;
    let parts: Vec<f64> = out
        .par_chunks_mut(w)
        .enumerate()
        .map(|(y, o)| {
            let base = y * w;
            let mut acc = 0.0f64;
            for i in 0..w {
                let p = base + i;
                let d = lv.diag[p];
                if d == 0.0 {
                    o[i] = 0.0;
                    continue;
                }
                let xv = |q: usize| f64::from(x[q]);
                // r_p = f_p − (diag_p x_p − Σ w_pq x_q) (the 5-point system, peers README).
                let mut s = f64::from(f[p]) - f64::from(d) * xv(p);
                if y > 0 {
                    s += f64::from(lv.ws[p - w]) * xv(p - w);
                }
                if y + 1 < lv.h {
                    s += f64::from(lv.ws[p]) * xv(p + w);
                }
                if i > 0 {
                    s += f64::from(lv.we[p - 1]) * xv(p - 1);
                }
                if i + 1 < w {
                    s += f64::from(lv.we[p]) * xv(p + 1);
                }
                o[i] = s as f32;
                acc += s * s;
            }
            acc
        })
        .collect();
    parts.iter().sum()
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
    let n = lv.n();
    let mut z = vec![0.0f32; n];
    let mut p = vec![0.0f32; n];
    let mut q = vec![0.0f32; n];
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
            p.par_iter_mut().zip(z.par_iter()).for_each(|(p, &z)| *p = z + beta * *p);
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
                let mut acc = 0.0f64;
                for i in 0..e.len() {
                    e[i] += alpha * p[i];
                    r[i] -= alpha * q[i];
                    acc += f64::from(r[i]) * f64::from(r[i]);
                }
                acc
            })
            .collect::<Vec<f64>>()
            .iter()
            .sum();
        if rr.sqrt() <= target {
            break;
        }
    }
    it
}

/// Solves `A x = f` on level 0 from the start in `x` (0 on inactive cells) by
/// multigrid-preconditioned CG with iterative refinement: the true residual is
/// recomputed in f64, CG solves for the correction from 0, and x += e, until
/// ‖f − A x‖ ≤ tol ‖f‖, the true residual stops improving (the f32 rounding floor of
/// x), or `max_iter` V-cycles. Returns the V-cycles used. The refinement makes the
/// answer independent of the start (a start far from the solution would otherwise
/// leave f32 rounding of its own size in x).
pub(crate) fn pcg(h: &Hierarchy, f: &[f32], x: &mut [f32], tol: f64, max_iter: usize) -> usize {
    let lv = &h.levels[0];
    let n = lv.n();
    let mut work = Work::new(h);
    let fnorm = dot(f, f).sqrt();
    if fnorm == 0.0 {
        x.fill(0.0);
        return 0;
    }
    let target = tol * fnorm;
    let mut r = vec![0.0f32; n];
    let mut e = vec![0.0f32; n];
    let mut total = 0;
    let mut prev = f64::INFINITY;
    loop {
        let res = residual64(lv, x, f, &mut r).sqrt();
        if res <= target || total >= max_iter || res > 0.5 * prev {
            break;
        }
        prev = res;
        e.fill(0.0);
        total += pcg_inner(h, &mut r, &mut e, target, max_iter - total, &mut work);
        x.par_iter_mut().zip(e.par_iter()).for_each(|(x, &e)| *x += e);
    }
    total
}

/// `iterations` red-black Gauss–Seidel sweeps on level 0 (the paper's solver).
pub(crate) fn gauss_seidel(h: &Level, f: &[f32], x: &mut [f32], iterations: usize) {
    for _ in 0..iterations {
        half_sweep(h, x, f, 0);
        half_sweep(h, x, f, 1);
    }
}
