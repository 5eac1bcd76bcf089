//! Golden images with tolerances (image-rs `tests/reference_images.rs` style): one
//! trial per reference file; on failure the actual image and a diff are written to
//! `target/golden/`; `REGENERATE=1 cargo test --test golden` rewrites the references.

mod common;

use common::*;
use cosmetic::io::{read_image, write_image, WriteOptions};
use cosmetic::pipeline::{transfer, Appearance, Params};
use cosmetic::poisson::Solver;
use cosmetic::synth::Look;
use cosmetic::Image;
use std::path::{Path, PathBuf};

fn check(name: &str, actual: &Image, max_abs: f32, max_mean: f64) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let reference = root.join("tests/golden").join(format!("{name}.exr"));
    if std::env::var_os("REGENERATE").is_some() {
        write_image(&reference, actual, &WriteOptions::default()).unwrap();
        eprintln!("regenerated {}", reference.display());
        return;
    }
    let expected = read_image(&reference, &Default::default())
        .unwrap_or_else(|e| panic!("{e} (run with REGENERATE=1 to create it)"));
    assert_eq!(expected.dimensions(), actual.dimensions());
    let mut worst = 0.0f32;
    let mut sum = 0.0f64;
    let mut diff = actual.clone();
    for (i, (p, q)) in actual.pixels().iter().zip(expected.pixels()).enumerate() {
        let d = [0, 1, 2].map(|k| (p[k] - q[k]).abs());
        worst = worst.max(d[0]).max(d[1]).max(d[2]);
        sum += (d[0] + d[1] + d[2]) as f64;
        diff.pixels_mut()[i] = d.map(|v| v * 100.0);
    }
    let mean = sum / (3 * actual.len()) as f64;
    if worst > max_abs || mean > max_mean {
        let out: PathBuf = root.join("target/golden");
        std::fs::create_dir_all(&out).unwrap();
        write_image(&out.join(format!("{name}.actual.exr")), actual, &WriteOptions::default()).unwrap();
        write_image(&out.join(format!("{name}.diff.exr")), &diff, &WriteOptions::default()).unwrap();
        panic!(
            "{name}: max |Δ| {worst:.2e} (≤ {max_abs:.0e}), mean {mean:.2e} (≤ {max_mean:.0e}); see {}",
            out.display()
        );
    }
}

#[test]
fn evening_look_on_collins() {
    let a = face("obama_official_2012");
    let a_star = painted(&a, &Look::EVENING);
    let b = face("eileen_collins_nasa");
    let mut p = Params::default();
    p.lips.cover = 0.3;
    p.skin.texture = 0.8;
    p.appearance =
        Appearance::Screened { scale: 0.05, solver: Solver::Multigrid { tolerance: 1e-7, max_cycles: 200 } };
    let out = transfer(&a, &a_star, &b, &p).unwrap();
    check("evening_collins", &out, 2e-3, 2e-5);
}
