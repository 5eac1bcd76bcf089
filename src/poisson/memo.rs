//! Re-solving the appearance correction after a texture (β) change by linearity, for
//! interactive hosts (issue 6: a slider drag must re-render quickly).
//!
//! The screened Poisson solution `x = S(b, g)` (module header of [`super`]) is linear in
//! the pair `(b, g)`: every right-hand side term is `λ b`, `L g` or a Dirichlet value of
//! `b`. A texture change keeps `b` (the Eq. 1 image) and moves `g = β b + (1 − β) a*_w`
//! (paper Eq. 2), so `S(b, g + Δg) = S(b, g) + S(0, Δg)`, and for `Δg = k·Δg₁`,
//! `S(0, Δg) = k·S(0, Δg₁)`. Dragging one region's texture slider moves `g` along one
//! direction, so after one solve of that direction every further position costs a
//! multiply-add per pixel instead of a solve.
//!
//! The base needs no solve: `S(b, b) = b` exactly (x = b zeroes both terms), so every
//! solve is of a correction, `S(b, g) = b + S(0, g − b)` ([`solve_correction`], which the
//! pipeline uses with or without a memo). `S(0, ·)` depends only on the mask, λ and the
//! solver, so [`SolveMemo`] keeps, for one such problem, the directions solved
//! (`Δg₁ = g₁ − b₁`, `d₁ = S(0, Δg₁)`), up to [`MAX_DIRECTIONS`], newest first. For a new
//! `(b, g)` on the same problem: `Δg = g − b`; zero gives `b`; a multiple `k` of a kept
//! `Δg₁` (to 1e-6 of `‖g‖`) gives `b + k d₁`; anything else solves `S(0, Δg)` once and
//! keeps it, giving exactly what [`solve_correction`] gives. `b` (the Eq. 1 image) may
//! differ between calls: a cover (ζ) change moves `b` but not `Δg = γ(1 − β)(a*·S − B)`,
//! so it keeps the texture directions. [`SolveMemo::learn`] solves a direction ahead of
//! need (one per region's texture slider, in the background after an interactive
//! host's render, so that the first step of a drag is already a multiply-add).
//! Combinations never chain (always from `b`), so errors do not accumulate; a reused
//! direction differs from a fresh solve by the solver's tolerance relative to the
//! correction (tested), not bit for bit. Another mask, λ or solver: an empty memo.

use super::{solve_screened_rgb_in_place, Solver};
use crate::error::Result;
use crate::image::{Image, Plane};
use rayon::prelude::*;
use std::sync::Mutex;

/// How close `Δg` must be to a multiple of the stored direction: the remainder's norm
/// relative to `‖g‖`. `g` is formed in f32, so `Δg` of a pure slider move carries
/// rounding noise of ~1e-7 `‖g‖`, which can be 1e-5 of a small `‖Δg‖`; a remainder
/// below 1e-6 `‖g‖` changes `x` by about the solver's own tolerance.
const PARALLEL: f64 = 1e-6;

/// Directions kept: one per region's texture slider and the last other one.
pub const MAX_DIRECTIONS: usize = 4;

/// The memo of one staged transfer's appearance solves (module docs).
#[derive(Default)]
pub struct SolveMemo {
    state: Mutex<Option<State>>,
}

impl std::fmt::Debug for SolveMemo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let held = self.state.lock().map(|s| s.is_some()).unwrap_or(false);
        f.debug_struct("SolveMemo").field("held", &held).finish()
    }
}

struct State {
    mask: Plane,
    lambda: f32,
    solver: Solver,
    /// (Δg₁ = g₁ − b, S(0, Δg₁)), oldest first.
    directions: Vec<(Image, Image)>,
    /// Their Gram matrix `⟨Δgᵢ, Δgⱼ⟩` (f64, all channels), kept with them.
    gram: Vec<Vec<f64>>,
}

impl State {
    /// `b + Σ kᵢ dᵢ` when `g − b = Σ kᵢ Δgᵢ` (to 1e-6 of `‖g‖`): one kept direction,
    /// newest first, when one suffices (a drag of one slider; exactly `b + d₁` for the
    /// very `Δg₁`), else the least-squares combination of all kept directions (sliders
    /// of several regions moved).
    fn reuse(&self, b: &Image, g: &Image) -> Option<Image> {
        if self.directions.is_empty() {
            return None;
        }
        // Every inner product with the new change in one pass over the images.
        let dgs: Vec<&Image> = self.directions.iter().map(|(dg, _)| dg).collect();
        let (v, uu, gg) = projections(g, Some(b), &dgs);
        let gram = self.gram.clone();
        let tolerance = PARALLEL * PARALLEL * gg;
        for (i, (_, d1)) in self.directions.iter().enumerate().rev() {
            let vv = gram[i][i];
            if vv <= 0.0 {
                continue;
            }
            let k = v[i] / vv;
            // ‖Δg − k Δg₁‖² = ‖Δg‖² − k ⟨Δg, Δg₁⟩ at the least-squares k.
            if (uu - k * v[i]).max(0.0) <= tolerance {
                return Some(combine(b, k, d1));
            }
        }
        if self.directions.len() < 2 {
            return None;
        }
        let k = solve_small(gram, v.clone())?;
        // ‖Δg − Σ kᵢ Δgᵢ‖² = ‖Δg‖² − kᵀv at the least-squares k.
        let off = (uu - k.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>()).max(0.0);
        if off > tolerance {
            return None;
        }
        let mut x = b.clone();
        x.pixels_mut().par_iter_mut().enumerate().for_each(|(i, o)| {
            for c in 0..3 {
                let sum: f64 =
                    k.iter().zip(&self.directions).map(|(ki, (_, d))| ki * f64::from(d.pixels()[i][c])).sum();
                o[c] = (f64::from(o[c]) + sum) as f32;
            }
        });
        Some(x)
    }

    /// Keeps `(Δg, d)` as the newest direction. Kept directions within about 8° of it
    /// (cos² > 0.98: the same region's direction at an earlier amount) are dropped, so
    /// the memo holds today's directions rather than near copies, whose Gram matrix
    /// would be near singular; then the oldest goes beyond [`MAX_DIRECTIONS`].
    fn keep(&mut self, dg: Image, d: Image) {
        let kept: Vec<&Image> = self.directions.iter().map(|(old, _)| old).collect();
        let (with_new, new_new) = inner_products(&dg, &kept);
        let mut stay: Vec<bool> =
            (0..kept.len()).map(|i| with_new[i] * with_new[i] <= 0.98 * self.gram[i][i] * new_new).collect();
        if stay.iter().filter(|s| **s).count() == MAX_DIRECTIONS {
            // The oldest kept one goes.
            if let Some(first) = stay.iter_mut().find(|s| **s) {
                *first = false;
            }
        }
        let idx: Vec<usize> = (0..stay.len()).filter(|&i| stay[i]).collect();
        let mut gram: Vec<Vec<f64>> = idx
            .iter()
            .map(|&i| idx.iter().map(|&j| self.gram[i][j]).chain([with_new[i]]).collect())
            .collect();
        gram.push(idx.iter().map(|&i| with_new[i]).chain([new_new]).collect());
        let mut n = 0;
        self.directions.retain(|_| {
            n += 1;
            stay[n - 1]
        });
        self.directions.push((dg, d));
        self.gram = gram;
    }
}

/// `(Δg, S(0, Δg))` for `Δg = g − b`: as [`solve_correction`], step for step, so a first
/// drag equals a fresh render.
fn solve_direction(
    b: &Image,
    g: &Image,
    mask: &Plane,
    lambda: f32,
    solver: Solver,
) -> Result<(Image, Image)> {
    let dg = difference(g, b);
    // The correction d solves with zero boundary values, in place (no second image).
    let mut d = zeros_like(b);
    solve_screened_rgb_in_place(&mut d, &dg, mask, lambda, solver, None)?;
    Ok((dg, d))
}

/// Where a solve came from (for tests and diagnostics).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    /// `g = b`: the answer is `b`, no solve.
    Base,
    /// Base plus a multiple of the stored direction: no solve.
    Reused,
    /// One solve of a new direction.
    NewDirection,
}

/// `a − b` per pixel (RGB).
fn difference(a: &Image, b: &Image) -> Image {
    let mut out = a.clone();
    out.pixels_mut().par_iter_mut().zip(b.pixels().par_iter()).for_each(|(o, q)| {
        for c in 0..3 {
            o[c] -= q[c];
        }
    });
    out
}

/// `S(b, g)` on `mask` solved for the correction: `b + S(0, g − b)` (module docs). The
/// same minimiser as [`solve_screened_rgb`]`(b, g, …)`, the problem being linear with
/// `b`'s own values as Dirichlet data; but the solver's relative tolerance now bounds the
/// error against the correction's size, not the image's (the appearance correction moves
/// B by a few per cent), and a [`SolveMemo`] reproduces it bit for bit.
pub fn solve_correction(b: &Image, g: &Image, mask: &Plane, lambda: f32, solver: Solver) -> Result<Image> {
    let (_, d) = solve_direction(b, g, mask, lambda, solver)?;
    Ok(combine(b, 1.0, &d))
}

fn zeros_like(b: &Image) -> Image {
    Image::from_fn(b.width(), b.height(), b.space, |_, _| [0.0; 3])
}

/// `⟨u, vᵢ⟩` for every `vᵢ` and `⟨u, u⟩`, over all channels, f64, in one pass.
fn inner_products(u: &Image, vs: &[&Image]) -> (Vec<f64>, f64) {
    let (with, uu, _) = projections(u, None, vs);
    (with, uu)
}

/// With `u = g − b` (not formed; `u = g` without `b`): `⟨u, Δgᵢ⟩`, `⟨u, u⟩` and
/// `⟨g, g⟩` over all channels, f64, in one parallel pass (the Gram matrix of the `Δgᵢ`
/// is kept with them).
fn projections(g: &Image, b: Option<&Image>, dgs: &[&Image]) -> (Vec<f64>, f64, f64) {
    const M: usize = MAX_DIRECTIONS;
    let n = dgs.len();
    assert!(n <= M, "at most {M} directions");
    type Sums = ([f64; M], f64, f64);
    let zero = || -> Sums { ([0.0; M], 0.0, 0.0) };
    const CHUNK: usize = 4096;
    let (v, uu, gg) = g
        .pixels()
        .par_chunks(CHUNK)
        .enumerate()
        .fold(zero, |mut acc, (chunk, gs)| {
            let base = chunk * CHUNK;
            let bs = b.map(|b| &b.pixels()[base..base + gs.len()]);
            let ds: Vec<&[[f32; 3]]> = dgs.iter().map(|d| &d.pixels()[base..base + gs.len()]).collect();
            for (j, gp) in gs.iter().enumerate() {
                let bp = bs.map_or([0.0; 3], |bs| bs[j]);
                for c in 0..3 {
                    let u = f64::from(gp[c] - bp[c]);
                    acc.1 += u * u;
                    acc.2 += f64::from(gp[c]) * f64::from(gp[c]);
                    for (r, d) in ds.iter().enumerate() {
                        acc.0[r] += u * f64::from(d[j][c]);
                    }
                }
            }
            acc
        })
        .reduce(zero, |mut a, b| {
            for r in 0..M {
                a.0[r] += b.0[r];
            }
            (a.0, a.1 + b.1, a.2 + b.2)
        });
    (v[..n].to_vec(), uu, gg)
}

/// Least-squares coefficients from the normal equations `a k = v` (`a` a Gram matrix),
/// by a Cholesky factorisation that takes the directions newest first and skips one
/// that is (to 1e-4 of its own norm²) in the span of those taken, which would make the
/// system near singular and the residual `‖Δg‖² − kᵀv` lost to cancellation.
/// Skipped directions get k = 0. None when nothing is left to solve with.
fn solve_small(a: Vec<Vec<f64>>, v: Vec<f64>) -> Option<Vec<f64>> {
    let n = v.len();
    let mut taken: Vec<usize> = Vec::new();
    // Rows of L (lower triangular) for the taken directions, in their order.
    let mut l: Vec<Vec<f64>> = Vec::new();
    for j in (0..n).rev() {
        // l_jp = (a_j,taken[p] − Σ_q<p l_jq l_pq) / l_pp
        let mut lj: Vec<f64> = Vec::with_capacity(taken.len());
        for (p, &tp) in taken.iter().enumerate() {
            let s: f64 = (0..p).map(|q| lj[q] * l[p][q]).sum();
            lj.push((a[j][tp] - s) / l[p][p]);
        }
        let d = a[j][j] - lj.iter().map(|x| x * x).sum::<f64>();
        if d > 1e-4 * a[j][j] && d > 0.0 {
            lj.push(d.sqrt());
            l.push(lj);
            taken.push(j);
        }
    }
    if taken.is_empty() {
        return None;
    }
    // L y = v_taken, then Lᵀ z = y.
    let m = taken.len();
    let mut y = vec![0.0; m];
    for p in 0..m {
        let s: f64 = (0..p).map(|q| l[p][q] * y[q]).sum();
        y[p] = (v[taken[p]] - s) / l[p][p];
    }
    let mut z = vec![0.0; m];
    for p in (0..m).rev() {
        let s: f64 = (p + 1..m).map(|q| l[q][p] * z[q]).sum();
        z[p] = (y[p] - s) / l[p][p];
    }
    let mut k = vec![0.0; n];
    for (p, &j) in taken.iter().enumerate() {
        k[j] = z[p];
    }
    k.iter().all(|x| x.is_finite()).then_some(k)
}

/// `base + k·d` per pixel (RGB), in f64 before the final rounding.
fn combine(base: &Image, k: f64, d: &Image) -> Image {
    let mut out = base.clone();
    out.pixels_mut().par_iter_mut().zip(d.pixels().par_iter()).for_each(|(o, q)| {
        for c in 0..3 {
            o[c] = (f64::from(o[c]) + k * f64::from(q[c])) as f32;
        }
    });
    out
}

impl SolveMemo {
    /// `S(b, g)` on `mask` (as [`solve_correction`]), reusing the memo where linearity
    /// allows (module docs).
    pub fn solve(
        &self,
        b: &Image,
        g: &Image,
        mask: &Plane,
        lambda: f32,
        solver: Solver,
    ) -> Result<(Image, Route)> {
        let mut state = self.lock();
        let s = Self::problem(&mut state, mask, lambda, solver);
        if g.pixels().par_iter().zip(b.pixels().par_iter()).all(|(p, q)| p == q) {
            return Ok((b.clone(), Route::Base));
        }
        if let Some(x) = s.reuse(b, g) {
            return Ok((x, Route::Reused));
        }
        let (dg, d) = solve_direction(b, g, mask, lambda, solver)?;
        let x = combine(b, 1.0, &d);
        s.keep(dg, d);
        Ok((x, Route::NewDirection))
    }

    /// Makes sure `S(b, g)` will be a reuse: solves its direction now unless it is kept
    /// already (what [`SolveMemo::solve`] would do, without forming the answer).
    /// The solve runs without the memo's lock (renders meanwhile solve for themselves
    /// rather than wait for a background solve).
    pub fn learn(&self, b: &Image, g: &Image, mask: &Plane, lambda: f32, solver: Solver) -> Result<Route> {
        let covered = |state: &mut Option<State>| {
            let s = Self::problem(state, mask, lambda, solver);
            if g.pixels().par_iter().zip(b.pixels().par_iter()).all(|(p, q)| p == q) {
                Some(Route::Base)
            } else {
                s.reuse(b, g).map(|_| Route::Reused)
            }
        };
        if let Some(route) = covered(&mut self.lock()) {
            return Ok(route);
        }
        let (dg, d) = solve_direction(b, g, mask, lambda, solver)?;
        let mut state = self.lock();
        // A render may have solved the same direction meanwhile.
        if let Some(route) = covered(&mut state) {
            return Ok(route);
        }
        Self::problem(&mut state, mask, lambda, solver).keep(dg, d);
        Ok(Route::NewDirection)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Option<State>> {
        self.state.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// The state of the problem `(mask, λ, solver)`: a new, empty one when they differ.
    fn problem<'s>(state: &'s mut Option<State>, mask: &Plane, lambda: f32, solver: Solver) -> &'s mut State {
        let same = state.as_ref().is_some_and(|s| {
            s.lambda == lambda
                && s.solver == solver
                && (s.mask.width(), s.mask.height()) == (mask.width(), mask.height())
                && s.mask.data().par_iter().zip(mask.data().par_iter()).all(|(p, q)| p == q)
        });
        if !same {
            *state =
                Some(State { mask: mask.clone(), lambda, solver, directions: Vec::new(), gram: Vec::new() });
        }
        state.as_mut().expect("set above")
    }

    /// About how many bytes the memo holds.
    pub fn approx_bytes(&self) -> usize {
        let state = self.lock();
        state.as_ref().map_or(0, |s| {
            let img = s.mask.data().len() * std::mem::size_of::<[f32; 3]>();
            img * 2 * s.directions.len() + s.mask.data().len() * 4
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;
    use crate::poisson::solve_screened_rgb;

    fn field(seed: f32) -> Image {
        Image::from_fn(48, 40, ColourSpace::LinRec709, |x, y| {
            let (x, y) = (x as f32, y as f32);
            [
                0.3 + 0.1 * (x * 0.3 + seed).sin(),
                0.2 + 0.1 * (y * 0.2 - seed).cos(),
                0.25 + 0.05 * ((x + y) * 0.17 * seed).sin(),
            ]
        })
    }

    fn disk() -> Plane {
        Plane::from_vec(
            48,
            40,
            (0..48 * 40)
                .map(|i| ((i % 48) as f32 - 24.0).hypot((i / 48) as f32 - 20.0))
                .map(|r| (r < 15.0) as u8 as f32)
                .collect(),
        )
        .unwrap()
    }

    fn max_rel(a: &Image, b: &Image) -> f32 {
        a.pixels()
            .iter()
            .zip(b.pixels())
            .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs() / q[c].abs().max(0.05)))
            .fold(0.0, f32::max)
    }

    /// g = β b + (1 − β) a*_w (paper Eq. 2).
    fn texture(b: &Image, a: &Image, beta: f32) -> Image {
        Image::from_fn(b.width(), b.height(), b.space, |x, y| {
            let (p, q) = (b.pixels()[y * b.width() + x], a.pixels()[y * b.width() + x]);
            [0, 1, 2].map(|c| beta * p[c] + (1.0 - beta) * q[c])
        })
    }

    #[test]
    fn a_texture_drag_reuses_one_direction_and_matches_fresh_solves() {
        let (b, a) = (field(0.4), field(1.9));
        let mask = disk();
        let solver = Solver::Multigrid { tolerance: 1e-6, max_cycles: 50 };
        let memo = SolveMemo::default();
        let mut routes = Vec::new();
        for beta in [1.0f32, 0.8, 0.6, 0.3, 0.0, 1.2, 0.8] {
            let g = texture(&b, &a, beta);
            let (x, route) = memo.solve(&b, &g, &mask, 0.05, solver).unwrap();
            let (fresh, _) = solve_screened_rgb(&b, &g, &mask, 0.05, solver, None).unwrap();
            assert!(max_rel(&x, &fresh) < 2e-5, "β {beta}: {}", max_rel(&x, &fresh));
            // The first solve of a direction is the pipeline's own answer, bit for bit.
            let correction = solve_correction(&b, &g, &mask, 0.05, solver).unwrap();
            if route == Route::NewDirection {
                assert_eq!(x, correction, "β {beta}");
            } else {
                assert!(max_rel(&x, &correction) < 1e-5, "β {beta}: {}", max_rel(&x, &correction));
            }
            // Outside the mask the answer is b, bit for bit, on every route.
            for (i, m) in mask.data().iter().enumerate() {
                if *m <= 0.5 {
                    assert_eq!(x.pixels()[i], b.pixels()[i]);
                }
            }
            routes.push(route);
        }
        use Route::*;
        assert_eq!(routes, [Base, NewDirection, Reused, Reused, Reused, Reused, Reused]);
    }

    #[test]
    fn learned_directions_make_each_region_drag_a_reuse() {
        let b = field(0.4);
        // Three "regions" pulling towards different examples; one learned direction each.
        let examples = [field(1.9), field(2.7), field(-0.8)];
        let mask = disk();
        let solver = Solver::Multigrid { tolerance: 1e-6, max_cycles: 50 };
        let memo = SolveMemo::default();
        for a in &examples {
            assert_eq!(
                memo.learn(&b, &texture(&b, a, 0.0), &mask, 0.05, solver).unwrap(),
                Route::NewDirection
            );
        }
        // Learning one again, or the base, solves nothing.
        assert_eq!(
            memo.learn(&b, &texture(&b, &examples[0], 0.5), &mask, 0.05, solver).unwrap(),
            Route::Reused
        );
        assert_eq!(memo.learn(&b, &b, &mask, 0.05, solver).unwrap(), Route::Base);
        for (i, a) in examples.iter().enumerate() {
            for beta in [0.9f32, 0.35] {
                let g = texture(&b, a, beta);
                let (x, route) = memo.solve(&b, &g, &mask, 0.05, solver).unwrap();
                assert_eq!(route, Route::Reused, "region {i} β {beta}");
                let fresh = solve_correction(&b, &g, &mask, 0.05, solver).unwrap();
                assert!(max_rel(&x, &fresh) < 1e-5, "region {i} β {beta}: {}", max_rel(&x, &fresh));
            }
        }
        // Two regions' sliders moved at once: the combination of their directions.
        let both =
            combine(&texture(&b, &examples[0], 0.7), 1.0, &difference(&texture(&b, &examples[2], 0.4), &b));
        let (x, route) = memo.solve(&b, &both, &mask, 0.05, solver).unwrap();
        assert_eq!(route, Route::Reused);
        let fresh = solve_correction(&b, &both, &mask, 0.05, solver).unwrap();
        assert!(max_rel(&x, &fresh) < 1e-5, "{}", max_rel(&x, &fresh));
        // A nearly parallel direction (region 1's at another amount) replaces the old
        // one; combinations with it resolve.
        let near = Image::from_fn(b.width(), b.height(), b.space, |x, y| {
            let (p, q) = (b.pixels()[y * b.width() + x], examples[1].pixels()[y * b.width() + x]);
            let k = if x < 3 { 0.9 } else { 1.0 };
            [0, 1, 2].map(|c| p[c] + k * (q[c] - p[c]))
        });
        assert_eq!(memo.learn(&b, &near, &mask, 0.05, solver).unwrap(), Route::NewDirection);
        let near_step = combine(&b, 0.2, &difference(&near, &b));
        let mixed = combine(&near_step, 1.0, &difference(&texture(&b, &examples[2], 0.4), &b));
        let (x, route) = memo.solve(&b, &mixed, &mask, 0.05, solver).unwrap();
        assert_eq!(route, Route::Reused);
        let fresh = solve_correction(&b, &mixed, &mask, 0.05, solver).unwrap();
        assert!(max_rel(&x, &fresh) < 1e-5, "{}", max_rel(&x, &fresh));
        // A fifth direction evicts the oldest (MAX_DIRECTIONS = 4 kept).
        let others = [field(5.0), field(6.5)];
        for a in &others {
            assert_eq!(
                memo.solve(&b, &texture(&b, a, 0.0), &mask, 0.05, solver).unwrap().1,
                Route::NewDirection
            );
        }
        assert_eq!(
            memo.solve(&b, &texture(&b, &examples[0], 0.5), &mask, 0.05, solver).unwrap().1,
            Route::NewDirection
        );
        assert_eq!(
            memo.solve(&b, &texture(&b, &others[1], 0.5), &mask, 0.05, solver).unwrap().1,
            Route::Reused
        );
        // Another Eq. 1 image with the same texture change (a cover change): a reuse.
        let b2 = field(0.9);
        let dg = difference(&texture(&b, &others[1], 0.5), &b);
        let g2 = combine(&b2, 1.0, &dg);
        let (x, route) = memo.solve(&b2, &g2, &mask, 0.05, solver).unwrap();
        assert_eq!(route, Route::Reused);
        let fresh = solve_correction(&b2, &g2, &mask, 0.05, solver).unwrap();
        assert!(max_rel(&x, &fresh) < 1e-5, "{}", max_rel(&x, &fresh));
    }

    #[test]
    fn another_b_mask_or_lambda_solves_again() {
        let (b, a) = (field(0.4), field(1.9));
        let mask = disk();
        let solver = Solver::Multigrid { tolerance: 1e-6, max_cycles: 50 };
        let memo = SolveMemo::default();
        let g = texture(&b, &a, 0.5);
        assert_eq!(memo.solve(&b, &g, &mask, 0.05, solver).unwrap().1, Route::NewDirection);
        assert_eq!(memo.solve(&b, &g, &mask, 0.05, solver).unwrap().1, Route::Reused);
        assert_eq!(memo.solve(&b, &b, &mask, 0.05, solver).unwrap().1, Route::Base);
        assert_eq!(memo.solve(&b, &g, &mask, 0.1, solver).unwrap().1, Route::NewDirection);
        let b2 = field(0.5);
        assert_eq!(memo.solve(&b2, &g, &mask, 0.1, solver).unwrap().1, Route::NewDirection);
        let mut m2 = mask.clone();
        m2.data_mut()[0] = 1.0;
        assert_eq!(memo.solve(&b2, &g, &m2, 0.1, solver).unwrap().1, Route::NewDirection);
        // A change that is not along the stored direction: one more solve, then reuse.
        let g2 = texture(&b2, &a, 0.2);
        assert_eq!(memo.solve(&b2, &g2, &m2, 0.1, solver).unwrap().1, Route::NewDirection);
        let g3 = field(3.0);
        assert_eq!(memo.solve(&b2, &g3, &m2, 0.1, solver).unwrap().1, Route::NewDirection);
        assert!(memo.approx_bytes() > 0);
    }
}
