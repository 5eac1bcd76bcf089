//! Style files in the plugin: the `styleFile` parameter replaces Before/After in the
//! General context and is the example of the Filter context; either way the render
//! equals the core's `Style::apply` (what `cosmetic style apply` runs) on the same
//! Source, and a slider change re-renders from the instance's cache.

mod harness;

use cosmetic::colour::{converted, ColourSpace};
use cosmetic::io::{read_image, ReadOptions};
use cosmetic::landmarks::{read_landmarks, Landmarks, Origin};
use cosmetic::pipeline::Face;
use cosmetic::style::{ExtractOptions, Style};
use cosmetic::Image;
use cosmetic_ofx::ffi::*;
use cosmetic_ofx::params::Values;
use harness::scene::{image_of, FaceScene};
use harness::*;
use std::path::Path;

fn test_face(name: &str) -> (Image, Landmarks) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data");
    let img = read_image(&dir.join(format!("{name}.png")), &ReadOptions::default()).unwrap();
    let img = converted(&img, ColourSpace::LinRec709);
    let lm = read_landmarks(&dir.join(format!("{name}.pts")), Origin::ZeroBased, None).unwrap();
    (img, lm)
}

fn max_abs(a: &Image, b: &Image) -> f32 {
    a.pixels()
        .iter()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()))
        .fold(0.0, f32::max)
}

#[test]
fn style_file_renders_like_style_apply_in_both_contexts() {
    let (a, la) = test_face("obama_official_2012");
    let a_star = cosmetic::synth::paint(&a, &la, &cosmetic::synth::Look::EVENING).unwrap();
    let (b, lb) = test_face("eileen_collins_nasa");
    let opts = ExtractOptions { resolution: 256, ..ExtractOptions::default() };
    let style = Style::extract(
        &Face { image: a.clone(), landmarks: la.clone() },
        &Face { image: a_star.clone(), landmarks: la.clone() },
        &opts,
        ["a", "a*"],
    )
    .unwrap();
    let dir = temp_dir("style");
    let path = dir.0.join("evening.style.exr");
    style.write(&path).unwrap();
    let stored = Style::read(&path).unwrap();
    let target = Face { image: b.clone(), landmarks: lb.clone() };

    for (context, example) in
        [(kOfxImageEffectContextGeneral, Some((&a, &a_star, &la))), (kOfxImageEffectContextFilter, None)]
    {
        let scene = FaceScene::new(context, (&b, &lb), example, (7, 3));
        scene.inst.set_param("styleFile", Value::string(path.to_str().unwrap()));
        for amount in [1.0, 0.4] {
            scene.inst.set_param("skinAmount", Value::Double(amount));
            scene.render_ok();
            let mut v = Values::defaults();
            v.skin.amount = amount as f32;
            let want = stored.apply(&target, &cosmetic_ofx::process::core_params(&v)).unwrap().image;
            let got = image_of(&scene.output, ColourSpace::LinRec709);
            let d = max_abs(&got, &want);
            assert!(d <= 1e-5, "{context:?} amount {amount}: max abs {d}");
            // The style is on: the face changed.
            assert!(max_abs(&got, &b) > 1e-2, "{context:?}: no make-up");
        }
        assert_eq!(scene.inst.clip("Source").unwrap().live.load(std::sync::atomic::Ordering::SeqCst), 0);
        // Before/After are not fetched when a style replaces them.
        if let Some(c) = scene.inst.clip("Before") {
            assert_eq!(c.fetched.load(std::sync::atomic::Ordering::SeqCst), 0);
        }
        scene.destroy();
    }
}

#[test]
fn unreadable_style_file_fails_with_a_message() {
    let (b, lb) = test_face("eileen_collins_nasa");
    let dir = temp_dir("badstyle");
    let junk = dir.0.join("junk.style.exr");
    std::fs::write(&junk, b"not an exr").unwrap();
    let scene = FaceScene::new(kOfxImageEffectContextFilter, (&b, &lb), None, (0, 0));
    scene.inst.set_param("styleFile", Value::string(junk.to_str().unwrap()));
    let (st, msg) = scene.render();
    assert_eq!(st, kOfxStatFailed);
    let msg = msg.unwrap();
    assert!(msg.contains("junk.style.exr"), "{msg}");
    scene.destroy();
}
