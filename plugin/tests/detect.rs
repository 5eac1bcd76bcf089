//! Host-loader test of detection in the plugin (feature `detect`): clips without
//! landmark files get detected landmarks, the render equals the core's transfer with
//! the core's detections and is close to the one with the given landmark files,
//! slider re-renders reuse the detections, and a missing model or a face-less image is
//! an error status with a persistent message.
#![cfg(feature = "detect")]

mod harness;

use cosmetic::colour::ColourSpace;
use cosmetic::detect::{choose, models, Detector};
use cosmetic::landmarks::{read_landmarks, Landmarks, Origin};
use cosmetic::Image;
use cosmetic_ofx::ffi::*;
use cosmetic_ofx::process::{process, Example, Face, Inputs};
use harness::scene::{buffer_of, image_of, FaceScene};
use harness::*;
use std::path::Path;

/// A test face (PNG, sRGB) as scene-linear, and its landmarks.
fn test_face(name: &str) -> (Image, Landmarks) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data");
    let img = cosmetic::io::read_image(&dir.join(format!("{name}.png")), &Default::default()).unwrap();
    let lm = read_landmarks(&dir.join(format!("{name}.pts")), Origin::ZeroBased, None).unwrap();
    (cosmetic::colour::converted(&img, ColourSpace::LinRec709), lm)
}

const LANDMARK_PARAMS: [&str; 3] = ["sourceLandmarks", "beforeLandmarks", "afterLandmarks"];

/// Sets `COSMETIC_MODELS` (this test file is one test, so no other thread reads it).
fn set_models(dir: &Path) {
    std::env::set_var(models::ENV_VAR, dir);
}

/// Mean absolute difference over the RGB of the pixels in `[lo, hi]`.
fn mean_diff(a: &Image, b: &Image, lo: glam::Vec2, hi: glam::Vec2) -> f64 {
    let (mut s, mut n) = (0.0f64, 0usize);
    for y in lo.y as usize..=hi.y as usize {
        for x in lo.x as usize..=hi.x as usize {
            let (p, q) = (a.get(x, y), b.get(x, y));
            s += (0..3).map(|c| (p[c] - q[c]).abs() as f64).sum::<f64>();
            n += 3;
        }
    }
    s / n as f64
}

#[test]
fn clips_without_landmark_files_are_detected() {
    let dir = models::models_dir(None);
    if ![models::DETECTOR, models::MESH].iter().all(|m| dir.join(m.name).is_file()) {
        eprintln!("skipped: face models not in {} (run `bash scripts/fetch-models.sh`)", dir.display());
        return;
    }
    let (b_img, b_lm) = test_face("obama_congress_2009");
    let (a_img, a_lm) = test_face("obama_official_2012");
    let a_star = cosmetic::synth::paint(&a_img, &a_lm, &cosmetic::synth::Look::EVENING).unwrap();
    let scene = FaceScene::new(
        kOfxImageEffectContextGeneral,
        (&b_img, &b_lm),
        Some((&a_img, &a_star, &a_lm)),
        (0, 0),
    );
    // The landmark files FaceScene wrote and set.
    let file = |f: &str| Value::string(scene.dir.0.join(f).to_str().unwrap());
    let given_files = [file("source.pts"), file("example.pts"), file("example.pts")];

    // No landmark files: every clip detected.
    for p in LANDMARK_PARAMS {
        scene.inst.set_param(p, Value::string(""));
    }
    let (st, msg) = scene.render();
    assert_eq!(st, kOfxStatOK, "{msg:?}");
    let detected = image_of(&scene.output, ColourSpace::LinRec709);

    // A slider re-render with the models gone: the detections are reused, so it renders.
    let empty = temp_dir("no-models");
    set_models(&empty.0);
    scene.inst.set_param("skinAmount", Value::Double(0.6));
    let (st, msg) = scene.render();
    assert_eq!(st, kOfxStatOK, "re-render must not detect again: {msg:?}");
    scene.inst.set_param("skinAmount", Value::Double(1.0));

    // A new Source image needs a detection: the missing model is an error with a message.
    let shifted =
        Image::from_fn(b_img.width(), b_img.height(), b_img.space, |x, y| b_img.get(x.saturating_sub(2), y));
    let source = scene.inst.clip("Source").unwrap();
    source.set_image(None, ClipImage::float(buffer_of(&shifted, 0, 0, false), false));
    let (st, msg) = scene.render();
    assert_eq!(st, kOfxStatFailed);
    let msg = msg.expect("a persistent message");
    assert!(msg.contains("face model not found") && msg.contains("sourceLandmarks"), "{msg}");
    set_models(&dir);

    // A face-less Source: an error naming the clip and the parameter.
    let flat = Image::from_fn(b_img.width(), b_img.height(), b_img.space, |_, _| [0.2, 0.18, 0.15]);
    source.set_image(None, ClipImage::float(buffer_of(&flat, 0, 0, false), false));
    let (st, msg) = scene.render();
    assert_eq!(st, kOfxStatFailed);
    let msg = msg.expect("a persistent message");
    assert!(msg.contains("no face found") && msg.contains("Source Landmarks"), "{msg}");

    // The given landmark files: the reference render.
    source.set_image(None, ClipImage::float(scene.source.clone(), false));
    for (p, v) in LANDMARK_PARAMS.iter().zip(given_files) {
        scene.inst.set_param(p, v);
    }
    scene.render_ok();
    let given = image_of(&scene.output, ColourSpace::LinRec709);
    scene.destroy();

    // Over the face (the box of B's given points): the make-up the given render puts
    // on, and how far the detected render is from it. Detected and dlib points differ
    // by ~3 % of the IOD, which moves the region edges.
    let lo = b_lm.points().iter().fold(glam::Vec2::splat(f32::MAX), |m, p| m.min(*p));
    let hi = b_lm.points().iter().fold(glam::Vec2::splat(f32::MIN), |m, p| m.max(*p));
    let (change, diff) = (mean_diff(&given, &b_img, lo, hi), mean_diff(&given, &detected, lo, hi));
    eprintln!("face box: mean |given − B| {change:.5}, mean |given − detected| {diff:.5}");
    assert!(change > 0.005, "the make-up changed the face ({change})");
    assert!(diff < 0.35 * change, "detected render near the given one ({diff} vs {change})");

    // Exactly the core's transfer with the core's detections on the same pixels (the
    // plugin reads RGBA, so with alpha 1): the detected points are in the right grids.
    let det = Detector::load(&dir).unwrap();
    let fit = |img: &Image| {
        let mut i = img.clone();
        i.set_alpha(Some(vec![1.0; img.width() * img.height()])).unwrap();
        choose(det.faces(&i).unwrap(), Some(0), Path::new("face")).unwrap().landmarks()
    };
    let (la, lb) = (fit(&a_img), fit(&b_img));
    let face = |image: &Image| Face { image: image.clone(), landmarks: la.clone() };
    let example = Example::Warped { before: face(&a_img), after: face(&a_star), source_landmarks: lb };
    let inputs = Inputs { source: b_img.clone(), example, params: cosmetic_ofx::params::Values::defaults() };
    let want = process(&inputs, &cosmetic_ofx::cache::StageCache::with_budget(0)).unwrap();
    let worst = want
        .pixels()
        .iter()
        .zip(detected.pixels())
        .flat_map(|(w, d)| (0..3).map(move |c| (w[c] - d[c]).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst <= 1e-5, "plugin with detection vs the core with the same detections: max {worst}");
}
