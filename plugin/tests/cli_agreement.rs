//! Renders of the shared synthetic cases (`../shared/data/synthetic`, skipped with a
//! message when absent) through the built plugin, on the fake host, equal
//! `cosmetic transfer`'s output for the same inputs and settings (max abs ≤ 1e-5).
//! Texture directions are learnt inside each render (`COSMETIC_OFX_LEARN_TEXTURE=sync`),
//! so the second look of a case is the reuse a slider drag gets, deterministically,
//! not a fresh solve.

mod harness;

use cosmetic::colour::ColourSpace;
use cosmetic::io::{read_image, ReadOptions};
use cosmetic::landmarks::{read_landmarks, Origin};
use cosmetic::Image;
use cosmetic_ofx::ffi::*;
use harness::scene::{image_of, FaceScene};
use harness::*;
use std::path::{Path, PathBuf};

fn synthetic() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/synthetic");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent (the shared data sits beside the checkout in CI)", p.display());
        None
    }
}

fn max_abs(a: &Image, b: &Image) -> f32 {
    assert_eq!(a.dimensions(), b.dimensions());
    a.pixels()
        .iter()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()))
        .fold(0.0, f32::max)
}

/// One look: CLI flags and the same values as plugin parameters.
struct Look {
    flags: &'static [&'static str],
    params: &'static [(&'static str, f64)],
}

const LOOKS: &[Look] = &[
    // The cases' own settings (case.json: amount 1, texture 1, lips cover 0).
    Look { flags: &["--amount", "1", "--texture", "1", "--cover", "0"], params: &[("lipsCover", 0.0)] },
    // Texture and cover away from their defaults: exercises the Poisson solve.
    Look {
        flags: &["--amount", "0.8", "--texture", "0.5", "--skin-cover", "0.3", "--lips-cover", "0.6"],
        params: &[
            ("skinAmount", 0.8),
            ("eyesAmount", 0.8),
            ("lipsAmount", 0.8),
            ("skinTexture", 0.5),
            ("eyesTexture", 0.5),
            ("lipsTexture", 0.5),
            ("skinCover", 0.3),
            ("eyesCover", 0.0),
            ("lipsCover", 0.6),
        ],
    },
];

#[test]
fn synthetic_cases_render_like_the_cli() {
    let Some(root) = synthetic() else { return };
    // Before any instance exists (read at CreateInstance); the only test in this binary.
    std::env::set_var("COSMETIC_OFX_LEARN_TEXTURE", "sync");
    let mut cases: Vec<PathBuf> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("B.exr").is_file())
        .collect();
    cases.sort();
    assert!(!cases.is_empty(), "no cases in {}", root.display());
    let out_dir = temp_dir("cli");
    for (k, case) in cases.iter().enumerate() {
        // Two cases with both looks, the rest with the first (CI time).
        let looks = if k < 2 { LOOKS } else { &LOOKS[..1] };
        let read = |n: &str| read_image(&case.join(n), &ReadOptions::default()).unwrap();
        let (a, a_star, b) = (read("A.exr"), read("Astar.exr"), read("B.exr"));
        let lm = |n: &str, img: &Image| {
            read_landmarks(&case.join(n), Origin::ZeroBased, Some(img.dimensions())).unwrap()
        };
        let (la, lb) = (lm("A.pts", &a), lm("B.pts", &b));
        // Source placed off the origin: the plugin maps landmarks by the Source's RoD.
        let scene =
            FaceScene::new(kOfxImageEffectContextGeneral, (&b, &lb), Some((&a, &a_star, &la)), (64, -32));
        for (j, look) in looks.iter().enumerate() {
            let out = out_dir.0.join(format!("{k}-{j}.exr"));
            let case_s = |n: &str| case.join(n).to_str().unwrap().to_string();
            let mut args: Vec<String> =
                ["cosmetic", "transfer", "--before"].iter().map(|s| s.to_string()).collect();
            args.extend([
                case_s("A.exr"),
                "--after".into(),
                case_s("Astar.exr"),
                "--target".into(),
                case_s("B.exr"),
                "--before-landmarks".into(),
                case_s("A.pts"),
                "--target-landmarks".into(),
                case_s("B.pts"),
                "-o".into(),
                out.to_str().unwrap().into(),
            ]);
            args.extend(look.flags.iter().map(|s| s.to_string()));
            assert_eq!(cosmetic::cli::run(args.clone()), 0, "{args:?}");
            let want = read_image(&out, &ReadOptions::default()).unwrap();

            for (id, v) in look.params {
                scene.inst.set_param(id, Value::Double(*v));
            }
            scene.render_ok();
            let got = image_of(&scene.output, ColourSpace::LinRec709);
            let d = max_abs(&got, &want);
            eprintln!("{}: look {j}: max |plugin − cli| = {d:.2e}", case.display());
            assert!(d <= 1e-5, "{}: look {j}: max abs {d}", case.display());
        }
        scene.destroy();
    }
}
