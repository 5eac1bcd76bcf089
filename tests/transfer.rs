//! Properties and quality of the whole transfer (issue: "Tests that must exist").

mod common;

use common::*;
use cosmetic::compare::score;
use cosmetic::pipeline::{transfer, transfer_detailed, Appearance, Face, Params};
use cosmetic::poisson::Solver;
use cosmetic::synth::Look;
use cosmetic::transfer::RegionParams;

fn params(amount: f32, texture: f32, cover: f32) -> Params {
    Params::default().all_regions(RegionParams { amount, texture, cover })
}

fn face_mean(result: &cosmetic::Image, truth: &Face) -> f64 {
    let s = score(result, &truth.image, &truth.landmarks, None, None).unwrap();
    s.iter().find(|(k, _)| k == "face_mean").unwrap().1
}

#[test]
fn transfer_onto_the_example_itself_gives_the_after_image() {
    // Direction: target = A with A's landmarks, γ = 1, ζ = 0, β = 1 ⇒ B* ≈ A* in the face.
    let a = face("obama_official_2012");
    let a_star = painted(&a, &Look::EVENING);
    // Without locating A's skin features: on the example itself they are the target's own,
    // and filling the map over them (the default, so that they never transfer) departs from
    // A*'s ratio there by design (measured: 0.259 with it, over this test's 0.25). The same
    // holds for the map's low-pass on the skin (transfer::smooth_on_skin: A's skin texture
    // in C is, here, the target's own; measured 0.275 with it).
    let mut p = params(1.0, 1.0, 0.0);
    p.prep.remove_features = false;
    p.map.skin_smoothing = 0.0;
    let out = transfer(&a, &a_star, &a, &p).unwrap();
    let de = face_mean(&out, &a_star);
    let untouched = face_mean(&a.image, &a_star);
    assert!(de < 0.25, "mean ΔE00 to A* {de:.3} (A itself is {untouched:.3})");
    assert!(untouched > 2.0, "the look must be visible: {untouched:.3}");
}

#[test]
fn full_cover_paints_the_after_colour() {
    // ζ = 1 on the example itself paints A*'s colour exactly (S = 1 when B = A).
    let a = face("eileen_collins_nasa");
    let a_star = painted(&a, &Look::EVENING);
    // The cover formula alone (pre-processing splits highlights off B and adds them back,
    // which on the example itself is not A*'s own highlight).
    let p = Params { prep: cosmetic::prepare::PrepParams::off(), ..params(1.0, 1.0, 1.0) };
    let out = transfer(&a, &a_star, &a, &p).unwrap();
    let de = face_mean(&out, &a_star);
    assert!(de < 0.25, "mean ΔE00 to A* {de:.3}");
}

#[test]
fn zero_amount_returns_the_target_exactly() {
    let a = face("obama_official_2012");
    let a_star = painted(&a, &Look::EVENING);
    let b = face("biden_blue_room_2010");
    for texture in [1.0, 0.3] {
        let out = transfer(&a, &a_star, &b, &params(0.0, texture, 0.5)).unwrap();
        assert_eq!(out.pixels(), b.image.pixels(), "texture {texture}");
    }
}

#[test]
fn pixels_outside_the_mesh_are_bit_for_bit_the_target() {
    let a = face("obama_official_2012");
    let a_star = painted(&a, &Look::EVENING);
    let b = face("biden_blue_room_2010");
    let d = transfer_detailed(&a, &a_star, &b, &params(1.0, 0.6, 0.2)).unwrap();
    let mut changed_inside = 0;
    for (i, (p, q)) in d.image.pixels().iter().zip(b.image.pixels()).enumerate() {
        if d.amount.data()[i] == 0.0 {
            assert_eq!(p, q, "pixel {i} outside the make-up changed");
        } else if p != q {
            changed_inside += 1;
        }
    }
    assert!(changed_inside > 10_000, "{changed_inside}");
}

#[test]
fn exposure_invariance() {
    let a = face("obama_official_2012");
    let a_star = painted(&a, &Look::EVENING);
    let b = face("biden_blue_room_2010");
    // Exercise the solver too (β < 1), tight tolerance.
    let mut p = params(0.8, 0.7, 0.3);
    p.appearance =
        Appearance::Screened { scale: 0.05, solver: Solver::Multigrid { tolerance: 1e-7, max_cycles: 200 } };
    let base = transfer(&a, &a_star, &b, &p).unwrap();
    // B × 4 ⇒ B* × 4.
    let b4 = Face { image: b.image.scaled(4.0), landmarks: b.landmarks.clone() };
    let out4 = transfer(&a, &a_star, &b4, &p).unwrap();
    let rel = max_rel_diff(&out4, &base.scaled(4.0), 0.02);
    assert!(rel < 1e-4, "B x4: relative difference {rel}");
    // A and A* × 4 ⇒ B* unchanged.
    let a4 = Face { image: a.image.scaled(4.0), landmarks: a.landmarks.clone() };
    let as4 = Face { image: a_star.image.scaled(4.0), landmarks: a_star.landmarks.clone() };
    let out_a4 = transfer(&a4, &as4, &b, &p).unwrap();
    let rel = max_rel_diff(&out_a4, &base, 0.005);
    assert!(rel < 1e-4, "A, A* x4: relative difference {rel}");
}

/// β far from 1 (Eq. 2 extrapolating texture) overshoots next to lashes and the lip line:
/// without the floor (pipeline::no_new_negatives) this case gave 24 550 negative samples,
/// down to −0.50, from a plate with none; β = 0 gave 423.
#[test]
fn the_appearance_correction_makes_no_negative_light() {
    let a = face("obama_official_2012");
    let a_star = painted(&a, &Look::EVENING);
    let b = face("biden_blue_room_2010");
    assert!(b.image.pixels().iter().flatten().all(|v| *v >= 0.0));
    for texture in [4.0, 0.0] {
        let out = transfer(&a, &a_star, &b, &params(1.0, texture, 0.0)).unwrap();
        let min = out.pixels().iter().flatten().copied().fold(f32::INFINITY, f32::min);
        assert!(min >= 0.0, "β = {texture}: min {min}");
    }
}

#[test]
fn hdr_values_are_not_clamped() {
    let a = face("eileen_collins_nasa");
    let a_star = painted(&a, &Look::NATURAL);
    let b = Face { image: a.image.scaled(40.0), landmarks: a.landmarks.clone() };
    let out = transfer(&a, &a_star, &b, &params(1.0, 1.0, 0.0)).unwrap();
    let max = out.pixels().iter().flat_map(|p| p.iter().copied()).fold(0.0f32, f32::max);
    assert!(max > 10.0, "max {max}");
    assert!(out.find_nonfinite().is_none());
}

#[test]
fn paper_gauss_seidel_converges_to_the_screened_solution_as_lambda_vanishes() {
    // The paper's mode is λ = 0 Gauss–Seidel from b*₁; many sweeps approach the λ → 0
    // screened (pure Poisson) solution.
    let a = face("eileen_collins_nasa");
    let a_star = painted(&a, &Look::EVENING);
    let mut p = params(1.0, 0.5, 0.0);
    p.appearance = Appearance::PaperGaussSeidel { iterations: 20000 };
    let gs = transfer(&a, &a_star, &a, &p).unwrap();
    p.appearance =
        Appearance::Screened { scale: 10.0, solver: Solver::Multigrid { tolerance: 1e-7, max_cycles: 300 } };
    let mg = transfer(&a, &a_star, &a, &p).unwrap();
    let diff = gs
        .pixels()
        .iter()
        .zip(mg.pixels())
        .flat_map(|(x, y)| (0..3).map(move |k| (x[k] - y[k]).abs()))
        .fold(0.0f32, f32::max);
    assert!(diff < 2e-3, "max difference {diff}");
}

/// Mean ΔE00 over the face must beat "B unchanged" by a margin on every synthetic case
/// with a known B* (`../shared/data/synthetic`). Bounds are from the measured values
/// (see the README) with a little headroom.
#[test]
fn synthetic_cases_against_ground_truth() {
    let Some(root) = shared_synthetic() else { return };
    let bounds = [
        ("c01-natural-clean", 0.45),
        ("c02-evening-specular", 1.65),
        ("c03-foundation-moles", 1.85),
        ("c04-evening-spec-moles", 1.10),
        ("c05-natural-specular", 1.10),
        ("c06-foundation-all", 1.80),
        ("c07-natural-exposure", 0.40),
    ];
    for (name, bound) in bounds {
        let dir = root.join(name);
        let case: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("case.json")).unwrap()).unwrap();
        let pr = &case["params"];
        let mut p =
            params(pr["amount"].as_f64().unwrap() as f32, pr["texture"].as_f64().unwrap() as f32, 0.0);
        p.lips.cover = pr["lips_cover"].as_f64().unwrap() as f32;
        let a = load_case_face(&dir, "A", "A.pts");
        let a_star = load_case_face(&dir, "Astar", "A.pts");
        let b = load_case_face(&dir, "B", "B.pts");
        let truth = load_case_face(&dir, "truth", "B.pts");
        let out = transfer(&a, &a_star, &b, &p).unwrap();
        let stats = score(&out, &truth.image, &truth.landmarks, Some(&b.image), Some(&case)).unwrap();
        let get = |k: &str| stats.iter().find(|(n, _)| n == k).unwrap().1;
        let (de, untouched) = (get("face_mean"), get("untouched_face_mean"));
        eprintln!("{name}: face ΔE00 {de:.3} (B unchanged {untouched:.3})");
        assert!(de < bound, "{name}: mean ΔE00 {de:.3} ≥ {bound}");
        assert!(de < untouched, "{name}: {de:.3} no better than B unchanged {untouched:.3}");
    }
}

#[test]
fn staged_transfer_refinishes_exactly_like_a_fresh_transfer() {
    use cosmetic::pipeline::{transfer_aligned, Staged};
    let a = face("obama_official_2012");
    let a_star = painted(&a, &Look::EVENING);
    let b = face("biden_blue_room_2010");
    let first = params(1.0, 1.0, 0.0);
    let staged = Staged::warped(&a, &a_star, &b, &first).unwrap();
    for p in [params(0.6, 0.4, 0.3), first.clone(), params(0.0, 1.0, 0.0)] {
        assert!(staged.accepts(&p));
        let fresh = transfer(&a, &a_star, &b, &p).unwrap();
        assert_eq!(staged.finish(&p).unwrap().pixels(), fresh.pixels(), "{p:?}");
    }
    // A pre-processing change needs a new staging, and says so.
    let mut other = first.clone();
    other.prep.specular = Some(1.5);
    assert!(!staged.accepts(&other));
    assert!(staged.finish(&other).is_err());
    // Pre-aligned: A onto itself.
    let aligned = Staged::aligned(&a.image, &a_star.image, &a.image, Some(&a.landmarks), &first).unwrap();
    let p = params(0.5, 0.5, 0.5);
    let fresh = transfer_aligned(&a.image, &a_star.image, &a.image, Some(&a.landmarks), &p).unwrap();
    assert_eq!(aligned.finish(&p).unwrap().pixels(), fresh.pixels());
}
