//! Styles (issue 5): extract + apply agrees with `transfer`, the file round-trips,
//! foreign and newer files are refused clearly, mix and match takes each region from
//! its own style.

mod common;

use common::*;
use cosmetic::compare::score;
use cosmetic::masks::evaluation_lips;
use cosmetic::pipeline::{transfer, Face, Params};
use cosmetic::style::{apply_mixed, ExtractOptions, RegionStyles, Style};
use cosmetic::synth::Look;
use cosmetic::transfer::RegionParams;
use cosmetic::Error;

fn face_mean(result: &cosmetic::Image, reference: &cosmetic::Image, face: &Face) -> f64 {
    let s = score(result, reference, &face.landmarks, None, None).unwrap();
    s.iter().find(|(k, _)| k == "face_mean").unwrap().1
}

fn options(resolution: usize) -> ExtractOptions {
    ExtractOptions { resolution, ..ExtractOptions::default() }
}

/// `style extract` + `style apply` against `transfer` on every synthetic case: mean
/// ΔE00 over the face ≤ 0.5 (issue 5), at the default canonical resolution.
#[test]
fn style_agrees_with_transfer_on_the_synthetic_cases() {
    let Some(root) = shared_synthetic() else { return };
    let mut cases: Vec<_> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).collect();
    cases.sort();
    assert!(!cases.is_empty());
    for dir in cases.iter().filter(|d| d.join("case.json").is_file()) {
        let case: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("case.json")).unwrap()).unwrap();
        let pr = &case["params"];
        let mut p = Params::default().all_regions(RegionParams {
            amount: pr["amount"].as_f64().unwrap() as f32,
            texture: pr["texture"].as_f64().unwrap() as f32,
            cover: 0.0,
        });
        p.lips.cover = pr["lips_cover"].as_f64().unwrap() as f32;
        let a = load_case_face(dir, "A", "A.pts");
        let a_star = load_case_face(dir, "Astar", "A.pts");
        let b = load_case_face(dir, "B", "B.pts");
        let direct = transfer(&a, &a_star, &b, &p).unwrap();
        let style = Style::extract(&a, &a_star, &ExtractOptions::default(), ["A.exr", "Astar.exr"]).unwrap();
        let via_style = style.apply(&b, &p).unwrap().image;
        let de = face_mean(&via_style, &direct, &b);
        let name = dir.file_name().unwrap().to_string_lossy();
        eprintln!("{name}: style vs transfer mean ΔE00 over the face {de:.3}");
        assert!(de <= 0.5, "{name}: style vs transfer mean ΔE00 {de:.3} > 0.5");
        // Outside the face both are B, bit for bit.
        let d = via_style.pixels().iter().zip(b.image.pixels()).zip(direct.pixels());
        let mut outside_differs = 0;
        for ((s, bb), t) in d {
            if t == bb && s != bb {
                outside_differs += 1;
            }
        }
        assert!(
            outside_differs < via_style.len() / 20,
            "{name}: {outside_differs} pixels changed only by the style"
        );
    }
}

#[test]
fn a_style_file_round_trips_exactly() {
    let a = face("eileen_collins_nasa");
    let a_star = painted(&a, &Look::EVENING);
    let style = Style::extract(&a, &a_star, &options(128), ["a.png", "a*.png"]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("look.style.exr");
    style.write(&path).unwrap();
    let back = Style::read(&path).unwrap();
    assert_eq!(back.resolution, 128);
    assert_eq!(back.points, style.points);
    assert_eq!(back.before, style.before);
    assert_eq!(back.after, style.after);
    assert_eq!(back.map, style.map);
    assert_eq!(back.masks.lips, style.masks.lips);
    assert_eq!(back.masks.excluded, style.masks.excluded);
    assert_eq!(back.working_space, style.working_space);
    assert_eq!(back.source_before, "a.png");
    assert_eq!(back.source_after, "a*.png");
    // Readable as a plain image too: any EXR tool sees the layers; the channel names
    // are the documented ones.
    let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
    let names: Vec<String> = meta.headers[0].channels.list.iter().map(|c| c.name.to_string()).collect();
    for n in ["before.R", "after.B", "map.G", "mask.face", "mask.lips", "mask.skin"] {
        assert!(names.iter().any(|m| m == n), "{n} missing from {names:?}");
    }
    // Applying the read style gives the same image as the in-memory one.
    let b = face("eileen_collins_nasa");
    let p = Params::default();
    assert_eq!(back.apply(&b, &p).unwrap().image, style.apply(&b, &p).unwrap().image);
}

#[test]
fn foreign_newer_and_damaged_files_are_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    // An ordinary EXR (a plate) is not a style.
    let plate = dir.path().join("plate.exr");
    let img = face("eileen_collins_nasa").image;
    cosmetic::io::write_image(&plate, &img, &Default::default()).unwrap();
    let e = Style::read(&plate).unwrap_err();
    assert!(matches!(e, Error::Unsupported { .. }), "{e:?}");
    let m = e.to_string();
    assert!(
        m.contains("plate.exr") && m.contains("not a cosmetic style") && m.contains("style extract"),
        "{m}"
    );
    // A newer version: says so and what to do.
    let newer = dir.path().join("newer.style.exr");
    write_exr_with_format(&newer, Some("cosmetic-style 2"), None);
    let m = Style::read(&newer).unwrap_err().to_string();
    assert!(m.contains("newer.style.exr") && m.contains("cosmetic-style 2") && m.contains("upgrade"), "{m}");
    // Another program's format attribute.
    let other = dir.path().join("other.exr");
    write_exr_with_format(&other, Some("something-else 1"), None);
    let m = Style::read(&other).unwrap_err().to_string();
    assert!(m.contains("other.exr") && m.contains("not a cosmetic style"), "{m}");
    // Version 1 header but no layers: damaged.
    let empty = dir.path().join("empty.style.exr");
    write_exr_with_format(&empty, Some("cosmetic-style 1"), None);
    let m = Style::read(&empty).unwrap_err().to_string();
    assert!(m.contains("empty.style.exr") && m.contains("damaged"), "{m}");
    // Truncated style.
    let a = face("eileen_collins_nasa");
    let style = Style::extract(&a, &painted(&a, &Look::NATURAL), &options(96), ["a", "b"]).unwrap();
    let good = dir.path().join("good.style.exr");
    style.write(&good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.path().join("cut.style.exr");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let m = Style::read(&cut).unwrap_err().to_string();
    assert!(m.contains("cut.style.exr"), "{m}");
    // Not an EXR at all.
    let text = dir.path().join("notes.style.exr");
    std::fs::write(&text, "hello").unwrap();
    let m = Style::read(&text).unwrap_err().to_string();
    assert!(m.contains("notes.style.exr"), "{m}");
    // A resolution out of range is a parameter error.
    assert!(Style::extract(&a, &a, &options(8), ["a", "a"]).is_err());
}

#[test]
fn mix_and_match_takes_each_region_from_its_own_style() {
    let a = face("eileen_collins_nasa");
    let evening = Style::extract(&a, &painted(&a, &Look::EVENING), &options(512), ["a", "evening"]).unwrap();
    let natural = Style::extract(&a, &painted(&a, &Look::NATURAL), &options(512), ["a", "natural"]).unwrap();
    let b = face("obama_official_2012");
    let p = Params::default();
    let all_natural = natural.apply(&b, &p).unwrap().image;
    let all_evening = evening.apply(&b, &p).unwrap().image;
    let detailed =
        apply_mixed(&RegionStyles { skin: &natural, eyes: &natural, lips: &evening }, &b, &p).unwrap();
    let mixed = detailed.image.clone();
    // Same style everywhere ⇒ exactly the single-style path.
    let same = apply_mixed(&RegionStyles::single(&natural), &b, &p).unwrap().image;
    assert_eq!(same, all_natural);
    let (w, h) = b.image.dimensions();
    let lips = evaluation_lips(b.landmarks.points(), w, h);
    let mean_abs = |x: &cosmetic::Image, y: &cosmetic::Image, sel: &dyn Fn(usize) -> bool| {
        let (mut s, mut n) = (0.0f64, 0usize);
        for i in (0..w * h).filter(|&i| sel(i)) {
            for k in 0..3 {
                s += (x.pixels()[i][k] - y.pixels()[i][k]).abs() as f64;
            }
            n += 1;
        }
        s / n.max(1) as f64
    };
    // Where the (feathered) lips weight dominates, the lips style.
    let m = &detailed.masks;
    let wt = m.weights();
    let on_lips = |i: usize| {
        let total = wt[0].data()[i] + wt[1].data()[i] + wt[2].data()[i];
        lips.data()[i] > 0.0 && total > 0.0 && wt[2].data()[i] >= 0.8 * total
    };
    assert!((0..w * h).filter(|&i| on_lips(i)).count() > 100);
    let (to_evening, to_natural) =
        (mean_abs(&mixed, &all_evening, &on_lips), mean_abs(&mixed, &all_natural, &on_lips));
    eprintln!("lips: {to_evening} to evening, {to_natural} to natural");
    assert!(to_evening < 0.25 * to_natural, "lips: {to_evening} to evening vs {to_natural} to natural");
    // Far from the lips (forehead, cheeks) the skin is the natural style's.
    let skin_far = |i: usize| {
        let (x, y) = ((i % w) as f32, (i / w) as f32);
        let c = b.landmarks.centroid(cosmetic::landmarks::groups::LIP_OUT);
        let iod = b.landmarks.iod();
        ((x - c.x).powi(2) + (y - c.y).powi(2)).sqrt() > 0.8 * iod && mixed.pixels()[i] != b.image.pixels()[i]
    };
    let (n_skin, e_skin) =
        (mean_abs(&mixed, &all_natural, &skin_far), mean_abs(&mixed, &all_evening, &skin_far));
    assert!(n_skin < 0.05 * e_skin.max(1e-9) + 1e-6, "skin: {n_skin} to natural vs {e_skin} to evening");
}

/// An EXR reader we did not write (OpenImageIO's `oiiotool`, when installed) sees the
/// documented layers and attributes.
#[test]
fn oiiotool_reads_a_style_file() {
    let Ok(out) = std::process::Command::new("oiiotool").arg("--version").output() else {
        eprintln!("skipped: oiiotool is not installed (apt-get install openimageio-tools)");
        return;
    };
    assert!(out.status.success());
    let a = face("eileen_collins_nasa");
    let style = Style::extract(&a, &painted(&a, &Look::EVENING), &options(64), ["a", "b"]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("look.style.exr");
    style.write(&path).unwrap();
    let info = std::process::Command::new("oiiotool").arg("--info").arg("-v").arg(&path).output().unwrap();
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(info.status.success(), "{text}");
    assert!(text.contains("64 x   64, 15 channel"), "{text}");
    for needle in
        ["before.R", "after.G", "map.B", "mask.face", "mask.lips", "cosmetic/format: \"cosmetic-style 1\""]
    {
        assert!(text.contains(needle), "{needle} not in {text}");
    }
}

/// `style apply` works on the face's box of a plate larger than the face and pastes it
/// back (src/face_box.rs): the same image as the whole-frame computation, to rounding.
#[test]
fn the_face_box_gives_the_whole_frame_result() {
    let a = face("eileen_collins_nasa");
    let style = Style::extract(&a, &painted(&a, &Look::EVENING), &options(256), ["a", "b"]).unwrap();
    // Collins in the middle of a 3x wider, 2x taller plate; the sides continue her edges.
    let (fw, fh) = a.image.dimensions();
    let (w, h, x0, y0) = (3 * fw, 2 * fh, fw, fh / 2);
    let plate = cosmetic::Image::from_fn(w, h, a.image.space, |x, y| {
        a.image.get(x.saturating_sub(x0).min(fw - 1), y.saturating_sub(y0).min(fh - 1))
    });
    let lm = a.landmarks.map(|p| p + glam::Vec2::new(x0 as f32, y0 as f32));
    let b = Face { image: plate, landmarks: lm };
    let p = Params::default();
    let face_box = cosmetic::face_box::FaceBox::around(&b, &p).unwrap();
    assert!(face_box.width * face_box.height < w * h * 3 / 4, "{face_box:?}");
    let whole = style.apply(&b, &p).unwrap().image;
    let boxed = cosmetic::style::apply_mixed_boxed(&RegionStyles::single(&style), b.clone(), &p).unwrap();
    let de = face_mean(&boxed, &whole, &b);
    eprintln!("face box {face_box:?}: mean ΔE00 over the face against the whole frame {de:.5}");
    assert!(de < 0.02, "{de}");
    // Outside the box the plate is untouched; where the whole-frame result is B, so is
    // the boxed one (but for rounding at a pixel or two).
    for (i, (q, bb)) in boxed.pixels().iter().zip(b.image.pixels()).enumerate() {
        let (x, y) = (i % w, i / w);
        let inside = (face_box.x0..face_box.x0 + face_box.width).contains(&x)
            && (face_box.y0..face_box.y0 + face_box.height).contains(&y);
        assert!(inside || q == bb, "({x}, {y}) changed outside the box");
    }
    let differs = whole.pixels().iter().zip(boxed.pixels()).zip(b.image.pixels());
    assert!(differs.filter(|((x, y), bb)| *x == *bb && *y != *bb).count() <= w * h / 1000);
}
