//! Benchmarks of the appearance-correction solver (`cosmetic::poisson`) on the peers'
//! inputs (`../shared/peers/`, DESIGN.md "Tests and benchmarks").
//!
//! Inputs: `$COSMETIC_PEERS_DATA/poisson/HxW/{g,b,mask}.npy` (default
//! `/tmp/peers-data`, written by `peers/gen_data.py`), so Rust and Python run on the
//! same bytes; if absent they are generated here with the same recipe ("random-but-smooth":
//! bicubically upsampled noise octaves 4, 16, 64, 256 weighted 1/√k, normalised to
//! [0.1, 0.9], plus 1 % white noise; mask = centred disk of radius 0.3·min(H, W)).
//! Before timing, each case prints one `ACCURACY` line: iterations, relative residual,
//! and rms / max difference vs `x_pyamg.npy` / `x_screened.npy` / `x_spsolve.npy` in
//! the same directory when the peers wrote them (`poisson.py --out`).
//!
//! Cases (3 channels each): `dirichlet` = disk mask, λ = 0 (peers' pyamg/spsolve);
//! `screened` = whole image, λ = 0.05 (peers' DCT `screened`; ours routes to the exact
//! DCT solve, `poisson::dct`); `gs100` = 100
//! red-black Gauss–Seidel sweeps on the disk (peers' `gs`). `POISSON_BENCH_SIZES`
//! (e.g. `1024x1024`) restricts the sizes.

use cosmetic::colour::ColourSpace;
use cosmetic::poisson::{solve_screened_rgb, Solver};
use cosmetic::{Image, Plane};
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::PathBuf;

#[path = "common/npy.rs"]
mod npy;
use npy::read_npy;
use std::time::Duration;

fn to_image(w: usize, h: usize, data: &[f32]) -> Image {
    let rgb = data.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    Image::from_rgb(w, h, rgb, ColourSpace::LinRec709).expect("size checked")
}

/// xorshift64* + Box–Muller: a small deterministic normal generator (no extra deps).
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f32 {
        let (u, v) = (self.uniform(), self.uniform());
        ((-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()) as f32
    }
}

/// Keys' cubic (a = −0.75, OpenCV's INTER_CUBIC) weights.
fn cubic(t: f32) -> [f32; 4] {
    let a = -0.75f32;
    let w = |x: f32| {
        let x = x.abs();
        if x <= 1.0 {
            ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0
        } else if x < 2.0 {
            ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a
        } else {
            0.0
        }
    };
    [w(1.0 + t), w(t), w(1.0 - t), w(2.0 - t)]
}

/// The peers' `smooth_field` (gen_data.py) in Rust, one channel-interleaved image.
fn smooth_field(w: usize, h: usize, rng: &mut Rng) -> Vec<f32> {
    let mut out = vec![0.0f32; w * h * 3];
    for k in [4usize, 16, 64, 256] {
        let m = w.max(h) as f64;
        let kh = ((k as f64 * h as f64 / m).round() as usize).max(2);
        let kw = ((k as f64 * w as f64 / m).round() as usize).max(2);
        let lo: Vec<f32> = (0..kh * kw * 3).map(|_| rng.normal()).collect();
        let amp = 1.0 / (k as f32).sqrt();
        let coord = |i: usize, n_out: usize, n_in: usize| {
            let s = (i as f32 + 0.5) * n_in as f32 / n_out as f32 - 0.5;
            let f = s.floor();
            (f as isize, s - f)
        };
        for y in 0..h {
            let (iy, ty) = coord(y, h, kh);
            let wy = cubic(ty);
            for x in 0..w {
                let (ix, tx) = coord(x, w, kw);
                let wx = cubic(tx);
                for c in 0..3 {
                    let mut s = 0.0;
                    for (a, wya) in wy.iter().enumerate() {
                        let yy = (iy + a as isize - 1).clamp(0, kh as isize - 1) as usize;
                        for (b, wxb) in wx.iter().enumerate() {
                            let xx = (ix + b as isize - 1).clamp(0, kw as isize - 1) as usize;
                            s += wya * wxb * lo[(yy * kw + xx) * 3 + c];
                        }
                    }
                    out[(y * w + x) * 3 + c] += amp * s;
                }
            }
        }
    }
    let (lo, hi) = out.iter().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    for v in &mut out {
        *v = (*v - lo) / (hi - lo) * 0.8 + 0.1 + 0.01 * rng.normal();
    }
    out
}

struct Case {
    dir: PathBuf,
    b: Image,
    g: Image,
    disk: Plane,
}

fn load_case(h: usize, w: usize) -> Case {
    let root = std::env::var("COSMETIC_PEERS_DATA").unwrap_or_else(|_| "/tmp/peers-data".into());
    let dir = PathBuf::from(root).join("poisson").join(format!("{h}x{w}"));
    let files = (read_npy(&dir.join("b.npy")), read_npy(&dir.join("g.npy")), read_npy(&dir.join("mask.npy")));
    if let (Some((sb, b)), Some((sg, g)), Some((sm, m))) = files {
        if sb == [h, w, 3] && sg == sb && sm == [h, w] {
            eprintln!("inputs: {}", dir.display());
            let disk = Plane::from_vec(w, h, m).expect("shape checked");
            return Case { dir, b: to_image(w, h, &b), g: to_image(w, h, &g), disk };
        }
    }
    eprintln!("inputs: generated in Rust ({} not found)", dir.display());
    let mut rng = Rng(0x1234_5678_9ABC_DEF1 ^ (h * 31 + w) as u64);
    let g = smooth_field(w, h, &mut rng);
    let b = smooth_field(w, h, &mut rng);
    let r = 0.3 * h.min(w) as f64;
    let disk = Plane::from_fn(w, h, |x, y| {
        let (dy, dx) = (y as f64 - h as f64 / 2.0, x as f64 - w as f64 / 2.0);
        f32::from(u8::from(dy * dy + dx * dx <= r * r))
    });
    Case { dir, b: to_image(w, h, &b), g: to_image(w, h, &g), disk }
}

/// rms and max |x − ref| over the pixels where `sel` holds.
fn diff_vs(x: &Image, refd: &[f32], sel: impl Fn(usize) -> bool) -> (f64, f64) {
    let (mut s2, mut mx, mut n) = (0.0f64, 0.0f64, 0usize);
    for (i, p) in x.pixels().iter().enumerate() {
        if sel(i) {
            for c in 0..3 {
                let d = f64::from(p[c]) - f64::from(refd[i * 3 + c]);
                s2 += d * d;
                mx = mx.max(d.abs());
                n += 1;
            }
        }
    }
    ((s2 / n.max(1) as f64).sqrt(), mx)
}

fn report(name: &str, case: &Case, mask: &Plane, lambda: f32, solver: Solver, refs: &[&str]) {
    let t = std::time::Instant::now();
    let (x, st) = solve_screened_rgb(&case.b, &case.g, mask, lambda, solver, None).expect("valid input");
    let secs = t.elapsed().as_secs_f64();
    let mut line = format!(
        "ACCURACY {name}: {secs:.3} s (untimed run), iterations {:?}, rel. residual {:?}",
        st.map(|s| s.iterations),
        st.map(|s| s.relative_residual.map_or("direct".to_string(), |r| format!("{r:.2e}")))
    );
    for r in refs {
        if let Some((shape, d)) = read_npy(&case.dir.join(format!("x_{r}.npy"))) {
            if shape == [case.b.height(), case.b.width(), 3] {
                let m = mask.data();
                let (rms, mx) = diff_vs(&x, &d, |i| m[i] > 0.5);
                line += &format!(", vs {r}: rms {rms:.2e} max {mx:.2e}");
            }
        }
    }
    eprintln!("{line}");
}

fn bench(c: &mut Criterion) {
    let sizes =
        std::env::var("POISSON_BENCH_SIZES").unwrap_or_else(|_| "1024x1024,2048x2048,2160x4096".into());
    let mg = Solver::default();
    for s in sizes.split(',') {
        let mut it = s.split('x').map(|v| v.trim().parse::<usize>().expect("HxW"));
        let (h, w) = (it.next().expect("H"), it.next().expect("W"));
        let case = load_case(h, w);
        let full = Plane::filled(w, h, 1.0);
        let mut group = c.benchmark_group(format!("poisson/{s}"));
        group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(8));

        report(&format!("dirichlet/{s}"), &case, &case.disk, 0.0, mg, &["spsolve", "pyamg"]);
        group.bench_function("dirichlet", |bch| {
            bch.iter(|| solve_screened_rgb(&case.b, &case.g, &case.disk, 0.0, mg, None).expect("valid"))
        });
        report(&format!("screened/{s}"), &case, &full, 0.05, mg, &["screened"]);
        group.bench_function("screened", |bch| {
            bch.iter(|| solve_screened_rgb(&case.b, &case.g, &full, 0.05, mg, None).expect("valid"))
        });
        let gs = Solver::GaussSeidel { iterations: 100 };
        report(&format!("gs100/{s}"), &case, &case.disk, 0.0, gs, &["spsolve", "pyamg"]);
        group.bench_function("gs100", |bch| {
            bch.iter(|| solve_screened_rgb(&case.b, &case.g, &case.disk, 0.0, gs, None).expect("valid"))
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
