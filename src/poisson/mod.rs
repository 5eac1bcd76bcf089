//! Appearance correction (paper §3.3, Eq. 2) as a screened Poisson problem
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
//! METHOD-PLACEHOLDER

mod multigrid;

use crate::error::{Error, Result};
use crate::image::{Image, Plane};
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

impl Default for Solver {
    /// Multigrid to a relative residual of 1e-6 (pyamg's tolerance in the peers), at
    /// most 50 cycles.
    fn default() -> Self {
        Solver::Multigrid { tolerance: 1e-6, max_cycles: 50 }
    }
}

/// What a solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveStats {
    /// Multigrid: preconditioned CG iterations (one V-cycle each); Gauss–Seidel: sweeps.
    pub iterations: usize,
    /// `‖rhs − A x‖/‖rhs‖` of the returned (f32) `x`, recomputed in f64 by
    /// [`relative_residual`]; 0 when there is nothing to solve.
    pub relative_residual: f64,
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
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (usize::MAX, 0, usize::MAX, 0);
    for y in 0..h {
        for x in 0..w {
            if is_masked(m[y * w + x]) {
                xmin = xmin.min(x);
                xmax = xmax.max(x);
                ymin = ymin.min(y);
                ymax = ymax.max(y);
            }
        }
    }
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

/// The 4-neighbours of (x, y) inside a `w`×`h` image.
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
fn rhs_at(b: &Plane, g: &Plane, mask: &Plane, lambda: f64, x: usize, y: usize) -> f64 {
    let (w, h) = (b.width(), b.height());
    let mut s = lambda * f64::from(b.get(x, y));
    for (qx, qy) in neighbours(x, y, w, h) {
        s += f64::from(g.get(x, y)) - f64::from(g.get(qx, qy));
        if !is_masked(mask.get(qx, qy)) {
            s += f64::from(b.get(qx, qy));
        }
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
                let mut ax = lam * f64::from(x.get(xx, y));
                for (qx, qy) in neighbours(xx, y, w, h) {
                    ax += f64::from(x.get(xx, y));
                    if is_masked(mask.get(qx, qy)) {
                        ax -= f64::from(x.get(qx, qy));
                    }
                }
                num += (rhs - ax) * (rhs - ax);
                den += rhs * rhs;
            }
            (num, den)
        })
        .collect::<Vec<(f64, f64)>>()
        .iter()
        .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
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
        if let Some(p) = p {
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
    Grid {
        crop: Crop,
        hierarchy: Option<Hierarchy>,
        fine: Option<Level>,
    },
}

fn prepare(mask: &Plane, lambda: f32, solver: Solver) -> Prepared {
    let Some(crop) = crop_of(mask) else { return Prepared::Empty };
    if lambda == 0.0 && crop.w == mask.width() && crop.h == mask.height() && crop.active.iter().all(|&a| a) {
        return Prepared::Singular;
    }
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
        Prepared::Empty => return (out, SolveStats { iterations: 0, relative_residual: 0.0 }),
        Prepared::Singular => {
            let n = b.data().len() as f64;
            let c =
                b.data().iter().zip(g.data()).map(|(&b, &g)| f64::from(b) - f64::from(g)).sum::<f64>() / n;
            // x = g + mean(b − g) (see `Prepared::Singular`).
            for (o, &gv) in out.data_mut().iter_mut().zip(g.data()) {
                *o = (f64::from(gv) + c) as f32;
            }
            let rr = relative_residual(&out, b, g, mask, lambda);
            return (out, SolveStats { iterations: 0, relative_residual: rr });
        }
        Prepared::Grid { crop, hierarchy, fine } => (crop, hierarchy, fine),
    };
    let (cw, ch) = (crop.w, crop.h);
    let lam = f64::from(lambda);
    // Right-hand side on the crop (0 at non-unknowns), computed in f64, stored f32.
    let mut f = vec![0.0f32; cw * ch];
    f.par_chunks_mut(cw).enumerate().for_each(|(y, row)| {
        for (x, v) in row.iter_mut().enumerate() {
            if crop.active[y * cw + x] {
                *v = rhs_at(b, g, mask, lam, crop.x0 + x, crop.y0 + y) as f32;
            }
        }
    });
    // Start: `init` (paper: the Eq. 1 image) or b, on the unknowns.
    let start = init.unwrap_or(b);
    let mut x = vec![0.0f32; cw * ch];
    for y in 0..ch {
        for xx in 0..cw {
            if crop.active[y * cw + xx] {
                x[y * cw + xx] = start.get(crop.x0 + xx, crop.y0 + y);
            }
        }
    }
    let iterations = match (solver, hierarchy, fine) {
        (Solver::Multigrid { tolerance, max_cycles }, Some(h), _) => {
            multigrid::pcg(h, &f, &mut x, f64::from(tolerance), max_cycles)
        }
        (Solver::GaussSeidel { iterations }, _, Some(lv)) => {
            multigrid::gauss_seidel(lv, &f, &mut x, iterations);
            iterations
        }
        _ => unreachable!("prepare() builds what the solver needs"),
    };
    let w = b.width();
    let od = out.data_mut();
    for y in 0..ch {
        for xx in 0..cw {
            if crop.active[y * cw + xx] {
                od[(crop.y0 + y) * w + crop.x0 + xx] = x[y * cw + xx];
            }
        }
    }
    let rr = relative_residual(&out, b, g, mask, lambda);
    (out, SolveStats { iterations, relative_residual: rr })
}

/// Solves paper Eq. 2 (as the screened Poisson problem of the module header) for one
/// channel. `b` = the Eq. 1 image (Dirichlet values and screening target), `g` = the
/// guidance whose gradients are wanted (DESIGN.md: `β b + (1 − β) a*_w`), `mask` > 0.5
/// = unknowns. `init` is the start for Gauss–Seidel (default `b`); multigrid also starts
/// there but converges to the same answer within its tolerance. Pixels outside the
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
    if g.dimensions() != b.dimensions() || init.is_some_and(|i| i.dimensions() != b.dimensions()) {
        return Err(Error::parameter(format!(
            "poisson: image sizes differ: b {:?}, g {:?}{}",
            b.dimensions(),
            g.dimensions(),
            init.map_or(String::new(), |i| format!(", init {:?}", i.dimensions()))
        )));
    }
    let bc: Vec<Plane> = (0..3).map(|c| b.channel(c)).collect();
    let gc: Vec<Plane> = (0..3).map(|c| g.channel(c)).collect();
    let ic: Option<Vec<Plane>> = init.map(|i| (0..3).map(|c| i.channel(c)).collect());
    for c in 0..3 {
        validate(&bc[c], &gc[c], mask, lambda, ic.as_ref().map(|v| &v[c]))?;
    }
    validate_solver(solver)?;
    let prep = prepare(mask, lambda, solver);
    let results: Vec<(Plane, SolveStats)> = (0..3)
        .into_par_iter()
        .map(|c| solve_prepared(&prep, &bc[c], &gc[c], mask, lambda, solver, ic.as_ref().map(|v| &v[c])))
        .collect();
    let mut out = b.clone();
    let mut stats = [SolveStats { iterations: 0, relative_residual: 0.0 }; 3];
    for (c, (p, s)) in results.into_iter().enumerate() {
        out.set_channel(c, &p);
        stats[c] = s;
    }
    Ok((out, stats))
}

#[cfg(test)]
mod tests;
