//! Runs `cosmetic::poisson` on the peers' `.npy` inputs and prints one JSON line like
//! `peers/poisson.py`, for side-by-side comparisons in one session.
//!
//! usage: poisson_npy --g G.npy --b B.npy [--mask M.npy | --full] [--lam L]
//!                    [--gs N] [--tol T] [--cycles C] [--repeat R] [--ref X.npy] [--out X.npy]
//! `--full` = mask over the whole image (the peers' `screened`). `seconds` = the fastest
//! of R runs of `solve_screened_rgb_in_place` (no I/O; x = b is copied before the timer
//! and the residual is measured afterwards, untimed, as `poisson.py` does; `cpu_seconds_per_run`
//! includes the copy).

// The allocator of the `cosmetic` binary (src/main.rs).
#[cfg(feature = "mimalloc")]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

use cosmetic::colour::ColourSpace;
use cosmetic::poisson::{relative_residual, solve_screened_rgb_in_place, Solver};
use cosmetic::{Image, Plane};
use std::path::Path;

#[path = "../benches/common/npy.rs"]
mod npy;

/// User + system CPU seconds of this process so far (Linux `/proc/self/stat`), to
/// compare variants on a shared, loaded machine where wall time is noisy.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (ticks(11) + ticks(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |k: &str| args.iter().position(|a| a == k).and_then(|i| args.get(i + 1)).cloned();
    let full = args.iter().any(|a| a == "--full");
    let load = |k: &str| {
        let p = get(k).unwrap_or_else(|| panic!("{k} is required"));
        npy::read_npy(Path::new(&p)).unwrap_or_else(|| panic!("cannot read {p} as float32 .npy"))
    };
    let (shape, b) = load("--b");
    let (_, g) = load("--g");
    let (h, w) = (shape[0], shape[1]);
    let img = |d: &[f32]| {
        Image::from_rgb(w, h, d.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(), ColourSpace::LinRec709)
            .expect("HxWx3")
    };
    let (b, g) = (img(&b), img(&g));
    let mask =
        if full { Plane::filled(w, h, 1.0) } else { Plane::from_vec(w, h, load("--mask").1).expect("HxW") };
    let lam: f32 = get("--lam").map_or(if full { 0.05 } else { 0.0 }, |v| v.parse().expect("--lam"));
    let solver = match get("--gs") {
        Some(n) => Solver::GaussSeidel { iterations: n.parse().expect("--gs") },
        None => Solver::Multigrid {
            tolerance: get("--tol").map_or(1e-6, |v| v.parse().expect("--tol")),
            max_cycles: get("--cycles").map_or(50, |v| v.parse().expect("--cycles")),
        },
    };
    let repeat: usize = get("--repeat").map_or(3, |v| v.parse().expect("--repeat"));
    let mut best = f64::INFINITY;
    let mut result = None;
    let cpu0 = cpu_seconds();
    for _ in 0..repeat {
        // x starts as b, copied before the timer as `poisson.py` copies b before its own
        // (its timer covers the solve on the mask's box, not the full-image output).
        let mut x = b.clone();
        let t = std::time::Instant::now();
        let stats = solve_screened_rgb_in_place(&mut x, &g, &mask, lam, solver, None).expect("solve");
        best = best.min(t.elapsed().as_secs_f64());
        result = Some((x, stats));
    }
    let cpu = (cpu_seconds() - cpu0) / repeat as f64;
    let (x, stats) = result.expect("repeat ≥ 1");
    // The independent f64 residual of the formula (module header), per channel.
    let indep: Vec<String> = (0..3)
        .map(|c| {
            let r = relative_residual(&x.channel(c), &b.channel(c), &g.channel(c), &mask, lam);
            format!("{r:.3e}")
        })
        .collect();
    let mut extra = format!(", \"rel_residual_formula\": [{}]", indep.join(", "));
    if let Some(rp) = get("--ref") {
        let (_, r) = npy::read_npy(Path::new(&rp)).expect("--ref");
        let (mut s2, mut mx, mut n) = (0.0f64, 0.0f64, 0usize);
        for (i, p) in x.pixels().iter().enumerate() {
            if mask.data()[i] > 0.5 {
                for c in 0..3 {
                    let d = f64::from(p[c]) - f64::from(r[3 * i + c]);
                    s2 += d * d;
                    mx = mx.max(d.abs());
                    n += 1;
                }
            }
        }
        extra += &format!(", \"rms_vs_ref\": {:.3e}, \"max_vs_ref\": {:.3e}", (s2 / n as f64).sqrt(), mx);
    }
    if let Some(out) = get("--out") {
        let flat: Vec<f32> = x.pixels().iter().flatten().copied().collect();
        npy::write_npy(Path::new(&out), &[h, w, 3], &flat).expect("--out");
    }
    println!(
        "{{\"peer\": \"rust/poisson/{}\", \"seconds\": {best:.6}, \"cpu_seconds_per_run\": {cpu:.3}, \"H\": {h}, \"W\": {w}, \"lam\": {lam}, \
         \"threads\": {}, \"iterations\": {:?}, \"rel_residual\": [{}]{extra}}}",
        if matches!(solver, Solver::GaussSeidel { .. }) { "gs" } else if full { "screened" } else { "mg" },
        rayon::current_num_threads(),
        stats.map(|s| s.iterations),
        // null: a direct (DCT) solve, which reports none; see rel_residual_formula.
        stats.map(|s| s.relative_residual.map_or("null".to_string(), |r| format!("{r:.3e}"))).join(", "),
    );
}
