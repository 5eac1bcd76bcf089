//! Runs `cosmetic::matting` on the peers' `.npy` matting inputs and prints one JSON line
//! like `peers/matting.py`, for side-by-side comparisons in one session
//! (`benches/matting_side_by_side.sh`).
//!
//! usage: matting_npy --image I.npy --trimap T.npy [--gt ALPHA.npy] [--out A.npy]
//!                    [--method cf|bayesian] [--eps E | --peer-eps] [--tol T] [--repeat R]
//! image: HxWx3 float32; trimap: HxW float32 (0 background, 1 foreground, between
//! unknown; ours reads ≤ 0.01 / ≥ 0.99 as known, the peers' files hold 0, ½, 1).
//! `seconds` = the fastest of R runs (default 1) of `closed_form_alpha` (α only, as
//! pymatting's `estimate_alpha_cf`) or `bayesian_matte` (α and F together), no I/O.
//! With `--gt`: SAD = Σ|α − gt| over the image (and /1000), MSE over the unknown
//! region (0 < trimap < 1) and over the image, as `matting.py` computes them.
//!
//! ε: ours is in units of the normalised colour (divided by the mean known colour m,
//! so α is exposure invariant; src/matting/mod.rs), pymatting's in raw units. Colours
//! divided by m scale Σ by 1/m², so `--peer-eps` sets ε = 1e-7 / m², pymatting's
//! default ε = 1e-7 on the raw colours: the same system as the peer's.

// The allocator of the `cosmetic` binary (src/main.rs).
#[cfg(feature = "mimalloc")]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

use cosmetic::colour::ColourSpace;
use cosmetic::matting::{bayesian_matte, closed_form_alpha, ClosedFormOptions, MattingOptions};
use cosmetic::{Image, Plane};
use std::path::Path;
use std::time::Instant;

#[path = "../benches/common/npy.rs"]
mod npy;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |k: &str| args.iter().position(|a| a == k).and_then(|i| args.get(i + 1)).cloned();
    let load =
        |p: &str| npy::read_npy(Path::new(p)).unwrap_or_else(|| panic!("cannot read {p} as float32 .npy"));
    let need = |k: &str| get(k).unwrap_or_else(|| panic!("{k} is required"));
    let (shape, data) = load(&need("--image"));
    let (h, w) = (shape[0], shape[1]);
    assert!(shape.len() == 3 && shape[2] >= 3, "--image must be HxWx3, is {shape:?}");
    let c = shape[2];
    let rgb: Vec<[f32; 3]> = data.chunks_exact(c).map(|p| [p[0], p[1], p[2]]).collect();
    let img = Image::from_rgb(w, h, rgb, ColourSpace::LinRec709).expect("HxWx3");
    let (tshape, t) = load(&need("--trimap"));
    assert_eq!(&tshape[..2], &[h, w], "--trimap must be HxW like the image");
    let trimap = Plane::from_vec(w, h, t).expect("HxW");
    let method = get("--method").unwrap_or_else(|| "cf".into());
    let mut cf = ClosedFormOptions::default();
    if let Some(e) = get("--eps") {
        cf.epsilon = e.parse().expect("--eps");
    }
    if args.iter().any(|a| a == "--peer-eps") {
        // m = mean over channels of the mean known colour (TrimapLabels' scale).
        let (mut sum, mut n) = (0.0f64, 0usize);
        for (p, t) in img.pixels().iter().zip(trimap.data()) {
            if *t <= 0.01 || *t >= 0.99 {
                sum += p.iter().map(|v| f64::from(*v)).sum::<f64>() / 3.0;
                n += 1;
            }
        }
        let m = sum / n.max(1) as f64;
        cf.epsilon = 1e-7 / (m * m);
    }
    if let Some(t) = get("--tol") {
        cf.tolerance = t.parse().expect("--tol");
    }
    let repeat: usize = get("--repeat").map_or(1, |v| v.parse().expect("--repeat"));
    let mut best = f64::INFINITY;
    let mut alpha = None;
    for _ in 0..repeat.max(1) {
        let t0 = Instant::now();
        let a = match method.as_str() {
            "cf" => closed_form_alpha(&img, &trimap, &cf).expect("closed-form matting"),
            "bayesian" => bayesian_matte(&img, &trimap, &MattingOptions::default()).expect("bayesian").alpha,
            m => panic!("--method {m}: cf or bayesian"),
        };
        best = best.min(t0.elapsed().as_secs_f64());
        alpha = Some(a);
    }
    let alpha = alpha.expect("repeat ≥ 1");
    let unknown: Vec<bool> = trimap.data().iter().map(|v| *v > 0.0 && *v < 1.0).collect();
    let mut extra = String::new();
    if let Some(g) = get("--gt") {
        let (_, gt) = load(&g);
        assert_eq!(gt.len(), w * h, "--gt must be HxW");
        let (mut sad, mut se_u, mut se, mut nu) = (0.0f64, 0.0f64, 0.0f64, 0usize);
        for ((a, g), u) in alpha.data().iter().zip(&gt).zip(&unknown) {
            let d = f64::from(*a) - f64::from(*g);
            sad += d.abs();
            se += d * d;
            if *u {
                se_u += d * d;
                nu += 1;
            }
        }
        extra = format!(
            ", \"sad\": {sad:.4}, \"sad_k\": {:.6}, \"mse_unknown\": {:.6e}, \"mse_all\": {:.6e}",
            sad / 1000.0,
            se_u / nu.max(1) as f64,
            se / (w * h) as f64
        );
    }
    if let Some(out) = get("--out") {
        npy::write_npy(Path::new(&out), &[h, w], alpha.data()).expect("--out");
    }
    println!(
        "{{\"peer\": \"rust/matting/{method}\", \"seconds\": {best:.6}, \"method\": \"{method}\", \"H\": {h}, \"W\": {w}, \
         \"unknown_pixels\": {}, \"threads\": {}, \"repeat\": {repeat}{}{extra}}}",
        unknown.iter().filter(|u| **u).count(),
        rayon::current_num_threads(),
        // ε and the CG tolerance are closed-form's parameters only.
        if method == "cf" {
            format!(", \"epsilon\": {:e}, \"tolerance\": {:e}", cf.epsilon, cf.tolerance)
        } else {
            String::new()
        },
    );
}
