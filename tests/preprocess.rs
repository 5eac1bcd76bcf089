//! Pre-processing against the synthetic cases' ground truth (`../shared/data/synthetic`,
//! issue 3 "Quality"): the specular mask against the true specular layers, and A's
//! moles, B's moles and the highlight spots in B* with each case's parameters.
//! Skipped with a printed reason when the shared data is absent.

mod common;

use common::*;
use cosmetic::compare::score;
use cosmetic::pipeline::{transfer, Face, Params, TargetFrame};
use cosmetic::prepare::SPECULAR_REPORT_THRESHOLD;
use std::path::Path;

/// Share of a pixel's light that must be specular for the truth to call it a highlight:
/// 0.25, where the pipeline's neutral-share factor is ½ at the default sensitivity 0.5.
const TRUE_SHARE: f32 = 0.25;

fn case_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("case.json")).unwrap()).unwrap()
}

/// IoU of the pipeline's mask (> SPECULAR_REPORT_THRESHOLD) and the true highlights,
/// (a) on the planted highlights' support (where the true layer is > 0: the truth is
/// complete there; elsewhere the photos have their own, unlabelled shine) and (b) over
/// the whole face.
fn iou(face: &Face, truth_layer: &cosmetic::Image) -> (f64, f64) {
    let frame = TargetFrame::new(face, &Params::default()).unwrap();
    let mask = &frame.prepared.specular.as_ref().expect("specular is on by default").mask;
    let region = &frame.masks.face;
    let (mut i_near, mut u_near, mut i_all, mut u_all) = (0usize, 0usize, 0usize, 0usize);
    for (idx, (p, s)) in face.image.pixels().iter().zip(truth_layer.pixels()).enumerate() {
        if region.data()[idx] <= 0.5 {
            continue;
        }
        let total: f32 = p.iter().sum();
        let truth = total > 0.0 && s.iter().sum::<f32>() / total >= TRUE_SHARE;
        let ours = mask.data()[idx] > SPECULAR_REPORT_THRESHOLD;
        let near = s.iter().sum::<f32>() > 0.0;
        if truth && ours {
            i_all += 1;
            i_near += near as usize;
        }
        if truth || ours {
            u_all += 1;
            u_near += near as usize;
        }
    }
    let r = |i: usize, u: usize| if u == 0 { 1.0 } else { i as f64 / u as f64 };
    (r(i_near, u_near), r(i_all, u_all))
}

/// Issue 3's goal, not met yet: measured IoU near the planted highlights 0.006–0.49
/// (c06 A 0.006, c02 B 0.034, best c05 B 0.486). Run with `--ignored` as a report.
#[test]
#[ignore = "issue 3 goal (IoU >= 0.7) not met yet: measured 0.006-0.49; run with --ignored as a report"]
fn specular_mask_matches_the_true_layers() {
    let Some(root) = shared_synthetic() else { return };
    let mut worst = 1.0f64;
    for entry in std::fs::read_dir(&root).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.join("spec_A.exr").is_file() {
            continue;
        }
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        for (img, pts, layer) in [("A", "A.pts", "spec_A"), ("B", "B.pts", "spec_B")] {
            let face = load_case_face(&dir, img, pts);
            let layer = load_case_face(&dir, layer, pts).image;
            let (near, all) = iou(&face, &layer);
            eprintln!(
                "{name} {img}: specular IoU near the planted highlights {near:.3}, whole face {all:.3}"
            );
            worst = worst.min(near);
        }
    }
    assert!(worst >= 0.7, "worst IoU {worst:.3} < 0.7");
}

/// B* for a case with its parameters (case.json "params") and the default pre-processing
/// (or with `edit` applied), and its `compare` statistics.
fn run_case(dir: &Path, edit: impl Fn(&mut Params)) -> Vec<(String, f64)> {
    let case = case_json(dir);
    let pr = &case["params"];
    let get = |k: &str, d: f64| pr.get(k).and_then(|v| v.as_f64()).unwrap_or(d) as f32;
    let mut p = Params::default();
    for r in [&mut p.skin, &mut p.eyes, &mut p.lips] {
        r.amount = get("amount", 1.0);
        r.texture = get("texture", 1.0);
    }
    p.lips.cover = get("lips_cover", 0.0);
    p.prep.keep_features = get("keep_features", 1.0);
    edit(&mut p);
    let a = load_case_face(dir, "A", "A.pts");
    let a_star = load_case_face(dir, "Astar", "A.pts");
    let b = load_case_face(dir, "B", "B.pts");
    let truth = load_case_face(dir, "truth", "B.pts");
    let out = transfer(&a, &a_star, &b, &p).unwrap();
    score(&out, &truth.image, &truth.landmarks, Some(&b.image), Some(&case)).unwrap()
}

/// Issue 3's per-case goals where they are met, and the measured values (README table,
/// `scripts/eval_cases.sh`) with a little headroom where they are not, so that a change
/// that loses ground fails. Goals: A's moles on B* (leak) ≤ 1.0, B's moles ≤ 1.5,
/// highlight spots ≤ 1.5 and 3× below `--specular off`, c07's face ≤ 1.0.
#[test]
fn moles_and_highlights_with_each_cases_parameters() {
    let Some(root) = shared_synthetic() else { return };
    // (case, face, leak, bmole, aspec, bspec): upper bounds; NaN = the case has no such spots.
    let n = f64::NAN;
    let bounds = [
        ("c01-natural-clean", 0.45, n, n, n, n),
        ("c02-evening-specular", 1.6, n, n, 0.8, 0.95),
        // c03/c06 (keep_features 0.4): only B's located spots are taken out and re-applied
        // at 0.4 (face 1.578 -> 1.375 and 1.694 -> 1.429; B's moles that the locator
        // covers only partly keep more contrast: bmole 1.754 -> 1.850, 1.614 -> 1.796).
        ("c03-foundation-moles", 1.45, 1.2, 1.95, n, n),
        ("c04-evening-spec-moles", 1.05, 1.0, 1.0, 0.95, 0.7),
        ("c05-natural-specular", 1.1, n, n, 2.9, 1.7),
        ("c06-foundation-all", 1.5, 2.15, 1.9, 3.2, 2.4),
        ("c07-natural-exposure", 1.0, n, n, 1.15, 0.8),
    ];
    for (name, face, leak, bmole, aspec, bspec) in bounds {
        let dir = root.join(name);
        // The defaults: skin features located in A (`remove_features`) and filled.
        let s = run_case(&dir, |p| assert!(p.prep.remove_features));
        let get = |k: &str| s.iter().find(|(n, _)| n == k).map(|v| v.1).unwrap_or(f64::NAN);
        eprintln!(
            "{name}: face {:.3} leak {:.3} bmole {:.3} aspec {:.3} bspec {:.3}",
            get("face_mean"),
            get("leak_mean"),
            get("bmole_mean"),
            get("aspec_mean"),
            get("bspec_mean")
        );
        for (k, bound) in [
            ("face_mean", face),
            ("leak_mean", leak),
            ("bmole_mean", bmole),
            ("aspec_mean", aspec),
            ("bspec_mean", bspec),
        ] {
            if bound.is_nan() {
                assert!(get(k).is_nan(), "{name}: unexpected {k}");
            } else {
                assert!(get(k) <= bound, "{name}: {k} {:.3} > {bound}", get(k));
            }
        }
    }
}
