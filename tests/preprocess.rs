//! Pre-processing against the synthetic cases' ground truth (`../shared/data/synthetic`,
//! issue 3 "Quality"): the specular mask against the true specular layers, and A's
//! moles, B's moles and the highlight spots in B* with each case's parameters.
//! Skipped with a printed reason when the shared data is absent.

mod common;

use common::*;
use cosmetic::compare::score;
use cosmetic::image::Plane;
use cosmetic::pipeline::{transfer, Face, Params, TargetFrame};
use cosmetic::prepare::SPECULAR_REPORT_THRESHOLD;
use cosmetic::specular::specular_mask;
use std::path::Path;

/// Share of a pixel's light that must be specular for the truth to call it a highlight:
/// 0.25, where the pipeline's neutral-share factor is ½ at the default sensitivity 0.5.
const TRUE_SHARE: f32 = 0.25;

fn case_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("case.json")).unwrap()).unwrap()
}

/// IoU of the pipeline's mask (> SPECULAR_REPORT_THRESHOLD) and the true highlights,
/// (a) on the planted highlights' support (where the true layer is > 0) and (b) over
/// the whole face. The truth calls everything of the photo itself diffuse, also inside
/// (a): [`Counts::fp_without_layer`] says how much of (a)'s false positives the mask
/// also flags on the photo without the planted layer. That is the photo's own shine,
/// and also pale skin next to redder skin, where the window-percentile diffuse estimate
/// takes the redder colour (c02 B: the lip skin under the red nose; `inspect` writes
/// the estimate as `_local_diffuse`).
fn iou(c: &Counts) -> (f64, f64) {
    let r = |i: usize, u: usize| if u == 0 { 1.0 } else { i as f64 / u as f64 };
    (r(c.tp, c.tp + c.fp + c.fn_), r(c.tp_all, c.union_all))
}

/// Pixel counts on the face behind [`iou`].
struct Counts {
    /// Near the planted highlights (true layer > 0): true positives, false positives
    /// and false negatives.
    tp: usize,
    fp: usize,
    fn_: usize,
    /// Of `fp`, those that the same mask also flags on the photo without the planted
    /// layer (`image − layer`): the photo's own shine or pale skin ([`iou`]).
    fp_without_layer: usize,
    /// Over the whole face: intersection and union.
    tp_all: usize,
    union_all: usize,
    /// Median over the true highlight pixels of the local diffuse estimate's brightness
    /// over the true diffuse's, `ΣD̂ / Σ(I − layer)`: above 1.3 the mask's brightness
    /// test (`ρ = ΣI/ΣD̂`) cannot pass where a highlight adds a quarter of the light.
    diffuse_over_truth: f64,
}

fn counts(face: &Face, truth_layer: &cosmetic::Image) -> Counts {
    let params = Params::default();
    let frame = TargetFrame::new(face, &params).unwrap();
    let split = frame.prepared.specular.as_ref().expect("specular is on by default");
    let region = &frame.masks.face;
    // The mask's input (diffuse + specular; no de-hairing by default) without the planted
    // layer, masked as prepare.rs does (the face without the lips).
    assert!(!params.prep.hair, "the photo-without-the-layer mask assumes no de-hairing");
    let input: Vec<[f32; 3]> = split
        .diffuse
        .pixels()
        .iter()
        .zip(split.specular.pixels())
        .map(|(d, s)| [d[0] + s[0], d[1] + s[1], d[2] + s[2]])
        .collect();
    let (w, h) = face.image.dimensions();
    let base: Vec<[f32; 3]> = input
        .iter()
        .zip(truth_layer.pixels())
        .map(|(i, l)| [i[0] - l[0], i[1] - l[1], i[2] - l[2]])
        .collect();
    let base = cosmetic::Image::from_rgb(w, h, base, frame.b.space).unwrap();
    let no_lips = Plane::from_vec(
        w,
        h,
        region.data().iter().zip(frame.masks.lips.data()).map(|(f, l)| f * (1.0 - l)).collect(),
    )
    .unwrap();
    let own = specular_mask(&base, &no_lips, params.prep.specular.unwrap()).mask;
    let mut c = Counts {
        tp: 0,
        fp: 0,
        fn_: 0,
        fp_without_layer: 0,
        tp_all: 0,
        union_all: 0,
        diffuse_over_truth: f64::NAN,
    };
    let mut ratios = Vec::new();
    for (idx, (p, s)) in input.iter().zip(truth_layer.pixels()).enumerate() {
        if region.data()[idx] <= 0.5 {
            continue;
        }
        let (total, layer): (f32, f32) = (p.iter().sum(), s.iter().sum());
        let truth = total > 0.0 && layer / total >= TRUE_SHARE;
        let ours = split.mask.data()[idx] > SPECULAR_REPORT_THRESHOLD;
        if truth {
            let d: f32 = split.local_diffuse.pixels()[idx].iter().sum();
            ratios.push(d as f64 / (total - layer) as f64);
        }
        c.tp_all += (truth && ours) as usize;
        c.union_all += (truth || ours) as usize;
        if layer > 0.0 {
            c.tp += (truth && ours) as usize;
            c.fn_ += (truth && !ours) as usize;
            if ours && !truth {
                c.fp += 1;
                c.fp_without_layer += (own.data()[idx] > SPECULAR_REPORT_THRESHOLD) as usize;
            }
        }
    }
    if !ratios.is_empty() {
        ratios.sort_by(f64::total_cmp);
        c.diffuse_over_truth = ratios[ratios.len() / 2];
    }
    c
}

/// Issue 3's goal, not met yet: measured IoU near the planted highlights 0.006–0.49
/// (c06 A 0.006, c02 B 0.034, best c05 B 0.486). Run with `--ignored` as a report; it
/// prints TP / FP / FN near the spots, how many FPs the mask also flags on the photo
/// without the planted layer, and how much brighter than the true diffuse the local
/// diffuse estimate is at the true highlights ([`Counts::diffuse_over_truth`]).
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
            let c = counts(&face, &layer);
            let (near, all) = iou(&c);
            eprintln!(
                "{name} {img}: specular IoU near the planted highlights {near:.3}, whole face {all:.3} \
                 (near: TP {} FP {} of which also flagged without the planted layer {}, FN {}; \
                 local diffuse / true diffuse at the true highlights, median {:.3})",
                c.tp, c.fp, c.fp_without_layer, c.fn_, c.diffuse_over_truth
            );
            worst = worst.min(near);
        }
    }
    assert!(worst >= 0.7, "worst IoU {worst:.3} < 0.7");
}

/// B* for a case with its parameters (case.json "params") and the default pre-processing
/// (or with `edit` applied), and its `compare` statistics.
fn run_case(dir: &Path, edit: impl Fn(&mut Params)) -> Vec<(String, f64)> {
    let p = case_params(dir, edit);
    let a = load_case_face(dir, "A", "A.pts");
    let a_star = load_case_face(dir, "Astar", "A.pts");
    let b = load_case_face(dir, "B", "B.pts");
    let truth = load_case_face(dir, "truth", "B.pts");
    let out = transfer(&a, &a_star, &b, &p).unwrap();
    score(&out, &truth.image, &truth.landmarks, Some(&b.image), Some(&case_json(dir))).unwrap()
}

/// The case's parameters (case.json "params") with `edit` applied.
fn case_params(dir: &Path, edit: impl Fn(&mut Params)) -> Params {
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
    p
}

/// B* with the true specular split instead of the mask: the planted layers taken off A,
/// A* (spec_A: the same layer is in both) and B (spec_B), the transfer run with
/// `--specular off`, and spec_B added back — what a perfect mask could give.
fn run_case_true_split(dir: &Path) -> Vec<(String, f64)> {
    let p = case_params(dir, |p| p.prep.specular = None);
    let add = |f: &Face, layer: &cosmetic::Image, k: f32| {
        let mut image = f.image.clone();
        for (i, l) in image.pixels_mut().iter_mut().zip(layer.pixels()) {
            *i = [i[0] + k * l[0], i[1] + k * l[1], i[2] + k * l[2]];
        }
        Face { image, landmarks: f.landmarks.clone() }
    };
    let (spec_a, spec_b) =
        (load_case_face(dir, "spec_A", "A.pts").image, load_case_face(dir, "spec_B", "B.pts").image);
    let a = add(&load_case_face(dir, "A", "A.pts"), &spec_a, -1.0);
    let a_star = add(&load_case_face(dir, "Astar", "A.pts"), &spec_a, -1.0);
    let b = load_case_face(dir, "B", "B.pts");
    let truth = load_case_face(dir, "truth", "B.pts");
    let out = transfer(&a, &a_star, &add(&b, &spec_b, -1.0), &p).unwrap();
    let out = add(&Face { image: out, landmarks: b.landmarks.clone() }, &spec_b, 1.0).image;
    score(&out, &truth.image, &truth.landmarks, Some(&b.image), Some(&case_json(dir))).unwrap()
}

/// Report (run with `--ignored`): the highlight spots in B* with the defaults, with
/// `--specular off` and with the true split ([`run_case_true_split`]), per case. Where
/// even the true split misses issue 3's highlight goal (≤ 1.5 and 3× below
/// `--specular off`), no mask can meet it: what is left there is the transfer's own
/// error around the spots (`scripts/spot_rings.py`), not the highlights. Each case has
/// spots on the nose tip, where the cases' truths do not put A's makeup on the same
/// point of B's face (`scripts/landmark_makeup.py`: c05's blush disk covers B's nose
/// tip, not A's).
#[test]
#[ignore = "report: highlight spots with the defaults, --specular off and the true split"]
fn highlight_spots_with_the_true_split() {
    let Some(root) = shared_synthetic() else { return };
    let mut dirs: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|d| d.join("spec_A.exr").is_file() && d.join("spec_B.exr").is_file())
        .collect();
    dirs.sort();
    for dir in dirs {
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        let runs = [
            ("defaults", run_case(&dir, |_| {})),
            ("off", run_case(&dir, |p| p.prep.specular = None)),
            ("true split", run_case_true_split(&dir)),
        ];
        let mut line = format!("{name}:");
        for (label, s) in &runs {
            let get = |k: &str| s.iter().find(|(n, _)| n == k).map(|v| v.1).unwrap_or(f64::NAN);
            let (face, aspec, bspec) = (get("face_mean"), get("aspec_mean"), get("bspec_mean"));
            assert!(face.is_finite() && aspec.is_finite() && bspec.is_finite(), "{name} {label}: {s:?}");
            line += &format!(" {label} face {face:.3} aspec {aspec:.3} bspec {bspec:.3};");
        }
        eprintln!("{line}");
    }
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
        // c03/c06 (keep_features 0.4): B's located compact spots are filled, and put back
        // at opacity 0.4 (src/feature_layer.rs; session 10: bmole 1.850 -> 1.452 and
        // 1.796 -> 1.003, face 1.375 -> 1.314 and 1.429 -> 1.365, leak 1.141 -> 1.192 and
        // 2.088 -> 1.832, c06 aspec / bspec 3.087 / 2.266 -> 3.056 / 2.193); then C
        // low-passed on the skin (transfer::smooth_on_skin, σ 0.02 IOD): c03 face 1.142,
        // leak 1.035, bmole 1.248; c06 1.223, 1.774, 0.807, aspec / bspec 2.952 / 2.119;
        // then the texture scale 0.05 -> 0.03 IOD: c03 1.068, 1.009, 1.254; c06 1.163,
        // 1.504, 0.829, 2.438 / 2.106.
        ("c03-foundation-moles", 1.12, 1.05, 1.5, n, n),
        ("c04-evening-spec-moles", 1.05, 1.0, 1.0, 0.95, 0.7),
        ("c05-natural-specular", 1.1, n, n, 2.9, 1.7),
        ("c06-foundation-all", 1.22, 1.6, 1.5, 2.55, 2.2),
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
