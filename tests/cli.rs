//! The `cosmetic` command line: working runs. Every bad input (a clear message naming
//! the file and the problem, a non-zero exit code, nothing written) is a row of the
//! bad-input table in `tests/bad_input.rs` (tests/README.md).

mod common;

use common::cli::{assert_refused, cosmetic, Scratch};
use cosmetic::colour::ColourSpace;
use cosmetic::io::{write_image, WriteOptions};

#[test]
fn a_transfer_writes_a_float_exr_with_provenance() {
    let s = Scratch::new();
    let run = s.transfer(&[], &["--lips-cover", "0.4"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let out = cosmetic::io::read_image(&s.path("out.exr"), &Default::default()).unwrap();
    assert_eq!(out.dimensions(), (195, 242));
    assert_eq!(out.space, ColourSpace::LinRec709);
    assert!(out.attributes.iter().any(|(k, _)| k == "cosmetic/parameters"), "{:?}", out.attributes);
    assert_eq!(s.leftovers(&[]), vec!["out.exr".to_string()]);
    // PNG and half-float EXR outputs.
    assert_eq!(s.transfer(&[("-o", &s.p("out.png"))], &[]).code, 0);
    assert_eq!(s.transfer(&[("-o", &s.p("half.exr"))], &["--half", "--compression", "piz"]).code, 0);
}

/// An EXR written in sRGB (`--output-space srgb`) says so, and is read back as sRGB (the
/// same light as the linear EXR), not as linear light; a linear EXR made from it says
/// linear again.
#[test]
fn an_srgb_exr_is_tagged_and_read_back_as_srgb() {
    let s = Scratch::new();
    assert_eq!(s.transfer(&[], &[]).code, 0);
    let run = s.transfer(&[("-o", &s.p("srgb.exr"))], &["--output-space", "srgb"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let read = |n: &str| cosmetic::io::read_image(&s.path(n), &Default::default()).unwrap();
    let (lin, enc) = (read("out.exr"), read("srgb.exr"));
    assert_eq!(lin.space, ColourSpace::LinRec709);
    assert_eq!(enc.space, ColourSpace::Srgb);
    let back = cosmetic::colour::converted(&enc, ColourSpace::LinRec709);
    let worst = back
        .pixels()
        .iter()
        .flatten()
        .zip(lin.pixels().iter().flatten())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "sRGB EXR read back differs from the linear one by {worst}");
    // The sRGB EXR as a plate: the transfer's output is linear and tagged so.
    let run = s.transfer(&[("--target", &s.p("srgb.exr")), ("-o", &s.p("again.exr"))], &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let again = read("again.exr");
    assert_eq!(again.space, ColourSpace::LinRec709);
    let tag = again.attributes.iter().find(|(k, _)| k == cosmetic::colour::SPACE_ATTRIBUTE);
    assert_eq!(tag.map(|(_, v)| v.clone()), Some(cosmetic::image::AttrValue::Text("lin_rec709".into())));
}

#[test]
fn compare_prints_statistics() {
    let s = Scratch::new();
    assert_eq!(s.transfer(&[], &[]).code, 0);
    let run = cosmetic(&["compare", &s.p("out.exr"), &s.p("astar.exr"), "--landmarks", &s.p("a.pts")]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(run.stdout.trim()).unwrap();
    assert!(v["face_mean"].as_f64().unwrap() < 0.5, "{v}");
}

#[test]
fn user_trimaps() {
    let s = Scratch::new();
    // A trimap from the automatic one, written as a grey PNG.
    let f = common::face("eileen_collins_nasa");
    let (w, h) = f.image.dimensions();
    let t = cosmetic::matting::auto_trimap(&f.landmarks, w, h, cosmetic::matting::HairRegion::Both);
    let mut img =
        cosmetic::Image::from_rgb(w, h, t.data().iter().map(|v| [*v; 3]).collect(), ColourSpace::Raw)
            .unwrap();
    img.space = ColourSpace::Raw;
    write_image(&s.path("tri.png"), &img, &WriteOptions::default()).unwrap();
    let run = s.transfer(&[], &["--target-trimap", &s.p("tri.png")]);
    assert_refused(&s, &run, &["tri.png", "--hair auto"], &["tri.png"]);
    let small = cosmetic::Image::new(10, 10, ColourSpace::Raw);
    write_image(&s.path("small.png"), &small, &WriteOptions::default()).unwrap();
    let run = s.transfer(&[], &["--hair", "auto", "--before-trimap", &s.p("small.png")]);
    assert_refused(&s, &run, &["small.png", "must match"], &["tri.png", "small.png"]);
    // A hard 0/1 mask (no grey unknown band) is refused, naming the file and the fix.
    let hard = cosmetic::Image::from_rgb(
        w,
        h,
        t.data().iter().map(|v| [if *v > 0.7 { 1.0 } else { 0.0 }; 3]).collect(),
        ColourSpace::Raw,
    )
    .unwrap();
    write_image(&s.path("hard.png"), &hard, &WriteOptions::default()).unwrap();
    let run = s.transfer(&[], &["--hair", "auto", "--after-trimap", &s.p("hard.png")]);
    assert_refused(
        &s,
        &run,
        &["hard.png", "no unknown region", "grey"],
        &["tri.png", "small.png", "hard.png"],
    );
    let run = s.transfer(&[], &["--hair", "auto", "--target-trimap", &s.p("tri.png")]);
    assert_eq!(run.code, 0, "{}", run.stderr);
}

#[test]
fn inspect_writes_exr_data_with_png_previews() {
    let s = Scratch::new();
    let dir = s.path("look");
    let run = s.inspect(&[], &["--keep-features", "0.5"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let names = common::file_names(&dir);
    for n in [
        "cosmetic_map",
        "mask_skin",
        "before_warped",
        "before_prepared",
        "after_specular_mask",
        "target_specular",
        "target_local_diffuse",
        "before_melanin",
        "target_hemoglobin",
        "before_feature_spots",
        "target_feature_spots",
        "result",
    ] {
        for ext in ["exr", "png"] {
            assert!(names.contains(&format!("{n}.{ext}")), "{n}.{ext} missing: {names:?}");
        }
    }
    // Every EXR has its preview and nothing else is there (no temporary files).
    assert!(names.iter().all(|n| n.ends_with(".exr") || n.ends_with(".png")), "{names:?}");
    assert_eq!(names.iter().filter(|n| n.ends_with(".exr")).count(), names.len() / 2);
    // The map's preview: C = 1 (no make-up, outside the face) is the paper's mid-grey 127.
    let map = image::open(dir.join("cosmetic_map.png")).unwrap().to_rgb8();
    assert_eq!(map.get_pixel(0, 0).0, [127, 127, 127]);
    let c = cosmetic::io::read_image(&dir.join("cosmetic_map.exr"), &Default::default()).unwrap();
    assert_eq!(c.get(0, 0), [1.0; 3]);
    // The result is the transfer's, in the working space.
    assert_eq!(s.transfer(&[], &["--keep-features", "0.5"]).code, 0);
    let out = cosmetic::io::read_image(&s.path("out.exr"), &Default::default()).unwrap();
    let res = cosmetic::io::read_image(&dir.join("result.exr"), &Default::default()).unwrap();
    assert!(common::max_rel_diff(&res, &out, 1e-3) < 1e-5);
}
