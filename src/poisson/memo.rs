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
//! [`SolveMemo`] keeps the first full solve (`b`, `g₀`, `x₀`) and the last direction
//! solved (`Δg₁`, `d₁ = S(0, Δg₁)`). For a new `g` with the same `b`, mask, λ and solver:
//! `Δg = g − g₀`; zero gives `x₀`; a multiple `k` of `Δg₁` (to 1e-6 of `‖g‖`) gives
//! `x₀ + k d₁`; anything else solves `S(0, Δg)` once and keeps it as the direction.
//! Combinations never chain (always from `x₀`), so errors do not accumulate; each term
//! is solved to the solver's tolerance, so the answer differs from a fresh solve by
//! about that tolerance (tested), not bit for bit. Other `b`, mask, λ or solver: a
//! full solve, which becomes the new base.

use super::{solve_screened_rgb, Solver};
use crate::error::Result;
use crate::image::{Image, Plane};
use rayon::prelude::*;
use std::sync::Mutex;

/// How close `Δg` must be to a multiple of the stored direction: the remainder's norm
/// relative to `‖g‖`. `g` is formed in f32, so `Δg` of a pure slider move carries
/// rounding noise of ~1e-7 `‖g‖`, which can be 1e-5 of a small `‖Δg‖`; a remainder
/// below 1e-6 `‖g‖` changes `x` by about the solver's own tolerance.
const PARALLEL: f64 = 1e-6;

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
    b: Image,
    mask: Plane,
    lambda: f32,
    solver: Solver,
    g0: Image,
    x0: Image,
    /// (Δg₁, S(0, Δg₁)).
    direction: Option<(Image, Image)>,
}

/// Where a solve came from (for tests and diagnostics).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    /// A full solve (a new base).
    Full,
    /// The base itself (g unchanged).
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

/// With `u = g − g₀` (not formed): `(⟨u, v⟩, ⟨v, v⟩, ⟨u, u⟩, ⟨g, g⟩)` over all
/// channels, f64, in one parallel pass (`v` absent: zeros).
fn dots(g: &Image, g0: &Image, v: Option<&Image>) -> (f64, f64, f64, f64) {
    let term = |a: &[f32; 3], b: &[f32; 3], q: Option<&[f32; 3]>| {
        let mut s = (0.0, 0.0, 0.0, 0.0);
        for c in 0..3 {
            let x = f64::from(a[c] - b[c]);
            let y = q.map_or(0.0, |q| f64::from(q[c]));
            s.0 += x * y;
            s.1 += y * y;
            s.2 += x * x;
            s.3 += f64::from(a[c]) * f64::from(a[c]);
        }
        s
    };
    let add = |p: (f64, f64, f64, f64), q: (f64, f64, f64, f64)| (p.0 + q.0, p.1 + q.1, p.2 + q.2, p.3 + q.3);
    let pairs = g.pixels().par_iter().zip(g0.pixels().par_iter());
    match v {
        Some(v) => pairs
            .zip(v.pixels().par_iter())
            .map(|((a, b), q)| term(a, b, Some(q)))
            .reduce(|| (0.0, 0.0, 0.0, 0.0), add),
        None => pairs.map(|(a, b)| term(a, b, None)).reduce(|| (0.0, 0.0, 0.0, 0.0), add),
    }
}

impl SolveMemo {
    /// `S(b, g)` on `mask` (as [`solve_screened_rgb`] with no start image), reusing the
    /// memo where linearity allows (module docs).
    pub fn solve(
        &self,
        b: &Image,
        g: &Image,
        mask: &Plane,
        lambda: f32,
        solver: Solver,
    ) -> Result<(Image, Route)> {
        let mut state = self.state.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let same = state.as_ref().is_some_and(|s| {
            s.lambda == lambda
                && s.solver == solver
                && (s.mask.width(), s.mask.height()) == (mask.width(), mask.height())
                && s.mask.data().par_iter().zip(mask.data().par_iter()).all(|(p, q)| p == q)
                && s.b.pixels().len() == b.pixels().len()
                && s.b.pixels().par_iter().zip(b.pixels().par_iter()).all(|(p, q)| p == q)
        });
        let Some(s) = state.as_mut().filter(|_| same) else {
            let (x, _) = solve_screened_rgb(b, g, mask, lambda, solver, None)?;
            *state = Some(State {
                b: b.clone(),
                mask: mask.clone(),
                lambda,
                solver,
                g0: g.clone(),
                x0: x.clone(),
                direction: None,
            });
            return Ok((x, Route::Full));
        };
        let (uv, vv, uu, gg) = dots(g, &s.g0, s.direction.as_ref().map(|(dg1, _)| dg1));
        if uu == 0.0 {
            return Ok((s.x0.clone(), Route::Base));
        }
        if let (Some((_, d1)), true) = (&s.direction, vv > 0.0) {
            let k = uv / vv;
            // ‖Δg − k Δg₁‖² = ‖Δg‖² − k ⟨Δg, Δg₁⟩ at the least-squares k.
            let off = (uu - k * uv).max(0.0);
            if off <= PARALLEL * PARALLEL * gg {
                return Ok((combine(&s.x0, k, d1), Route::Reused));
            }
        }
        let dg = difference(g, &s.g0);
        let zero = Image::from_fn(b.width(), b.height(), b.space, |_, _| [0.0; 3]);
        let (d, _) = solve_screened_rgb(&zero, &dg, mask, lambda, solver, None)?;
        let x = combine(&s.x0, 1.0, &d);
        s.direction = Some((dg, d));
        Ok((x, Route::NewDirection))
    }

    /// About how many bytes the memo holds.
    pub fn approx_bytes(&self) -> usize {
        let state = self.state.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        state.as_ref().map_or(0, |s| {
            let img = s.b.len() * std::mem::size_of::<[f32; 3]>();
            img * (3 + 2 * usize::from(s.direction.is_some())) + s.mask.data().len() * 4
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;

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
            // Outside the mask the answer is b, bit for bit, on every route.
            for (i, m) in mask.data().iter().enumerate() {
                if *m <= 0.5 {
                    assert_eq!(x.pixels()[i], b.pixels()[i]);
                }
            }
            routes.push(route);
        }
        use Route::*;
        assert_eq!(routes, [Full, NewDirection, Reused, Reused, Reused, Reused, Reused]);
    }

    #[test]
    fn another_b_mask_or_lambda_solves_again() {
        let (b, a) = (field(0.4), field(1.9));
        let mask = disk();
        let solver = Solver::Multigrid { tolerance: 1e-6, max_cycles: 50 };
        let memo = SolveMemo::default();
        let g = texture(&b, &a, 0.5);
        assert_eq!(memo.solve(&b, &g, &mask, 0.05, solver).unwrap().1, Route::Full);
        assert_eq!(memo.solve(&b, &g, &mask, 0.05, solver).unwrap().1, Route::Base);
        assert_eq!(memo.solve(&b, &g, &mask, 0.1, solver).unwrap().1, Route::Full);
        let b2 = field(0.5);
        assert_eq!(memo.solve(&b2, &g, &mask, 0.1, solver).unwrap().1, Route::Full);
        let mut m2 = mask.clone();
        m2.data_mut()[0] = 1.0;
        assert_eq!(memo.solve(&b2, &g, &m2, 0.1, solver).unwrap().1, Route::Full);
        // A change that is not along the stored direction: one more solve, then reuse.
        let g2 = texture(&b2, &a, 0.2);
        assert_eq!(memo.solve(&b2, &g2, &m2, 0.1, solver).unwrap().1, Route::NewDirection);
        let g3 = field(3.0);
        assert_eq!(memo.solve(&b2, &g3, &m2, 0.1, solver).unwrap().1, Route::NewDirection);
        assert!(memo.approx_bytes() > 0);
    }
}
