//! The bad-input table (issue 7; DESIGN.md "Bad input"; tests/README.md lists every
//! row). One test per row: the `cosmetic` binary on one bad input, asserting the exit
//! code of the error's category (2 parameter/colour, 3 I/O, 4 pixel data, 5 landmarks,
//! 6 limits), that the message names the file and the problem, that nothing panicked,
//! and that no output or temporary file is left. Rows that are legal input (8/16-bit,
//! grey, RGBA, negative pixels) assert a clean run and a finite output instead.

mod common;

use common::cli::{assert_refused, collins_points, cosmetic, write_pts, Run, Scratch};
use cosmetic::colour::ColourSpace;
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::Image;
use exr::prelude::{self as x, WritableImage};
use std::path::Path;

/// Asserts a refusal with exactly `code`.
fn refused(s: &Scratch, run: &Run, code: i32, needles: &[&str], inputs: &[&str]) {
    assert_refused(s, run, needles, inputs);
    assert_eq!(run.code, code, "exit code; stderr: {}", run.stderr);
}

/// Asserts a clean run whose output is finite and the target's size.
fn accepted(s: &Scratch, run: &Run, size: (usize, usize)) -> Image {
    assert_eq!(run.code, 0, "{}", run.stderr);
    let out = read_image(&s.path("out.exr"), &ReadOptions::default()).unwrap();
    assert_eq!(out.dimensions(), size);
    assert!(out.find_nonfinite().is_none(), "non-finite output");
    out
}

/// The Collins target (B) in linear light, as the scratch folder's b.png holds it.
fn target() -> Image {
    read_image(&common::data("eileen_collins_nasa.png"), &ReadOptions::default()).unwrap()
}

/// CRC-32 (IEEE) of PNG chunks.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for b in bytes {
        c ^= *b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// A valid PNG whose IHDR claims `w`×`h` (CRC fixed up, pixel data left as it was).
fn png_claiming(path: &Path, w: u32, h: u32) {
    let img = image::RgbImage::from_pixel(4, 4, image::Rgb([128, 100, 90]));
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).unwrap();
    // Signature (8), IHDR length (4), "IHDR" (4), width, height, ..., CRC over type + data.
    assert_eq!(&bytes[12..16], b"IHDR");
    bytes[16..20].copy_from_slice(&w.to_be_bytes());
    bytes[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32(&bytes[12..29]);
    bytes[29..33].copy_from_slice(&crc.to_be_bytes());
    std::fs::write(path, bytes).unwrap();
}

/// A small uncompressed EXR whose header then claims a `size`×`size` data window.
fn exr_claiming(path: &Path, size: i32) {
    let img = Image::from_fn(16, 16, ColourSpace::LinRec709, |x, y| [x as f32 / 16.0, y as f32 / 16.0, 0.2]);
    let small = path.with_extension("small.exr");
    let o = WriteOptions { compression: cosmetic::io::ExrCompression::None, ..WriteOptions::default() };
    write_image(&small, &img, &o).unwrap();
    let mut bytes = std::fs::read(&small).unwrap();
    std::fs::remove_file(&small).unwrap();
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = bytes.windows(name.len()).position(|w| w == name).expect("window attribute");
        let v = at + name.len() + 4; // after the 4-byte size: xMin, yMin, xMax, yMax
        bytes[v + 8..v + 12].copy_from_slice(&(size - 1).to_le_bytes());
        bytes[v + 12..v + 16].copy_from_slice(&(size - 1).to_le_bytes());
    }
    std::fs::write(path, bytes).unwrap();
}

/// An EXR with the given channels (name, constant value), one part, `w`×`h`.
fn exr_with_channels(path: &Path, w: usize, h: usize, channels: &[(&str, f32)]) {
    let list: Vec<x::AnyChannel<x::FlatSamples>> =
        channels.iter().map(|(n, v)| x::AnyChannel::new(*n, x::FlatSamples::F32(vec![*v; w * h]))).collect();
    let layer = x::Layer::new(
        (w, h),
        x::LayerAttributes::named("beauty"),
        x::Encoding::FAST_LOSSLESS,
        x::AnyChannels::sort(list.into()),
    );
    x::Image::from_layer(layer).write().to_file(path).unwrap();
}

// ---------------------------------------------------------------------------
// Images
// ---------------------------------------------------------------------------

#[test]
fn image_truncated_exr() {
    let s = Scratch::new();
    let bytes = std::fs::read(s.path("a.exr")).unwrap();
    std::fs::write(s.path("cut.exr"), &bytes[..bytes.len() / 2]).unwrap();
    let run = s.transfer(&[("--before", &s.p("cut.exr"))], &[]);
    refused(&s, &run, 4, &["cut.exr", "truncated"], &["cut.exr"]);
}

#[test]
fn image_not_an_image() {
    let s = Scratch::new();
    std::fs::write(s.path("junk.png"), b"this is not a png").unwrap();
    let run = s.transfer(&[("--target", &s.p("junk.png"))], &[]);
    refused(&s, &run, 4, &["junk.png", "not a readable Png"], &["junk.png"]);
}

#[test]
fn image_empty_file() {
    let s = Scratch::new();
    std::fs::write(s.path("empty.exr"), b"").unwrap();
    let run = s.transfer(&[("--after", &s.p("empty.exr"))], &[]);
    refused(&s, &run, 4, &["empty.exr"], &["empty.exr"]);
}

#[test]
fn image_zero_size() {
    let s = Scratch::new();
    png_claiming(&s.path("zero.png"), 0, 4);
    let run = s.transfer(&[("--target", &s.p("zero.png"))], &[]);
    refused(&s, &run, 4, &["zero.png"], &["zero.png"]);
}

#[test]
fn image_one_by_one_target() {
    let s = Scratch::new();
    let one = Image::from_fn(1, 1, ColourSpace::LinRec709, |_, _| [0.3, 0.2, 0.1]);
    write_image(&s.path("one.exr"), &one, &WriteOptions::default()).unwrap();
    let run = s.transfer(&[("--target", &s.p("one.exr"))], &[]);
    refused(&s, &run, 5, &["b.pts", "outside the 1x1 image"], &["one.exr"]);
}

#[test]
fn image_100k_by_1_target() {
    let s = Scratch::new();
    let wide = Image::from_fn(100_000, 1, ColourSpace::LinRec709, |x, _| [(x % 7) as f32 * 0.1, 0.2, 0.1]);
    write_image(&s.path("wide.exr"), &wide, &WriteOptions::default()).unwrap();
    // Landmarks inside the 1-pixel row: a degenerate (flat) face.
    let flat: Vec<(f32, f32)> = collins_points().iter().map(|(x, _)| (*x, 0.0)).collect();
    write_pts(&s.path("flat.pts"), &flat);
    let run = s.transfer(&[("--target", &s.p("wide.exr")), ("--target-landmarks", &s.p("flat.pts"))], &[]);
    refused(&s, &run, 5, &["flat.pts"], &["wide.exr", "flat.pts"]);
}

#[test]
fn image_nan_pixels_refused_or_repaired() {
    let s = Scratch::new();
    let mut img = read_image(&s.path("a.exr"), &Default::default()).unwrap();
    img.set(100, 120, [f32::NAN, 0.2, 0.3]);
    write_image(&s.path("nan.exr"), &img, &WriteOptions::default()).unwrap();
    let run = s.transfer(&[("--before", &s.p("nan.exr"))], &[]);
    refused(&s, &run, 4, &["nan.exr", "NaN", "--fix-nonfinite"], &["nan.exr"]);
    let run = s.transfer(&[("--before", &s.p("nan.exr"))], &["--fix-nonfinite"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("nan.exr: replaced 1"), "{}", run.stderr);
}

#[test]
fn image_nan_pixels_in_a_compared_result() {
    let s = Scratch::new();
    let mut img = read_image(&s.path("a.exr"), &Default::default()).unwrap();
    img.set(100, 120, [0.2, f32::NAN, 0.3]);
    write_image(&s.path("nan.exr"), &img, &WriteOptions::default()).unwrap();
    img.set(100, 120, [0.2, f32::INFINITY, 0.3]);
    write_image(&s.path("inf.exr"), &img, &WriteOptions::default()).unwrap();
    // A NaN would drop out of the means (a false score), an Inf make the JSON invalid.
    for bad in ["nan.exr", "inf.exr"] {
        let run = cosmetic(&["compare", &s.p(bad), &s.p("a.exr"), "--landmarks", &s.p("a.pts")]);
        refused(
            &s,
            &run,
            4,
            &[bad, "pixel (100, 120) channel G", "finite images only"],
            &["nan.exr", "inf.exr"],
        );
        assert!(run.stdout.is_empty(), "a score was printed: {}", run.stdout);
    }
}

#[test]
fn image_inf_pixels_in_the_target() {
    let s = Scratch::new();
    let mut img = target();
    img.set(90, 110, [0.2, f32::INFINITY, 0.3]);
    img.set(91, 110, [f32::NEG_INFINITY, 0.2, 0.3]);
    write_image(&s.path("inf.exr"), &img, &WriteOptions::default()).unwrap();
    let run = s.transfer(&[("--target", &s.p("inf.exr"))], &[]);
    refused(&s, &run, 4, &["inf.exr", "Inf", "(90, 110)"], &["inf.exr"]);
}

#[test]
fn image_negative_pixels_are_legal() {
    // DESIGN.md "Bad input": zero/negative pixels are handled by ε, not refused.
    let s = Scratch::new();
    let mut img = read_image(&s.path("a.exr"), &Default::default()).unwrap();
    for x in 60..140 {
        img.set(x, 130, [-0.05, 0.0, -1e-3]);
    }
    write_image(&s.path("neg.exr"), &img, &WriteOptions::default()).unwrap();
    let run = s.transfer(&[("--before", &s.p("neg.exr"))], &[]);
    accepted(&s, &run, (195, 242));
}

#[test]
fn image_8_bit_png_target() {
    let s = Scratch::new();
    write_image(&s.path("b8.png"), &target(), &WriteOptions { eight_bit: true, ..Default::default() })
        .unwrap();
    let run = s.transfer(&[("--target", &s.p("b8.png"))], &[]);
    accepted(&s, &run, (195, 242));
}

#[test]
fn image_16_bit_png_target() {
    let s = Scratch::new();
    write_image(&s.path("b16.png"), &target(), &WriteOptions::default()).unwrap();
    let run = s.transfer(&[("--target", &s.p("b16.png"))], &[]);
    accepted(&s, &run, (195, 242));
}

#[test]
fn image_half_and_32_bit_exr_give_the_same_result() {
    let s = Scratch::new();
    let lin = cosmetic::colour::converted(&target(), ColourSpace::LinRec709);
    write_image(&s.path("b32.exr"), &lin, &WriteOptions::default()).unwrap();
    write_image(&s.path("b16.exr"), &lin, &WriteOptions { half: true, ..Default::default() }).unwrap();
    let full = accepted(&s, &s.transfer(&[("--target", &s.p("b32.exr"))], &[]), (195, 242));
    let half = accepted(&s, &s.transfer(&[("--target", &s.p("b16.exr"))], &[]), (195, 242));
    // Half floats carry 11 bits: the results agree to that precision.
    assert!(common::max_rel_diff(&half, &full, 0.05) < 0.02, "{}", common::max_rel_diff(&half, &full, 0.05));
}

#[test]
fn image_grey_png_target() {
    let s = Scratch::new();
    let rgb = image::open(common::data("eileen_collins_nasa.png")).unwrap();
    rgb.to_luma8().save(s.path("grey.png")).unwrap();
    let run = s.transfer(&[("--target", &s.p("grey.png"))], &[]);
    let out = accepted(&s, &run, (195, 242));
    assert!(out.alpha().is_none());
}

#[test]
fn image_rgba_png_target_keeps_its_alpha() {
    let s = Scratch::new();
    let mut rgba = image::open(common::data("eileen_collins_nasa.png")).unwrap().to_rgba8();
    for (i, p) in rgba.pixels_mut().enumerate() {
        p.0[3] = (i % 256) as u8;
    }
    rgba.save(s.path("rgba.png")).unwrap();
    let run = s.transfer(&[("--target", &s.p("rgba.png"))], &[]);
    let out = accepted(&s, &run, (195, 242));
    let a = out.alpha().expect("alpha kept");
    assert!((a[3] - 3.0 / 255.0).abs() < 1e-6 && (a[255] - 1.0).abs() < 1e-6, "{} {}", a[3], a[255]);
}

#[test]
fn image_multi_layer_exr_without_rgb() {
    let s = Scratch::new();
    exr_with_channels(
        &s.path("aov.exr"),
        195,
        242,
        &[("depth.Z", 3.0), ("normal.X", 0.5), ("normal.Y", 0.5)],
    );
    let run = s.transfer(&[("--target", &s.p("aov.exr"))], &[]);
    refused(&s, &run, 4, &["aov.exr", "no part has R, G, B or Y", "depth.Z"], &["aov.exr"]);
}

#[test]
fn image_a_and_a_star_of_different_sizes() {
    let s = Scratch::new();
    write_image(
        &s.path("small.exr"),
        &Image::new(100, 100, ColourSpace::LinRec709),
        &WriteOptions::default(),
    )
    .unwrap();
    let run = s.transfer(&[("--after", &s.p("small.exr"))], &[]);
    refused(&s, &run, 4, &["small.exr", "same photo size"], &["small.exr"]);
}

// ---------------------------------------------------------------------------
// Limits
// ---------------------------------------------------------------------------

#[test]
fn limits_exr_header_claiming_16k_by_16k() {
    let s = Scratch::new();
    exr_claiming(&s.path("huge.exr"), 16384);
    let run = s.transfer(&[("--target", &s.p("huge.exr"))], &[]);
    refused(&s, &run, 6, &["huge.exr", "16384x16384", "GiB", "--max-memory"], &["huge.exr"]);
}

#[test]
fn limits_png_header_claiming_16k_by_16k() {
    let s = Scratch::new();
    png_claiming(&s.path("huge.png"), 16384, 16384);
    let run = s.transfer(&[("--target", &s.p("huge.png"))], &[]);
    refused(&s, &run, 6, &["huge.png", "16384x16384", "GiB"], &["huge.png"]);
}

#[test]
fn limits_png_header_claiming_more_than_max_pixels() {
    let s = Scratch::new();
    png_claiming(&s.path("big.png"), 40000, 40000);
    let run = s.transfer(&[("--before", &s.p("big.png"))], &[]);
    refused(&s, &run, 6, &["big.png", "40000x40000", "--max-pixels"], &["big.png"]);
}

#[test]
fn limits_max_pixels_flag() {
    let s = Scratch::new();
    let run = s.transfer(&[], &["--max-pixels", "10000"]);
    refused(&s, &run, 6, &["a.exr", "exceeds the limit of 10000", "--max-pixels"], &[]);
}

#[test]
fn parameter_texture_without_a_solver() {
    let s = Scratch::new();
    for flag in ["--texture", "--lips-texture"] {
        let run = s.transfer(&[], &["--solver", "off", flag, "0.5"]);
        refused(&s, &run, 2, &["--solver off", "texture", "--solver multigrid"], &[]);
    }
    // β = 1 is what --solver off computes: accepted.
    let run = s.transfer(&[], &["--solver", "off", "--texture", "1"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
}

#[test]
fn parameter_output_flags_that_do_not_apply() {
    let s = Scratch::new();
    let cases: [(&str, &[&str], &str); 4] = [
        ("out.png", &["--half"], "--half writes half-float EXR"),
        ("out.png", &["--compression", "piz"], "--compression is EXR compression"),
        ("out.exr", &["--depth", "8"], "--depth sets PNG/TIFF bits"),
        ("out.exr", &["--compression", "b44"], "B44 compresses half samples only"),
    ];
    for (out, flags, needle) in cases {
        let run = s.transfer(&[("-o", &s.p(out))], flags);
        refused(&s, &run, 2, &[out, needle], &[]);
    }
    // B44 with half samples is what it is for.
    let run = s.transfer(&[], &["--compression", "b44", "--half"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
}

#[test]
fn parameter_style_extract_output() {
    let s = Scratch::new();
    let extract = |out: &str, extra: &[&str]| {
        let mut args =
            vec!["style", "extract", "--before", "", "--after", "", "--before-landmarks", "", "-o", out];
        let (a, astar, pts) = (s.p("a.exr"), s.p("astar.exr"), s.p("a.pts"));
        args[3] = &a;
        args[5] = &astar;
        args[7] = &pts;
        let mut args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        args.extend(extra.iter().map(|a| a.to_string()));
        cosmetic(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    // A style is an EXR, whatever the name says.
    let run = extract(&s.p("look.png"), &[]);
    refused(&s, &run, 2, &["look.png", "NAME.style.exr"], &[]);
    // Output flags that a style does not take are refused, not ignored.
    for flag in [&["--half"][..], &["--compression", "none"], &["--output-space", "acescg"]] {
        let run = extract(&s.p("look.style.exr"), flag);
        refused(&s, &run, 2, &["32-bit float", "do not apply to style extract"], &[]);
    }
}

#[test]
fn limits_max_memory_flag() {
    let s = Scratch::new();
    let run = s.transfer(&[], &["--max-memory", "0.001"]);
    refused(&s, &run, 6, &["a.exr", "GiB", "--max-memory"], &[]);
    let run = s.transfer(&[], &["--max-memory", "-3"]);
    refused(&s, &run, 2, &["--max-memory"], &[]);
}

#[test]
fn limits_compare_has_max_pixels_too() {
    let s = Scratch::new();
    let run = cosmetic(&[
        "compare",
        &s.p("a.exr"),
        &s.p("astar.exr"),
        "--landmarks",
        &s.p("a.pts"),
        "--max-pixels",
        "100",
    ]);
    refused(&s, &run, 6, &["a.exr", "--max-pixels"], &[]);
}

#[test]
fn limits_compare_sizes_differ() {
    let s = Scratch::new();
    let small = cosmetic::Image::new(40, 30, cosmetic::colour::ColourSpace::LinRec709);
    write_image(&s.path("small.exr"), &small, &WriteOptions::default()).unwrap();
    let run = cosmetic(&["compare", &s.p("small.exr"), &s.p("b.png"), "--landmarks", &s.p("b.pts")]);
    refused(&s, &run, 2, &["small.exr", "b.png", "40x30", "one size"], &["small.exr"]);
}

// ---------------------------------------------------------------------------
// Landmarks
// ---------------------------------------------------------------------------

/// `--mesh dense` needs detected meshes: landmark files are refused before any work,
/// naming both ways out; an unknown mesh is a usage error.
#[test]
fn landmarks_files_with_the_dense_mesh() {
    let s = Scratch::new();
    let run = s.transfer(&[], &["--mesh", "dense"]);
    refused(&s, &run, 2, &["--mesh dense", "--target-landmarks", "--mesh 68"], &[]);
    let run = s.transfer(&[], &["--mesh", "triangles"]);
    refused(&s, &run, 2, &["use 68 or dense"], &[]);
}

#[test]
fn landmarks_wrong_count() {
    let s = Scratch::new();
    let mut p = collins_points();
    p.pop();
    write_pts(&s.path("short.pts"), &p);
    let run = s.transfer(&[("--target-landmarks", &s.p("short.pts"))], &[]);
    refused(&s, &run, 5, &["short.pts", "has 67 points", "68"], &["short.pts"]);
}

#[test]
fn landmarks_nan() {
    let s = Scratch::new();
    let mut p = collins_points();
    p[30].0 = f32::NAN;
    write_pts(&s.path("nan.pts"), &p);
    let run = s.transfer(&[("--before-landmarks", &s.p("nan.pts"))], &[]);
    refused(&s, &run, 5, &["nan.pts", "point 30 is not finite"], &["nan.pts"]);
}

#[test]
fn landmarks_outside_the_image() {
    let s = Scratch::new();
    let mut p = collins_points();
    p[8].1 += 500.0;
    write_pts(&s.path("out.pts"), &p);
    let run = s.transfer(&[("--target-landmarks", &s.p("out.pts"))], &[]);
    refused(&s, &run, 5, &["out.pts", "point 8", "outside"], &["out.pts"]);
}

#[test]
fn landmarks_collinear() {
    let s = Scratch::new();
    let p: Vec<(f32, f32)> = (0..68).map(|i| (10.0 + i as f32, 100.0)).collect();
    write_pts(&s.path("line.pts"), &p);
    let run = s.transfer(&[("--target-landmarks", &s.p("line.pts"))], &[]);
    refused(&s, &run, 5, &["line.pts"], &["line.pts"]);
}

#[test]
fn landmarks_folded_mesh() {
    let s = Scratch::new();
    let mut p = collins_points();
    // The whole jaw pulled across to the other side of the face.
    for q in p.iter_mut().take(8) {
        q.0 += 70.0;
    }
    write_pts(&s.path("fold.pts"), &p);
    let run = s.transfer(&[("--target-landmarks", &s.p("fold.pts"))], &[]);
    refused(&s, &run, 5, &["fold.pts", "folded"], &["fold.pts"]);
}

#[test]
fn landmarks_swapped_eyes() {
    let s = Scratch::new();
    let mut p = collins_points();
    for i in 0..6 {
        p.swap(36 + i, 42 + i);
    }
    write_pts(&s.path("swap.pts"), &p);
    let run = s.transfer(&[("--before-landmarks", &s.p("swap.pts"))], &[]);
    refused(&s, &run, 5, &["swap.pts", "swapped"], &["swap.pts"]);
}

#[test]
fn landmarks_not_a_pts_file() {
    let s = Scratch::new();
    std::fs::write(s.path("junk.pts"), "68 points, trust me\n").unwrap();
    let run = s.transfer(&[("--target-landmarks", &s.p("junk.pts"))], &[]);
    refused(&s, &run, 5, &["junk.pts", "not an iBUG .pts file"], &["junk.pts"]);
}

#[test]
fn landmarks_damaged_json() {
    let s = Scratch::new();
    std::fs::write(s.path("lm.json"), "{\"points\": [[1, 2], [3]").unwrap();
    let run = s.transfer(&[("--target-landmarks", &s.p("lm.json"))], &[]);
    refused(&s, &run, 5, &["lm.json", "not a landmark JSON file"], &["lm.json"]);
}

#[test]
fn landmarks_missing_file() {
    let s = Scratch::new();
    let run = s.transfer(&[("--target-landmarks", &s.p("gone.pts"))], &[]);
    refused(&s, &run, 3, &["gone.pts", "landmark file not found"], &[]);
}

/// Without the `detect` feature a landmark file left out is refused, naming the image and
/// the two fixes (with the feature, tests/detect.rs covers detection instead).
#[cfg(not(feature = "detect"))]
#[test]
fn landmarks_absent_without_detection() {
    let s = Scratch::new();
    let (a, astar, b, a_pts, out) =
        (s.p("a.exr"), s.p("astar.exr"), s.p("b.png"), s.p("a.pts"), s.p("out.exr"));
    let run = cosmetic(&[
        "transfer",
        "--before",
        &a,
        "--after",
        &astar,
        "--target",
        &b,
        "--before-landmarks",
        &a_pts,
        "-o",
        &out,
    ]);
    refused(&s, &run, 5, &["b.png", "landmark file", "--features detect"], &[]);
}

// ---------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------

/// A flag value refused at parse time (clap, exit 2) or by validation (exit 2).
fn bad_flag(flag: &str, value: &str, needle: &str) {
    let s = Scratch::new();
    let run = s.transfer(&[], &[flag, value]);
    refused(&s, &run, 2, &[needle], &[]);
}

/// One test per row: `name: flag value => what the message must say`.
macro_rules! bad_flag_rows {
    ($($name:ident: $flag:literal $value:literal => $needle:literal;)*) => {
        $(
            #[test]
            fn $name() {
                bad_flag($flag, $value, $needle);
            }
        )*
    };
}

bad_flag_rows! {
    parameter_amount_above_one: "--amount" "1.5" => "amount";
    parameter_region_amount_negative: "--lips-amount" "-0.1" => "lips amount";
    parameter_cover_out_of_range: "--cover" "2" => "cover";
    parameter_texture_negative: "--texture" "-1" => "texture";
    parameter_nan: "--texture" "nan" => "not a finite number";
    parameter_infinite: "--eyes-amount" "inf" => "not a finite number";
    parameter_texture_scale_zero: "--texture-scale" "0" => "texture scale";
    parameter_gauss_seidel_without_iterations: "--solver" "gauss-seidel" => "--iterations";
}

#[test]
fn parameter_batch_frames_and_chunk() {
    let s = Scratch::new();
    let base = ["batch", "--style", "x.style.exr", "--target", "b.####.exr", "--target-landmarks", "b.pts"];
    for (extra, needle) in [
        (&["--frames", "10-1", "-o", "o.####.exr"][..], "--frames '10-1'"),
        // Negative frames need no `=`: the value reaches the frame parser.
        (&["--frames", "-3--5", "-o", "o.####.exr"][..], "--frames '-3--5'"),
        (&["--frames", "1-9223372036854775807x2", "-o", "o.####.exr"][..], "--frames"),
        (&["--frames", "1-5", "--chunk", "4/3", "-o", "o.####.exr"][..], "--chunk '4/3'"),
        (&["--frames", "1-5", "-o", "same.exr"][..], "no frame token"),
    ] {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        let run = cosmetic(&args);
        refused(&s, &run, 2, &[needle], &[]);
    }
}

#[test]
fn parameter_preset_out_of_range() {
    let s = Scratch::new();
    std::fs::write(s.path("look.toml"), "style = \"x.style.exr\"\n[lips]\ncover = 1.5\n").unwrap();
    let run = cosmetic(&[
        "style",
        "apply",
        "--preset",
        &s.p("look.toml"),
        "--target",
        &s.p("b.png"),
        "--target-landmarks",
        &s.p("b.pts"),
        "-o",
        &s.p("out.exr"),
    ]);
    refused(&s, &run, 4, &["look.toml", "line 3", "lips cover"], &["look.toml"]);
}

// ---------------------------------------------------------------------------
// Paths
// ---------------------------------------------------------------------------

#[test]
fn path_missing_input() {
    let s = Scratch::new();
    let run = s.transfer(&[("--before", &s.p("nope.exr"))], &[]);
    refused(&s, &run, 3, &["nope.exr", "not found"], &[]);
}

#[test]
fn path_input_is_a_directory() {
    let s = Scratch::new();
    std::fs::create_dir(s.path("dir.png")).unwrap();
    let run = s.transfer(&[("--target", &s.p("dir.png"))], &[]);
    refused(&s, &run, 3, &["dir.png", "directory"], &["dir.png"]);
}

#[test]
fn path_output_is_a_directory() {
    let s = Scratch::new();
    std::fs::create_dir(s.path("out.exr")).unwrap();
    let run = s.transfer(&[], &[]);
    refused(&s, &run, 3, &["out.exr"], &["out.exr"]);
    assert!(s.path("out.exr").is_dir());
}

#[test]
fn path_inspect_output_is_a_file() {
    let s = Scratch::new();
    std::fs::write(s.path("taken"), b"x").unwrap();
    let run = s.inspect(&[("-o", &s.p("taken"))], &[]);
    refused(&s, &run, 2, &["taken", "is a file", "folder"], &["taken"]);
    assert_eq!(std::fs::read(s.path("taken")).unwrap(), b"x");
}

#[test]
fn path_unwritable_output() {
    // A folder nobody can create files in, even root: /proc.
    let s = Scratch::new();
    let run = s.transfer(&[("-o", "/proc/cosmetic-out.exr")], &[]);
    refused(&s, &run, 3, &["/proc/cosmetic-out.exr"], &[]);
    // A read-only folder, where permissions apply (not as root).
    let ro = s.path("ro");
    std::fs::create_dir(&ro).unwrap();
    let mut perm = std::fs::metadata(&ro).unwrap().permissions();
    perm.set_readonly(true);
    std::fs::set_permissions(&ro, perm.clone()).unwrap();
    let probe = std::fs::File::create(ro.join("probe"));
    if probe.is_err() {
        let run = s.transfer(&[("-o", &s.p("ro/out.exr"))], &[]);
        refused(&s, &run, 3, &["ro/out.exr"], &["ro"]);
        assert_eq!(std::fs::read_dir(&ro).unwrap().count(), 0, "temporary file left in ro/");
    } else {
        eprintln!("running as root: the read-only-folder half of this row is checked by /proc only");
        let _ = std::fs::remove_file(ro.join("probe"));
    }
    #[allow(clippy::permissions_set_readonly_false)]
    perm.set_readonly(false);
    std::fs::set_permissions(&ro, perm).unwrap();
}

#[test]
fn path_output_is_an_input() {
    let s = Scratch::new();
    let before = std::fs::read(s.path("b.png")).unwrap();
    let run = s.transfer(&[("-o", &s.p("b.png"))], &[]);
    refused(&s, &run, 2, &["b.png", "never overwritten"], &[]);
    assert_eq!(std::fs::read(s.path("b.png")).unwrap(), before);
}

#[test]
fn path_output_is_an_input_through_a_symlink() {
    let s = Scratch::new();
    std::os::unix::fs::symlink(s.path("a.exr"), s.path("link.exr")).unwrap();
    let before = std::fs::read(s.path("a.exr")).unwrap();
    let run = s.transfer(&[("-o", &s.p("link.exr"))], &[]);
    refused(&s, &run, 2, &["link.exr", "a.exr", "never overwritten"], &["link.exr"]);
    assert_eq!(std::fs::read(s.path("a.exr")).unwrap(), before);
}

#[test]
fn path_unknown_output_format() {
    let s = Scratch::new();
    let run = s.transfer(&[("-o", &s.p("out.bmpx"))], &[]);
    refused(&s, &run, 4, &["out.bmpx", "unknown image format"], &[]);
}

#[test]
fn path_output_folder_missing() {
    let s = Scratch::new();
    let run = s.transfer(&[("-o", &s.p("no/such/dir/out.exr"))], &[]);
    refused(&s, &run, 3, &["out.exr", "folder does not exist"], &[]);
    // Checked before any work: with a broken target too, the folder is what is named.
    std::fs::write(s.path("junk.png"), b"not a png").unwrap();
    let run = s.transfer(&[("-o", &s.p("no/such/dir/out.exr")), ("--target", &s.p("junk.png"))], &[]);
    refused(&s, &run, 3, &["out.exr", "folder does not exist"], &["junk.png"]);
    // The same for a batch: before the first frame is read.
    let (plates, out) = (s.p("junk.####.png"), s.p("no/such/dir/out.####.exr"));
    let run = s.batch(&[("--target", &plates), ("-o", &out)], &["--frames", "1-2"]);
    refused(&s, &run, 3, &["out.0001.exr", "folder does not exist"], &["junk.png"]);
}

#[test]
fn path_inspect_would_overwrite_an_input() {
    let s = Scratch::new();
    // B sits in the inspection folder under the name of an inspection image.
    std::fs::create_dir(s.path("look")).unwrap();
    std::fs::copy(s.path("b.png"), s.path("look/cosmetic_map.png")).unwrap();
    let before = std::fs::read(s.path("look/cosmetic_map.png")).unwrap();
    let run = s.inspect(&[("--target", &s.p("look/cosmetic_map.png"))], &[]);
    refused(&s, &run, 2, &["look/cosmetic_map.png", "over an input", "another inspection folder"], &["look"]);
    assert_eq!(std::fs::read(s.path("look/cosmetic_map.png")).unwrap(), before, "B was overwritten");
    let left: Vec<_> = std::fs::read_dir(s.path("look")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, ["cosmetic_map.png"], "inspection files written before the refusal");
    // `transfer --inspect` refuses before its own output is written.
    let run = s.transfer(&[("--target", &s.p("look/cosmetic_map.png"))], &["--inspect", &s.p("look")]);
    refused(&s, &run, 2, &["look/cosmetic_map.png", "never overwritten"], &["look"]);
    assert_eq!(std::fs::read(s.path("look/cosmetic_map.png")).unwrap(), before, "B was overwritten");
}

#[test]
fn path_transfer_inspect_folder_is_a_file() {
    let s = Scratch::new();
    std::fs::write(s.path("taken"), b"x").unwrap();
    let run = s.transfer(&[], &["--inspect", &s.p("taken")]);
    // Refused before the transfer: no out.exr.
    refused(&s, &run, 2, &["taken", "is a file", "folder"], &["taken"]);
    assert_eq!(std::fs::read(s.path("taken")).unwrap(), b"x");
}

#[test]
fn path_truncated_style_file() {
    let s = Scratch::new();
    let a = common::face("eileen_collins_nasa");
    let a_star = common::painted(&a, &cosmetic::synth::Look::EVENING);
    let o = cosmetic::style::ExtractOptions { resolution: 64, ..Default::default() };
    cosmetic::style::Style::extract(&a, &a_star, &o, ["a", "astar"])
        .unwrap()
        .write(&s.path("x.style.exr"))
        .unwrap();
    let bytes = std::fs::read(s.path("x.style.exr")).unwrap();
    std::fs::write(s.path("x.style.exr"), &bytes[..bytes.len() * 2 / 3]).unwrap();
    let run = cosmetic(&[
        "style",
        "apply",
        "--style",
        &s.p("x.style.exr"),
        "--target",
        &s.p("b.png"),
        "--target-landmarks",
        &s.p("b.pts"),
        "-o",
        &s.p("out.exr"),
    ]);
    refused(&s, &run, 4, &["x.style.exr", "truncated"], &["x.style.exr"]);
}

// ---------------------------------------------------------------------------
// Colour (a broken OCIO config: tests/studio.rs, which needs the ocio feature:
// `broken_ocio_config_is_refused_and_nothing_is_written`,
// `unknown_colour_space_names_the_space_and_the_config`)
// ---------------------------------------------------------------------------

#[test]
fn colour_unknown_input_space() {
    let s = Scratch::new();
    let run = s.transfer(&[], &["--input-space", "prophoto"]);
    refused(&s, &run, 2, &["prophoto", "lin_rec709"], &[]);
}

#[test]
fn colour_non_linear_working_space() {
    let s = Scratch::new();
    let run = s.transfer(&[], &["--working-space", "srgb"]);
    refused(&s, &run, 2, &["srgb", "not a linear"], &[]);
}

#[test]
fn colour_unknown_chromaticities() {
    let s = Scratch::new();
    // An EXR whose chromaticities name primaries that are not built in (CIE RGB).
    let lin = cosmetic::colour::converted(&target(), ColourSpace::LinRec709);
    let (w, h) = lin.dimensions();
    let ch = |c: usize| lin.pixels().iter().map(|p| p[c]).collect::<Vec<f32>>();
    let list = vec![
        x::AnyChannel::new("R", x::FlatSamples::F32(ch(0))),
        x::AnyChannel::new("G", x::FlatSamples::F32(ch(1))),
        x::AnyChannel::new("B", x::FlatSamples::F32(ch(2))),
    ];
    let layer = x::Layer::new(
        (w, h),
        x::LayerAttributes::default(),
        x::Encoding::FAST_LOSSLESS,
        x::AnyChannels::sort(list.into()),
    );
    let mut img = x::Image::from_layer(layer);
    img.attributes.chromaticities = Some(x::attribute::Chromaticities {
        red: x::Vec2(0.7347, 0.2653),
        green: x::Vec2(0.2738, 0.7174),
        blue: x::Vec2(0.1666, 0.0089),
        white: x::Vec2(0.3333, 0.3333),
    });
    img.write().to_file(s.path("cie.exr")).unwrap();
    let run = s.transfer(&[("--target", &s.p("cie.exr"))], &[]);
    refused(&s, &run, 4, &["cie.exr", "chromaticities", "--input-space"], &["cie.exr"]);
}
