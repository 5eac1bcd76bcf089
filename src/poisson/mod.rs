//! Appearance correction (paper Eq. 2, "appearance correction") as a screened Poisson problem
//! (DESIGN.md "Mapping and appearance").
//!
//! Minimise `λ‖x − b‖² + ‖∇x − ∇g‖²` over the pixels where `mask > 0.5` (the
//! unknowns), with `x = b` (Dirichlet) at the other pixels. Discretisation as in the
//! peers README ("Discretisation"): 5-point Laplacian, `n_p` = number of in-image
//! 4-neighbours (Neumann at the image border); for a masked pixel p
//!
//! `(λ + n_p) x_p − Σ_{q~p, q masked} x_q = λ b_p + n_p g_p − Σ_{q~p} g_q + Σ_{q~p, q unmasked} b_q`.
//!
//! With the mask covering the image this is `(λ + L) x = λ b + L g` (the peers'
//! `screened`); with λ = 0 it is the peers' Dirichlet Poisson problem.
//!
//! The paper leaves Eq. 2 to "an iterative Gauss–Seidel solver" started from the Eq. 1
//! image, so its answer depends on the iteration count; DESIGN.md asks for the screened
//! problem solved to a tolerance instead, with the paper's sweeps kept as an option.
//!
//! # Method
//!
//! **Whole image** (every pixel masked, λ > 0, [`Solver::Multigrid`] asked for): the
//! system is `(λ + L) x = λ b + L g` on the rectangle with Neumann border. A DCT-II
//! along the rows diagonalises the horizontal part of L, which leaves one tridiagonal
//! system per frequency along the columns (Hockney 1965), solved exactly by elimination
//! (`dct` module: Makhoul's FFT form on `rustfft`, two rows per complex FFT; three
//! passes: row DCTs, per column block the eliminations, inverse rows plus g). The
//! three channels of [`solve_screened_rgb`] go through one batched solve on the
//! interleaved pixels (no channel copies; shared pivots and FFT batches).
//! [`solve_screened`] and [`solve_screened_rgb`] take this route by themselves; the
//! answer is the one multigrid converges to (tested against multigrid, an independent
//! f64 CG, a 2-D DCT reference and a known discrete solution). The forward row DCT runs
//! in f32, the elimination and the inverse in f64, so the result differs from the
//! peers' exact f64 solve only by its final rounding to f32 (measured at 1024²: max
//! 6.0e-8, rms 1.8e-9; relative residual 1.22e-6, the f32 rounding floor of any f32
//! answer, see Precision). All-f32 transforms were measured and rejected: max 1.8e-7,
//! residual 1.9e-6 (`dct::Plan`).
//!
//! **Masked** — [`Solver::Multigrid`]: conjugate gradients preconditioned by one geometric-multigrid
//! V-cycle per iteration, on the mask's bounding box grown by one pixel (work scales
//! with the box, not the image). All fields are f32; every norm and dot product is
//! accumulated in f64.
//!
//! - **Levels.** Level 0 is the system above. A coarse cell is an unknown when any of
//!   its 2×2 children is (mask OR). Coarse operators are built from the fine one, not
//!   assembled from the mask alone: mass λ summed over the children, edge weights and
//!   the Dirichlet "leak" to known cells summed and halved. On the regular interior this
//!   gives exactly the rediscretised `4λ + L_2h` (in fine units). At the irregular
//!   Dirichlet boundary and at the Neumann image border the coarse grid still sees where
//!   they are, so no coarse operator goes singular when the OR-mask swallows the halo.
//!   Coarsening stops at ≤ 256 cells, which are solved by dense Cholesky.
//! - **Transfers.** Cell-centred bilinear prolongation P, restriction R = Pᵀ.
//! - **Smoother.** Red-black Gauss–Seidel: 2 sweeps before and after on level 0, 3 on
//!   the coarse levels (measured against (1,1), (2,2), (1,3), (2,4): see
//!   `multigrid::SWEEPS_FINE`). The colour order is reversed after the coarse
//!   correction, so the V-cycle is symmetric and CG may use it. Bands of rows run in
//!   parallel (rayon) in safe code: each band works in place and reads copies of the
//!   rows just outside it. A red sweep and the black sweep after it share one pass
//!   over memory, and this gives the same bits as two separate half-sweeps (tested).
//!   On level 0 every edge between unknowns has weight 1 and x = 0 off the unknowns,
//!   so the hot loops read no weights.
//! - **Why CG around the cycles.** The coarse OR-masks move the Dirichlet boundary,
//!   which on rings, blobs and border-touching masks is where plain geometric cycles
//!   lose their rate. Under CG the count stays at 8–10 per channel on every test mask
//!   and at every size (1024² to 2160×4096 disks: 8–10; whole image, λ = 0.05: 4–5).
//!   Plain V-cycles without CG were not measured.
//! - **Precision.** Outer iterative refinement: the true residual `f − A x` is
//!   recomputed in f64 with the exact diagonal `λ + n_p`, and CG solves for the
//!   correction from 0. Two findings drove this. (1) In f32, `λ + n_p` = 4.05 is off by
//!   6e-8 relative, which on these images is already a 1e-6 relative residual, and
//!   before the fix the whole-image result was 3e-6 from the exact DCT solution instead
//!   of 6e-8. (2) An f32 `x` has a residual floor: rounding every pixel to f32 leaves
//!   `‖A δ‖ ≈ 1.2e-6 ‖rhs‖` on the peers' data (λ b + L g ≈ 0.05 per pixel, A x ≈ 2).
//!   So the solver stops at `max(tolerance, that floor)`. The floor is estimated from
//!   x in the same pass. The stop also fires when refinement no longer halves the
//!   residual. [`SolveStats::relative_residual`] reports the true value either way
//!   (the direct whole-image solves report none: [`relative_residual`] measures it).
//! - **λ = 0 with every pixel masked** is singular (pure Neumann). The answer returned
//!   is `g + mean(b − g)`, the λ → 0⁺ limit.
//! - **Determinism.** Reductions add per-chunk partial sums in a fixed order, and the
//!   fused sweep matches the sequential colour order bit for bit. So the result does
//!   not depend on thread scheduling or on the number of threads (tested with 1 and 3
//!   threads).
//!
//! [`Solver::GaussSeidel`]: the paper's sweeps. An iteration is one red-black sweep
//! (all red pixels, then all black, as the peers' `gs`). It is not lexicographic: the
//! red-black order parallelises and needs no extra storage. It runs for exactly N
//! sweeps from `init` (default b).
//!
//! # Measured
//!
//! 2026-12-13 session 4 (`benches/poisson_side_by_side.sh`, peers' inputs, 3 channels,
//! back to back; Rust = best of 3 in-process runs; load average 3.7–5):
//!
//! | case | two threads: peer s / Rust s (ratio) | one core: peer s / Rust s (ratio) |
//! |---|---|---|
//! | disk λ=0, 1024², pyamg | 3.63 / 0.260 (14.0×) | 3.33 / 0.367 (9.1×) |
//! | disk λ=0, 2160×4096, pyamg | 18.1 / 1.64 (11.1×) | 15.6 / 1.99 (7.8×) |
//! | whole λ=0.05, 1024², scipy DCT | 0.199 / 0.117 (1.7×) | 0.196 / 0.091 (2.2×) |
//! | whole λ=0.05, 2160×4096, scipy DCT | 1.28 / 0.694 (1.8×) | 1.93 / 1.07 (1.8×) |
//!
//! Neither target (20× pyamg, 3× scipy) is met. Before this session the same commands
//! gave 11.3× / 12.5× (pyamg) and 1.3× / 1.2× (scipy) at load 0.7–1.4. The table below
//! is older still: the multigrid solver before the DCT path existed.
//!
//! Run on 2026-12-13 on this project's 2-core Xeon VM (default x86-64 target, SSE2).
//! Other sessions' builds ran the whole time (1-minute load average 5.3–9 on 2 cores),
//! so absolute times are noisy; the Rust runs got 0.5–1 core on average. Ratios are
//! therefore from interleaved runs on the same `gen_data.py` `.npy` inputs
//! (`benches/poisson_side_by_side.sh`, 2–5 rounds; Rust time = fastest of 3 in-process
//! runs, peers = one run each). All runs are 3 channels; "exact" is the peers'
//! `spsolve` (Dirichlet) or DCT (`screened`).
//!
//! | case | peer s | Rust s | ratio | Rust CPU s | PCG it. | rel. res. | Rust vs exact rms / max | pyamg vs exact |
//! |---|---|---|---|---|---|---|---|---|
//! | disk λ=0, 1024² | pyamg 3.8–5.6 | 0.41–0.61 | 7.6–11.7× | 0.25–0.34 | 8–9 | 0.85–1.08e-6 | 4.6e-7 / 1.8e-6 | 2.0e-6 / 8.0e-6 |
//! | disk λ=0, 2048² | pyamg 12.1–14.2 | 0.61–1.52 | 9.3–19.9× | 1.13 | 9 | 0.92–1.10e-6 | 8.3e-7 / 2.4e-6 | 4.4e-6 / 1.3e-5 |
//! | disk λ=0, 2160×4096 | pyamg 15.8–22.8 | 2.80–2.99 | 5.6–7.6× | 1.65–1.77 | 8–9 | 1.18–1.24e-6 | 1.7e-6 / 5.8e-6 | 3.2e-6 / 1.0e-5 |
//! | whole, λ=0.05, 1024² | DCT 0.23–0.35 | 0.78–1.27 | 0.20–0.45× | 0.49–0.68 | 4–5 | 1.2–1.6e-6 | 4.1e-8 / 3.6e-7 | |
//! | whole, λ=0.05, 2048² | DCT 0.37–0.70 | 1.10–2.68 | 0.26–0.34× | 1.88 | 4 | 1.3–1.4e-6 | 4.3e-8 / 2.4e-7 | |
//! | whole, λ=0.05, 2160×4096 | DCT 2.80–3.08 | 5.42–6.70 | 0.46–0.52× | 4.36–4.44 | 4 | 1.4e-6 | 3.8e-8 / 1.8e-7 | |
//!
//! At a quieter moment (load 3.7) the same V(2,3) solver took 0.14 s (Dirichlet) and
//! 0.25 s (whole image) at 1024² wall, against the README's 3.26 s (pyamg, 23×) and
//! 0.176 s (DCT, 0.7×), which were not run side by side. The 100-sweep Gauss–Seidel
//! (`gs100` in `benches/poisson.rs`) matches the peers' `gs` residuals (2.4–4e-3).
//!
//! Against the project's targets: ≥ 20× pyamg holds only unloaded (23× at 1024²) or
//! in one round at 2048² (19.9×); under this load it was 5.6–20×. ≥ 3× the DCT is
//! **not met**: the Rust solver is 2–5× slower. Per iteration the V(2,3) cycle plus CG
//! makes about 14 passes over the level-0 arrays, and 4–5 iterations reach the f32
//! floor. scipy's pocketfft DCT is O(N log N) with a small constant on both cores.
//! "The same relative residual" as pyamg (5e-7) cannot be reached by any f32 result on
//! these inputs (floor ≈ 1.2e-6, see Precision). At the residual an f32 result can
//! have, the Rust answer is 2–5× closer to the exact one than pyamg's f64 answer.
//! (The DCT path for whole-image masks has since been added, above.) Not done: solving
//! the three channels in one interleaved sweep (they share the stencil), and AVX2 builds.
//!
//! 2026-12-14 (session 7, branch `mg-fast`): the RGB solve builds each channel's crop
//! system straight from the interleaved pixels instead of splitting and merging
//! whole-image planes, the V-cycle restricts the residual without storing it, the
//! red-black store is a vectorised bit-mask blend, CG reuses its vectors and its f64
//! dot products use four partial sums. Same bits as before on the peers' three inputs;
//! CPU s per 3-channel solve (`poisson_npy --repeat 3`), before → after, back to back
//! at load 5–7: 1024² 0.31–0.34 → 0.25, 2048² 1.88–2.04 → 1.44–1.48, 2160×4096
//! 2.09–2.21 → 1.61–1.68; after alone at load 1–1.3: 0.26, 1.18, 1.40.
//!
//! 2026-12-22 (session 8): the kernels (smoother, stencil, transfers, CG updates, the
//! f64 residual, the DCT's passes) run compiled for AVX2 + FMA when the CPU has them,
//! chosen at run time ([`crate::simd`], through `pulp`; the baseline build still runs
//! everywhere, and both give the same bits: test `simd_dispatch_gives_the_baseline_bits`);
//! the f64 residual is branch-free (it was scalar: 13 % of a solve); a channel's work
//! arrays go back to the hierarchy for the next channel (fresh arrays are fresh pages
//! that the kernel zeroes); [`solve_screened_rgb_in_place`] and the DCT's in-place solve
//! skip the image copy (12 % of a 2160×4096 solve, page faults included). Same bits on
//! the peers' inputs. Callgrind, `poisson_npy` 1024² disk, one thread, one solve, whole
//! process: 2.60 G → 1.60 G instructions. `ROUNDS=3 benches/poisson_side_by_side.sh`
//! (01:56 UTC, other work stopped): multigrid / pyamg 25.7–29.6× (1024²), 22.4–27.3×
//! (2048²), 22.3–25.1× (2160×4096); DCT / scipy 2.9–3.5×, 3.3–4.0×, 3.2–4.3×; fastest
//! round of each side: 29.6×, 25.3×, 25.1× and 3.5×, 4.0×, 4.3×. A half hour earlier, in
//! a slower phase of the machine (pyamg 3.2–3.5 s at 1024² instead of 2.6 s), one
//! multigrid round of nine gave 18.9× and DCT rounds 2.3–4.6×; fastest rounds 23.0×,
//! 20.6×, 23.6× and 3.5×, 3.0×, 2.3×. Still not done: split red-black storage (the
//! smoother computes both colours of a row and keeps one: it is half of a V-cycle).

mod dct;
mod memo;
mod multigrid;

use crate::error::{Error, Result};
use crate::image::{Image, Plane};
pub use memo::{solve_correction, Route, SolveMemo};
use multigrid::{Hierarchy, Level};
use rayon::prelude::*;

/// How to solve the system.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Solver {
    /// Multigrid-preconditioned conjugate gradients, stopped when the relative
    /// residual `‖rhs − A x‖/‖rhs‖` falls to `tolerance` or after `max_cycles`
    /// V-cycles. The answer is defined by λ and the inputs, not by the start.
    Multigrid { tolerance: f32, max_cycles: usize },
    /// The paper's solver: `iterations` red-black Gauss–Seidel sweeps from `init`
    /// (DESIGN.md: "`--solver gauss-seidel --iterations N` mode reproduces the paper").
    GaussSeidel { iterations: usize },
}

/// The relative residual every product path solves to (`cosmetic transfer`, styles,
/// batch, the plugin): 1e-6, pyamg's tolerance in the peers. At 1e-5 a 1024² transfer
/// was up to 5e-6 from the converged answer, and two solves that reach the same answer
/// by different routes (the plugin's reused directions, [`memo`]) differed by 1.1e-5;
/// at 1e-6 the first is 9.5e-7, for about 20 % more solve time.
pub const DEFAULT_TOLERANCE: f32 = 1e-6;

impl Default for Solver {
    /// Multigrid to [`DEFAULT_TOLERANCE`], at most 100 cycles.
    fn default() -> Self {
        Solver::Multigrid { tolerance: DEFAULT_TOLERANCE, max_cycles: 100 }
    }
}

/// What a solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveStats {
    /// Multigrid: preconditioned CG iterations (one V-cycle each); Gauss–Seidel: sweeps.
    pub iterations: usize,
    /// `‖rhs − A x‖/‖rhs‖` of the returned (f32) `x`, in f64 as [`relative_residual`]
    /// computes it: the iterative solvers' own stopping test (`Some(0.0)` when there is
    /// nothing to solve). `None` for the direct whole-image solves (the DCT and the
    /// λ = 0 mean offset), exact up to the f32 rounding of `x`: there the residual is a
    /// diagnostic the answer does not need, so it is not paid for on every solve; call
    /// [`relative_residual`] to measure it.
    pub relative_residual: Option<f64>,
}

/// The masked crop of the image the solver works on: the mask's bounding box grown by
/// one pixel (clipped to the image), so every neighbour of an unknown is inside.
struct Crop {
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
    active: Vec<bool>,
    count: Vec<u8>,
}

fn is_masked(v: f32) -> bool {
    v > 0.5
}

fn crop_of(mask: &Plane) -> Option<Crop> {
    let (w, h) = (mask.width(), mask.height());
    let m = mask.data();
    // Bounding box of the masked pixels, rows in parallel: (xmin, xmax, ymin, ymax).
    let none = (usize::MAX, 0, usize::MAX, 0);
    let (xmin, xmax, ymin, ymax) = m
        .par_chunks(w.max(1))
        .enumerate()
        .map(|(y, row)| {
            match (row.iter().position(|&v| is_masked(v)), row.iter().rposition(|&v| is_masked(v))) {
                (Some(a), Some(b)) => (a, b, y, y),
                _ => none,
            }
        })
        .reduce(|| none, |a, b| (a.0.min(b.0), a.1.max(b.1), a.2.min(b.2), a.3.max(b.3)));
    if xmin == usize::MAX {
        return None;
    }
    let (x0, y0) = (xmin.saturating_sub(1), ymin.saturating_sub(1));
    let (x1, y1) = ((xmax + 2).min(w), (ymax + 2).min(h));
    let (cw, ch) = (x1 - x0, y1 - y0);
    let mut active = vec![false; cw * ch];
    let mut count = vec![0u8; cw * ch];
    for y in 0..ch {
        for x in 0..cw {
            let (gx, gy) = (x0 + x, y0 + y);
            active[y * cw + x] = is_masked(m[gy * w + gx]);
            // n_p = in-image 4-neighbours (Neumann at the image border, peers README).
            count[y * cw + x] =
                u8::from(gx > 0) + u8::from(gx + 1 < w) + u8::from(gy > 0) + u8::from(gy + 1 < h);
        }
    }
    Some(Crop { x0, y0, w: cw, h: ch, active, count })
}

/// The 4-neighbours of (x, y) inside a `w`×`h` image (the tests' reference).
#[cfg(test)]
fn neighbours(x: usize, y: usize, w: usize, h: usize) -> impl Iterator<Item = (usize, usize)> {
    let cand = [
        (x.wrapping_sub(1), y, x > 0),
        (x + 1, y, x + 1 < w),
        (x, y.wrapping_sub(1), y > 0),
        (x, y + 1, y + 1 < h),
    ];
    cand.into_iter().filter(|c| c.2).map(|c| (c.0, c.1))
}

/// Right-hand side of the masked system at full-image pixel (x, y), in f64:
/// `λ b_p + n_p g_p − Σ_{q~p} g_q + Σ_{q~p, q unmasked} b_q` (peers README, with λ).
#[inline]
fn rhs_at(b: &Plane, g: &Plane, mask: &Plane, lambda: f64, x: usize, y: usize) -> f64 {
    let (w, h) = (b.width(), b.height());
    let (bd, gd, md) = (b.data(), g.data(), mask.data());
    let p = y * w + x;
    let gp = f64::from(gd[p]);
    let mut s = lambda * f64::from(bd[p]);
    let mut add = |q: usize| {
        s += gp - f64::from(gd[q]);
        if !is_masked(md[q]) {
            s += f64::from(bd[q]);
        }
    };
    if x > 0 {
        add(p - 1);
    }
    if x + 1 < w {
        add(p + 1);
    }
    if y > 0 {
        add(p - w);
    }
    if y + 1 < h {
        add(p + w);
    }
    s
}

/// `‖rhs − A x‖ / ‖rhs‖` of the masked system (module header), f64 accumulation,
/// computed directly from the formula (independently of the solver's operators).
/// Only `x` at masked pixels enters. Returns 0 when the mask is empty or the
/// right-hand side is zero and `x` solves it, and NaN when the sizes differ or λ is not finite.
pub fn relative_residual(x: &Plane, b: &Plane, g: &Plane, mask: &Plane, lambda: f32) -> f64 {
    let (w, h) = (b.width(), b.height());
    if [x, g, mask].iter().any(|p| p.width() != w || p.height() != h) || !lambda.is_finite() {
        return f64::NAN;
    }
    let lam = f64::from(lambda);
    let (num, den) = (0..h)
        .into_par_iter()
        .map(|y| {
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for xx in 0..w {
                if !is_masked(mask.get(xx, y)) {
                    continue;
                }
                let rhs = rhs_at(b, g, mask, lam, xx, y);
                // (λ + n_p) x_p − Σ_{q masked} x_q (peers README, with λ).
                let (xd, md, p) = (x.data(), mask.data(), y * w + xx);
                let xp = f64::from(xd[p]);
                let mut ax = lam * xp;
                let mut add = |q: usize| {
                    ax += xp;
                    if is_masked(md[q]) {
                        ax -= f64::from(xd[q]);
                    }
                };
                if xx > 0 {
                    add(p - 1);
                }
                if xx + 1 < w {
                    add(p + 1);
                }
                if y > 0 {
                    add(p - w);
                }
                if y + 1 < h {
                    add(p + w);
                }
                num += (rhs - ax) * (rhs - ax);
                den += rhs * rhs;
            }
            (num, den)
        })
        .collect::<Vec<(f64, f64)>>()
        .iter()
        .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    relative_norm(num, den)
}

/// `sqrt(num / den)`, the relative residual ‖r‖/‖rhs‖ from squared sums (peers/README.md
/// "Discretisation"); 0 for an exact zero system, ∞ for a residual against a zero rhs.
pub(crate) fn relative_norm(num: f64, den: f64) -> f64 {
    if den == 0.0 {
        if num == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    } else {
        (num / den).sqrt()
    }
}

fn validate(b: &Plane, g: &Plane, mask: &Plane, lambda: f32, init: Option<&Plane>) -> Result<()> {
    let (w, h) = (b.width(), b.height());
    let same = |p: &Plane| p.width() == w && p.height() == h;
    if !same(g) || !same(mask) || init.is_some_and(|i| !same(i)) {
        return Err(Error::parameter(format!(
            "poisson: sizes differ: b {}x{}, g {}x{}, mask {}x{}{}",
            w,
            h,
            g.width(),
            g.height(),
            mask.width(),
            mask.height(),
            init.map_or(String::new(), |i| format!(", init {}x{}", i.width(), i.height()))
        )));
    }
    if !lambda.is_finite() || lambda < 0.0 {
        return Err(Error::parameter(format!("poisson: λ must be finite and ≥ 0, got {lambda}")));
    }
    for (name, p) in [("b", Some(b)), ("g", Some(g)), ("init", init)] {
        // A branch-free parallel scan first; the position only when something is wrong.
        let finite =
            |p: &Plane| p.data().par_chunks(4096).all(|c| c.iter().fold(true, |a, v| a & v.is_finite()));
        if let Some(p) = p.filter(|p| !finite(p)) {
            if let Some(i) = p.data().iter().position(|v| !v.is_finite()) {
                return Err(Error::parameter(format!(
                    "poisson: {name} has a non-finite value at ({}, {})",
                    i % w,
                    i / w
                )));
            }
        }
    }
    Ok(())
}

fn validate_solver(solver: Solver) -> Result<()> {
    match solver {
        Solver::Multigrid { tolerance, max_cycles } => {
            if !(tolerance.is_finite() && tolerance > 0.0) {
                return Err(Error::parameter(format!(
                    "poisson: multigrid tolerance must be finite and > 0, got {tolerance}"
                )));
            }
            if max_cycles == 0 {
                return Err(Error::parameter("poisson: multigrid max_cycles must be ≥ 1"));
            }
        }
        Solver::GaussSeidel { .. } => {}
    }
    Ok(())
}

/// What is shared by all channels of one (mask, λ, solver) problem (built once per
/// solve, so the size difference between variants does not matter).
#[allow(clippy::large_enum_variant)]
enum Prepared {
    /// No masked pixel: x = b.
    Empty,
    /// λ = 0 and every pixel masked: the Neumann problem `L x = L g` is singular; its
    /// solution is g + c, and we take c = mean(b − g), the λ → 0⁺ limit of the
    /// screened solution (summing `(λ + L) x = λ b + L g` over the image gives
    /// mean x = mean b, because L's columns sum to 0).
    Singular,
    /// λ > 0 and every pixel masked, multigrid asked for: the exact DCT solve
    /// ([`dct`]), whose answer is the one multigrid converges to.
    Dct(dct::Plan),
    Grid {
        crop: Crop,
        hierarchy: Option<Hierarchy>,
        fine: Option<Level>,
    },
}

fn prepare(mask: &Plane, lambda: f32, solver: Solver) -> Prepared {
    prepare_with(mask, lambda, solver, true)
}

/// [`prepare`]; `dct` = false keeps multigrid on a whole-image mask (the tests'
/// cross-check of the two solvers).
fn prepare_with(mask: &Plane, lambda: f32, solver: Solver, dct: bool) -> Prepared {
    let whole = !mask.data().is_empty() && mask.data().iter().all(|&v| is_masked(v));
    if whole && lambda == 0.0 {
        return Prepared::Singular;
    }
    if whole && dct && matches!(solver, Solver::Multigrid { .. }) {
        return Prepared::Dct(dct::Plan::new(mask.width(), mask.height()));
    }
    let Some(crop) = crop_of(mask) else { return Prepared::Empty };
    let (fine, leak) = multigrid::fine_level(crop.w, crop.h, &crop.active, &crop.count, lambda);
    match solver {
        Solver::Multigrid { .. } => {
            Prepared::Grid { crop, hierarchy: Some(Hierarchy::new(fine, leak, lambda)), fine: None }
        }
        Solver::GaussSeidel { .. } => Prepared::Grid { crop, hierarchy: None, fine: Some(fine) },
    }
}

fn solve_prepared(
    prep: &Prepared,
    b: &Plane,
    g: &Plane,
    mask: &Plane,
    lambda: f32,
    solver: Solver,
    init: Option<&Plane>,
) -> (Plane, SolveStats) {
    let mut out = b.clone();
    let (crop, hierarchy, fine) = match prep {
        Prepared::Empty => return (out, SolveStats { iterations: 0, relative_residual: Some(0.0) }),
        Prepared::Singular => {
            let n = b.data().len() as f64;
            let c =
                b.data().iter().zip(g.data()).map(|(&b, &g)| f64::from(b) - f64::from(g)).sum::<f64>() / n;
            // x = g + mean(b − g) (see `Prepared::Singular`).
            for (o, &gv) in out.data_mut().iter_mut().zip(g.data()) {
                *o = (f64::from(gv) + c) as f32;
            }
            return (out, SolveStats { iterations: 0, relative_residual: None });
        }
        Prepared::Dct(plan) => {
            // `out` is already a copy of b: the plan solves on it.
            plan.solve_in_place(out.data_mut(), g.data(), lambda);
            return (out, SolveStats { iterations: 0, relative_residual: None });
        }
        Prepared::Grid { crop, hierarchy, fine } => (crop, hierarchy, fine),
    };
    let init = init.map(Plane::data);
    let (x, stats) = solve_crop(
        crop,
        hierarchy.as_ref(),
        fine.as_ref(),
        &b.data(),
        &g.data(),
        mask,
        lambda,
        solver,
        init.as_ref().map(|d| d as &dyn Channel),
    );
    write_crop(crop, &x, b.width(), out.data_mut(), |d, v| *d = v);
    (out, stats)
}

/// One channel of an image, read by full-image pixel index: a [`Plane`]'s data, or
/// channel `c` of an RGB image's interleaved pixels (so the RGB solve reads only the
/// crop of each channel instead of splitting the whole image into planes first).
trait Channel: Sync {
    fn at(&self, i: usize) -> f32;
}

impl Channel for &[f32] {
    #[inline]
    fn at(&self, i: usize) -> f32 {
        self[i]
    }
}

/// Channel `.1` of interleaved RGB pixels.
struct Interleaved<'a>(&'a [[f32; 3]], usize);

impl Channel for Interleaved<'_> {
    #[inline]
    fn at(&self, i: usize) -> f32 {
        self.0[i][self.1]
    }
}

/// Builds the crop system of one channel (right-hand side and start) and solves it;
/// returns x on the crop (0 off the unknowns) and the solve's stats. `b`, `g`, `init`
/// are full-image channels of `mask`'s size.
#[allow(clippy::too_many_arguments)]
fn solve_crop(
    crop: &Crop,
    hierarchy: Option<&Hierarchy>,
    fine: Option<&Level>,
    b: &impl Channel,
    g: &impl Channel,
    mask: &Plane,
    lambda: f32,
    solver: Solver,
    init: Option<&dyn Channel>,
) -> (Vec<f32>, SolveStats) {
    let (cw, ch) = (crop.w, crop.h);
    let lam = f64::from(lambda);
    // Right-hand side on the crop (0 at non-unknowns), computed in f64, stored f32.
    // No per-pixel bounds tests as in `rhs_at`: a missing (out-of-image) neighbour is
    // replaced by p itself, which adds g_p − g_p = 0 and, p being masked, no b term, so
    // the sum (in `rhs_at`'s order) is the same, bit for bit.
    let mut f = vec![0.0f32; cw * ch];
    let (w, h) = (mask.width(), mask.height());
    let md = mask.data();
    f.par_chunks_mut(cw).enumerate().for_each(|(y, row)| {
        let gy = crop.y0 + y;
        let (yu, yd) = (gy.saturating_sub(1), (gy + 1).min(h - 1));
        for (x, v) in row.iter_mut().enumerate() {
            if !crop.active[y * cw + x] {
                continue;
            }
            let gx = crop.x0 + x;
            let (xw, xe) = (gx.saturating_sub(1), (gx + 1).min(w - 1));
            let p = gy * w + gx;
            let gp = f64::from(g.at(p));
            // λ b_p + Σ_{q~p} (g_p − g_q) + Σ_{q~p, q unmasked} b_q (module header).
            let mut s = lam * f64::from(b.at(p));
            for q in [gy * w + xw, gy * w + xe, yu * w + gx, yd * w + gx] {
                s += gp - f64::from(g.at(q));
                if !is_masked(md[q]) {
                    s += f64::from(b.at(q));
                }
            }
            *v = s as f32;
        }
    });
    // Start on the unknowns: `init` if given (paper: the Eq. 1 image); else b for
    // Gauss–Seidel (the paper's start) and g for multigrid, whose answer does not
    // depend on it: x − g is smooth (the residual of g is λ(b − g) plus the boundary
    // terms, that of b is L(g − b) everywhere), so fewer cycles reach the tolerance.
    let start: &dyn Channel = init.unwrap_or(match solver {
        Solver::Multigrid { .. } => g,
        Solver::GaussSeidel { .. } => b,
    });
    let mut x = vec![0.0f32; cw * ch];
    x.par_chunks_mut(cw).enumerate().for_each(|(y, row)| {
        let src = (crop.y0 + y) * w + crop.x0;
        let act = &crop.active[y * cw..][..cw];
        for (i, (v, &a)) in row.iter_mut().zip(act).enumerate() {
            if a {
                *v = start.at(src + i);
            }
        }
    });
    // The residual reported is that of the crop system, computed in f64 by the solver
    // (the same system as [`relative_residual`], whose rhs is the f64 one before its
    // rounding to f32: the two agree to ~1e-7 relative).
    let (iterations, rr) = match (solver, hierarchy, fine) {
        (Solver::Multigrid { tolerance, max_cycles }, Some(h), _) => {
            multigrid::pcg(h, &f, &mut x, f64::from(tolerance), max_cycles)
        }
        (Solver::GaussSeidel { iterations }, _, Some(lv)) => {
            (iterations, multigrid::gauss_seidel(lv, &f, &mut x, iterations))
        }
        _ => unreachable!("prepare() builds what the solver needs"),
    };
    (x, SolveStats { iterations, relative_residual: Some(rr) })
}

/// Stores the unknowns of the crop solution `x` into the full-image pixels `out`
/// (`w` wide) with `put`; every other pixel is left as it is.
fn write_crop<T: Send>(crop: &Crop, x: &[f32], w: usize, out: &mut [T], put: impl Fn(&mut T, f32) + Sync) {
    let cw = crop.w;
    out.par_chunks_mut(w).skip(crop.y0).zip(x.par_chunks(cw)).enumerate().for_each(|(y, (dst, row))| {
        let act = &crop.active[y * cw..][..cw];
        for ((d, &v), &a) in dst[crop.x0..][..cw].iter_mut().zip(row).zip(act) {
            if a {
                put(d, v);
            }
        }
    });
}

/// Solves paper Eq. 2 (as the screened Poisson problem of the module header) for one
/// channel. `b` = the Eq. 1 image (Dirichlet values and screening target), `g` = the
/// guidance whose gradients are wanted (DESIGN.md: `β b + (1 − β) a*_w`), `mask` > 0.5
/// = unknowns. `init` is the start for Gauss–Seidel (default `b`); multigrid also starts
/// there (default `g`) but converges to the same answer within its tolerance. Pixels outside the
/// mask are `b` bit for bit.
pub fn solve_screened(
    b: &Plane,
    g: &Plane,
    mask: &Plane,
    lambda: f32,
    solver: Solver,
    init: Option<&Plane>,
) -> Result<(Plane, SolveStats)> {
    validate(b, g, mask, lambda, init)?;
    validate_solver(solver)?;
    let prep = prepare(mask, lambda, solver);
    Ok(solve_prepared(&prep, b, g, mask, lambda, solver, init))
}

/// [`solve_screened`] for the three channels of an RGB image, solved in parallel
/// (rayon) over one shared multigrid hierarchy. The result keeps `b`'s colour space,
/// attributes and alpha.
pub fn solve_screened_rgb(
    b: &Image,
    g: &Image,
    mask: &Plane,
    lambda: f32,
    solver: Solver,
    init: Option<&Image>,
) -> Result<(Image, [SolveStats; 3])> {
    let mut x = b.clone();
    let stats = solve_screened_rgb_in_place(&mut x, g, mask, lambda, solver, init)?;
    Ok((x, stats))
}

/// [`solve_screened_rgb`] in place: `x` holds `b` on entry and the solution on return
/// (its pixels outside the mask, alpha, space and attributes untouched). For callers
/// that own `b` and need it no more: no image-sized copy (at 2160×4096 RGB a 106 MB
/// copy into fresh pages, 12 % of a multigrid solve's time in `perf`). On error `x`
/// is unchanged.
pub fn solve_screened_rgb_in_place(
    x: &mut Image,
    g: &Image,
    mask: &Plane,
    lambda: f32,
    solver: Solver,
    init: Option<&Image>,
) -> Result<[SolveStats; 3]> {
    let b: &Image = x;
    if g.dimensions() != b.dimensions() || init.is_some_and(|i| i.dimensions() != b.dimensions()) {
        return Err(Error::parameter(format!(
            "poisson: image sizes differ: b {:?}, g {:?}{}",
            b.dimensions(),
            g.dimensions(),
            init.map_or(String::new(), |i| format!(", init {:?}", i.dimensions()))
        )));
    }
    // One parallel scan of the interleaved pixels; the per-channel checks (and their
    // messages) only when something is wrong.
    let finite = |im: &Image| im.pixels().par_chunks(4096).all(|c| c.iter().flatten().all(|v| v.is_finite()));
    let quick = mask.width() == b.width()
        && mask.height() == b.height()
        && lambda.is_finite()
        && lambda >= 0.0
        && finite(b)
        && finite(g)
        && init.is_none_or(finite);
    if !quick {
        let ic: Option<Vec<Plane>> = init.map(|i| (0..3).map(|c| i.channel(c)).collect());
        for c in 0..3 {
            validate(&b.channel(c), &g.channel(c), mask, lambda, ic.as_ref().map(|v| &v[c]))?;
        }
    }
    validate_solver(solver)?;
    let prep = prepare(mask, lambda, solver);
    if let Prepared::Dct(plan) = &prep {
        // The three channels in one batched solve on the interleaved pixels (`dct`).
        plan.solve_in_place(x.pixels_mut(), g.pixels(), lambda);
        return Ok([SolveStats { iterations: 0, relative_residual: None }; 3]);
    }
    if let Prepared::Grid { crop, hierarchy, fine } = &prep {
        // Each channel's crop system straight from the interleaved pixels: no whole-image
        // planes are split off and merged back (at 2160×4096 that was ~0.2 s of a 1.2 s solve).
        let (bp, gp) = (b.pixels(), g.pixels());
        let solved: Vec<(Vec<f32>, SolveStats)> = (0..3)
            .into_par_iter()
            .map(|c| {
                let ic = init.map(|i| Interleaved(i.pixels(), c));
                solve_crop(
                    crop,
                    hierarchy.as_ref(),
                    fine.as_ref(),
                    &Interleaved(bp, c),
                    &Interleaved(gp, c),
                    mask,
                    lambda,
                    solver,
                    ic.as_ref().map(|i| i as &dyn Channel),
                )
            })
            .collect();
        let w = b.width();
        let mut stats = [SolveStats { iterations: 0, relative_residual: Some(0.0) }; 3];
        for (c, (xc, s)) in solved.iter().enumerate() {
            write_crop(crop, xc, w, x.pixels_mut(), |d, v| d[c] = v);
            stats[c] = *s;
        }
        return Ok(stats);
    }
    // No unknowns, or the singular whole-image case: per channel (no iterations).
    let bc: Vec<Plane> = (0..3).map(|c| b.channel(c)).collect();
    let gc: Vec<Plane> = (0..3).map(|c| g.channel(c)).collect();
    let ic: Option<Vec<Plane>> = init.map(|i| (0..3).map(|c| i.channel(c)).collect());
    let results: Vec<(Plane, SolveStats)> = (0..3)
        .into_par_iter()
        .map(|c| solve_prepared(&prep, &bc[c], &gc[c], mask, lambda, solver, ic.as_ref().map(|v| &v[c])))
        .collect();
    let mut stats = [SolveStats { iterations: 0, relative_residual: Some(0.0) }; 3];
    for (c, (p, s)) in results.into_iter().enumerate() {
        x.set_channel(c, &p);
        stats[c] = s;
    }
    Ok(stats)
}

#[cfg(test)]
mod tests;
