//! The studio build (`--features studio`): OpenColorIO against the built-in colour
//! maths, OpenImageIO against the `exr` crate, and the CLI through both
//! (DESIGN.md "Tests and benchmarks": tests against independent implementations).
//!
//! Measured differences are printed (`cargo test --features studio --test studio --
//! --nocapture`).
#![cfg(all(feature = "oiio", feature = "ocio"))]

mod common;

use common::data;
use cosmetic::colour::ocio::{OcioColour, Optimization, SPACE_ATTRIBUTE};
use cosmetic::colour::{converted, ColourSpace, Conversion};
use cosmetic::image::{AttrValue, Windows};
use cosmetic::io::{read_image, write_image, Backend, ExrCompression, ReadOptions, WriteOptions};
use cosmetic::Image;
use std::path::{Path, PathBuf};
use std::process::Command;

const CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/ocio/configs/cosmetic.ocio");
const FACES: [&str; 4] =
    ["eileen_collins_nasa", "obama_official_2012", "obama_congress_2009", "biden_blue_room_2010"];

fn config(level: Optimization) -> OcioColour {
    OcioColour::from_file(Path::new(CONFIG)).unwrap().with_optimization(level)
}

/// max |built-in − OCIO| over `input` converted `from` → `to`.
fn max_diff(cfg: &OcioColour, input: &[[f32; 3]], from: ColourSpace, to: ColourSpace) -> f32 {
    let conv = Conversion::new(from, to);
    let mut ocio = input.to_vec();
    cfg.convert(&mut ocio, from.name(), to.name()).unwrap();
    input
        .iter()
        .zip(&ocio)
        .flat_map(|(p, o)| {
            let c = conv.apply(*p);
            (0..3).map(move |k| (c[k] - o[k]).abs())
        })
        .fold(0.0, f32::max)
}

#[test]
fn ocio_matches_builtin_colour_on_ramps() {
    let mut worst = 0.0f32;
    for level in [Optimization::None, Optimization::Lossless] {
        let cfg = config(level);
        for from in ColourSpace::ALL {
            for to in ColourSpace::ALL {
                // Encoded sRGB lives in [0, 1]; linear spaces are HDR with small negatives.
                let (lo, hi) = if from == ColourSpace::Srgb { (0.0f32, 1.0) } else { (-0.1, 16.0) };
                let n = 4099usize;
                let v = |i: usize| lo + (hi - lo) * (i % n) as f32 / (n - 1) as f32;
                let mut input: Vec<[f32; 3]> =
                    (0..n).map(|i| [v(i), v(i + n / 3), v(i + 2 * n / 3)]).collect();
                input.extend(
                    (0..n).flat_map(|i| [[v(i); 3], [v(i), 0.0, 0.0], [0.0, v(i), 0.0], [0.0, 0.0, v(i)]]),
                );
                let d = max_diff(&cfg, &input, from, to);
                assert!(d <= 1e-5, "{from} -> {to} {level:?}: {d:e}");
                worst = worst.max(d);
            }
        }
    }
    println!("ramps: max |built-in - OCIO| over 25 pairs x NONE/LOSSLESS = {worst:e}");
}

#[test]
fn ocio_matches_builtin_colour_on_real_faces() {
    let mut worst = 0.0f32;
    for stem in FACES {
        let img = read_image(&data(&format!("{stem}.png")), &ReadOptions::default()).unwrap();
        let encoded = img.pixels().to_vec();
        let linear = converted(&img, ColourSpace::LinRec709).pixels().to_vec();
        for level in [Optimization::None, Optimization::Lossless] {
            let cfg = config(level);
            for from in ColourSpace::ALL {
                // The face as sRGB-encoded values for `srgb`, as linear values otherwise.
                let input = if from == ColourSpace::Srgb { &encoded } else { &linear };
                for to in ColourSpace::ALL {
                    let d = max_diff(&cfg, input, from, to);
                    assert!(d <= 1e-5, "{stem}: {from} -> {to} {level:?}: {d:e}");
                    worst = worst.max(d);
                }
            }
        }
    }
    println!("faces: max |built-in - OCIO| over 4 faces x 25 pairs x NONE/LOSSLESS = {worst:e}");
}

#[test]
fn scene_linear_role_is_the_working_space() {
    let cfg = config(Optimization::Lossless);
    assert_eq!(cfg.working_space(), "lin_rec709");
    let text = std::fs::read_to_string(CONFIG)
        .unwrap()
        .replace("  scene_linear: lin_rec709", "  scene_linear: acescg");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("acescg.ocio");
    std::fs::write(&p, text).unwrap();
    let cfg = OcioColour::from_file(&p).unwrap();
    assert_eq!(cfg.working_space(), "acescg");
    // Input edge: srgb → scene_linear (acescg) equals the built-in srgb → acescg.
    let face = read_image(&data("eileen_collins_nasa.png"), &ReadOptions::default()).unwrap();
    let mut ocio = face.clone();
    cfg.to_working(&mut ocio, "srgb").unwrap();
    let builtin = converted(&face, ColourSpace::AcesCg);
    let d = max_abs(&ocio, &builtin);
    assert!(d <= 1e-5, "{d:e}");
    assert_eq!(ocio.space, ColourSpace::Raw);
    assert_eq!(attr(&ocio, SPACE_ATTRIBUTE), Some(&AttrValue::Text("srgb".into())));
}

fn max_abs(a: &Image, b: &Image) -> f32 {
    assert_eq!(a.dimensions(), b.dimensions());
    a.pixels()
        .iter()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f32::max)
}

fn attr<'a>(img: &'a Image, name: &str) -> Option<&'a AttrValue> {
    img.attributes.iter().find(|(k, _)| k == name).map(|(_, v)| v)
}

fn native() -> ReadOptions {
    ReadOptions { backend: Backend::Native, ..Default::default() }
}

fn oiio() -> ReadOptions {
    ReadOptions { backend: Backend::Oiio, ..Default::default() }
}

/// A plate with overscan, alpha and the attributes a pipeline carries.
fn plate(space: ColourSpace) -> Image {
    let face = common::face("eileen_collins_nasa").image;
    let mut img = converted(&face, space);
    let alpha: Vec<f32> = (0..img.len()).map(|i| (i % 7) as f32 / 6.0).collect();
    img.set_alpha(Some(alpha)).unwrap();
    img.windows = Some(Windows { data_origin: [-8, -4], display: [0, 0, 180, 230] });
    img.attributes = vec![
        ("shot".into(), AttrValue::Text("sh010".into())),
        ("cam:focal".into(), AttrValue::Float(35.5)),
        ("frame".into(), AttrValue::Int(1001)),
        ("plate:offset".into(), AttrValue::Floats(vec![0.5, -1.25])),
        ("plate:sun".into(), AttrValue::Floats(vec![0.25, 0.5, 1.0])),
        ("worldToCamera".into(), AttrValue::Floats((0..16).map(|i| i as f64 * 0.5).collect())),
        ("reviewers".into(), AttrValue::TextList(vec!["ann".into(), "bo".into()])),
        ("owner".into(), AttrValue::Text("Studio".into())),
        ("comments".into(), AttrValue::Text("a test plate".into())),
        ("framesPerSecond".into(), AttrValue::Rational(24000, 1001)),
        ("expTime".into(), AttrValue::Float(0.02)),
        ("aperture".into(), AttrValue::Float(2.8)),
        ("isoSpeed".into(), AttrValue::Float(800.0)),
        ("utcOffset".into(), AttrValue::Float(3600.0)),
        // 01:02:03:04 (SMPTE 12M TV60 packing), read by both backends as `timecode`.
        ("timeCode".into(), AttrValue::Ints { type_name: "timecode".into(), values: vec![0x0102_0304, 0] }),
    ];
    img
}

fn same_attributes(a: &Image, b: &Image, what: &str) {
    for (k, v) in &a.attributes {
        let w = attr(b, k).unwrap_or_else(|| panic!("{what}: '{k}' missing; have {:?}", b.attributes));
        let close = match (v, w) {
            (AttrValue::Float(x), AttrValue::Float(y)) => (*x as f32) == (*y as f32),
            (AttrValue::Floats(x), AttrValue::Floats(y)) => {
                x.len() == y.len() && x.iter().zip(y).all(|(p, q)| (*p as f32) == (*q as f32))
            }
            _ => v == w,
        };
        assert!(close, "{what}: '{k}' = {v:?} vs {w:?}");
    }
}

#[test]
fn oiio_reads_exactly_what_the_exr_crate_reads() {
    let dir = tempfile::tempdir().unwrap();
    for (half, compression) in [
        (false, ExrCompression::Zip),
        (true, ExrCompression::Piz),
        (false, ExrCompression::None),
        (true, ExrCompression::B44a),
    ] {
        for space in [ColourSpace::LinRec709, ColourSpace::AcesCg, ColourSpace::Aces2065_1] {
            let p = dir.path().join(format!("plate_{half}_{compression:?}_{space}.exr"));
            let opts = WriteOptions { half, compression, backend: Backend::Native, ..Default::default() };
            write_image(&p, &plate(space), &opts).unwrap();
            let a = read_image(&p, &native()).unwrap();
            let b = read_image(&p, &oiio()).unwrap();
            assert_eq!(a.dimensions(), b.dimensions());
            assert_eq!(a.space, space);
            assert_eq!(b.space, space, "{}", p.display());
            assert!(a.pixels() == b.pixels(), "{}: pixels differ by {:e}", p.display(), max_abs(&a, &b));
            assert_eq!(a.alpha(), b.alpha());
            assert_eq!(a.windows, b.windows);
            assert_eq!(a.windows, Some(Windows { data_origin: [-8, -4], display: [0, 0, 180, 230] }));
            same_attributes(&a, &b, "native -> oiio");
            same_attributes(&b, &a, "oiio -> native");
        }
    }
    println!("OIIO vs exr crate: pixels, alpha, windows identical; attributes equal (12 files)");
}

#[test]
fn oiio_writes_what_the_exr_crate_reads() {
    let dir = tempfile::tempdir().unwrap();
    let src = plate(ColourSpace::AcesCg);
    for (half, compression) in
        [(false, ExrCompression::Zip), (true, ExrCompression::Piz), (true, ExrCompression::Dwaa)]
    {
        let p = dir.path().join(format!("o_{half}_{compression:?}.exr"));
        let opts = WriteOptions { half, compression, backend: Backend::Oiio, ..Default::default() };
        write_image(&p, &src, &opts).unwrap();
        let a = read_image(&p, &native()).unwrap();
        assert_eq!(a.space, ColourSpace::AcesCg);
        assert_eq!(a.windows, src.windows);
        same_attributes(&src, &a, "written by oiio, read by exr");
        let d = max_abs(&a, &src);
        let tol = match (half, compression) {
            (false, _) => 0.0,
            (true, ExrCompression::Dwaa) => 0.05, // lossy DCT
            _ => 2e-3,                            // half: 11-bit mantissa, values ≤ ~1
        };
        assert!(d <= tol, "{compression:?} half={half}: {d:e}");
    }
    // Auto sends DWA (no native writer) to OpenImageIO.
    let p = dir.path().join("auto_dwab.exr");
    write_image(&p, &src, &WriteOptions { compression: ExrCompression::Dwab, ..Default::default() }).unwrap();
    assert!(read_image(&p, &native()).is_ok());
    // The native writer says what to do.
    let e = write_image(
        &dir.path().join("n.exr"),
        &src,
        &WriteOptions { compression: ExrCompression::Dwab, backend: Backend::Native, ..Default::default() },
    )
    .unwrap_err();
    assert!(e.to_string().contains("--io oiio"), "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 4, "no temporary files left");
}

#[test]
fn oiio_and_exr_crate_write_the_same_samples() {
    // Both writers round f32 -> half to nearest even (the OIIO path hands OIIO half
    // samples converted by the core, in parallel) and keep f32 as it is; with alpha and
    // without (the two layouts of the core's copies), read back by both readers.
    let dir = tempfile::tempdir().unwrap();
    let with_alpha = plate(ColourSpace::LinRec709);
    let mut no_alpha = with_alpha.clone();
    no_alpha.set_alpha(None).unwrap();
    for (name, img) in [("rgba", &with_alpha), ("rgb", &no_alpha)] {
        for (half, compression) in [
            (true, ExrCompression::None),
            (true, ExrCompression::Zip),
            (false, ExrCompression::Piz),
            (false, ExrCompression::None),
        ] {
            let write = |backend: Backend, tag: &str| {
                let p = dir.path().join(format!("{name}_{half}_{compression:?}_{tag}.exr"));
                write_image(&p, img, &WriteOptions { half, compression, backend, ..Default::default() })
                    .unwrap();
                p
            };
            let (by_oiio, by_exr) = (write(Backend::Oiio, "oiio"), write(Backend::Native, "exr"));
            for reader in [native(), oiio()] {
                let (a, b) = (read_image(&by_oiio, &reader).unwrap(), read_image(&by_exr, &reader).unwrap());
                let what = format!("{name} half={half} {compression:?} read by {:?}", reader.backend);
                assert!(a.pixels() == b.pixels(), "{what}: pixels differ by {:e}", max_abs(&a, &b));
                assert_eq!(a.alpha(), b.alpha(), "{what}");
                assert_eq!(a.alpha().is_some(), img.alpha().is_some(), "{what}");
                if !half {
                    assert!(a.pixels() == img.pixels(), "{what}: f32 kept exactly");
                }
            }
        }
    }
}

#[test]
fn formats_only_oiio_handles() {
    let dir = tempfile::tempdir().unwrap();
    let face = read_image(&data("eileen_collins_nasa.png"), &ReadOptions::default()).unwrap();
    for ext in ["dpx", "tga", "png", "tif"] {
        let p = dir.path().join(format!("face.{ext}"));
        let backend = if ext == "png" || ext == "tif" { Backend::Oiio } else { Backend::Auto };
        write_image(&p, &face, &WriteOptions { backend, ..Default::default() }).unwrap();
        let back = read_image(&p, &ReadOptions::default()).unwrap();
        assert_eq!(back.space, ColourSpace::Srgb, "{ext}");
        let d = max_abs(&back, &face);
        // 8-bit sources written to 8/10/16-bit files: exact up to one 10-bit step.
        assert!(d <= 1.0 / 1023.0, "{ext}: {d:e}");
        println!("{ext}: max |written - source| = {d:e}");
    }
    let e = read_image(&dir.path().join("face.dpx"), &native()).unwrap_err();
    assert!(e.to_string().contains("--io oiio"), "{e}");
}

#[test]
fn oiio_errors_map_to_the_core_categories() {
    use cosmetic::Error;
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.exr");
    write_image(&good, &plate(ColourSpace::LinRec709), &WriteOptions::default()).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    std::fs::write(dir.path().join("cut.exr"), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(dir.path().join("junk.dpx"), b"not a dpx at all").unwrap();
    let e = read_image(&dir.path().join("nope.dpx"), &oiio()).unwrap_err();
    assert!(matches!(e, Error::Io { .. }) && e.exit_code() == 3, "{e:?}");
    let e = read_image(&dir.path().join("cut.exr"), &oiio()).unwrap_err();
    assert!(matches!(e, Error::Decoding { .. }) && e.to_string().contains("cut.exr"), "{e:?}");
    let e = read_image(&dir.path().join("junk.dpx"), &ReadOptions::default()).unwrap_err();
    assert!(matches!(e, Error::Decoding { .. }) && e.to_string().contains("junk.dpx"), "{e:?}");
    let e = read_image(&good, &ReadOptions { max_pixels: Some(1000), ..oiio() }).unwrap_err();
    assert!(matches!(e, Error::Limits { .. }) && e.to_string().contains("--max-pixels"), "{e:?}");
    // A failed OIIO write leaves nothing behind and names the destination.
    let e =
        write_image(&dir.path().join("out.cin"), &plate(ColourSpace::LinRec709), &WriteOptions::default())
            .unwrap_err();
    assert!(e.to_string().contains("out.cin") && !e.to_string().contains(".out.cin."), "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3, "no temporary files left");
}

#[test]
fn layer_picks_a_part_of_a_multi_layer_file() {
    let dir = tempfile::tempdir().unwrap();
    let face = common::face("eileen_collins_nasa").image;
    let (w, h) = face.dimensions();
    let mut d = cosmetic_oiio::ImageData::new(
        w as u32,
        h as u32,
        &["R", "G", "B", "diffuse.R", "diffuse.G", "diffuse.B", "spec.R", "spec.G", "spec.B"],
    );
    for (i, p) in face.pixels().iter().enumerate() {
        for (c, v) in p.iter().enumerate() {
            d.data[i * 9 + c] = 0.5;
            d.data[i * 9 + 3 + c] = *v;
            d.data[i * 9 + 6 + c] = v * 0.1;
        }
    }
    let p = dir.path().join("aovs.exr");
    cosmetic_oiio::write_image(&p, &d, &Default::default()).unwrap();
    let read = |layer: &str| read_image(&p, &ReadOptions { layer: Some(layer.into()), ..Default::default() });
    assert_eq!(read("diffuse").unwrap().pixels(), face.pixels());
    assert!(read("").unwrap().pixels().iter().all(|p| *p == [0.5; 3]));
    let e = read("beauty").unwrap_err().to_string();
    assert!(e.contains("beauty") && e.contains("diffuse") && e.contains("aovs.exr"), "{e}");
    // --layer on the native path is refused with the fix.
    let e = read_image(
        &p,
        &ReadOptions { layer: Some("diffuse".into()), backend: Backend::Native, ..Default::default() },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--io oiio"), "{e}");

    // Through the CLI: --layer diffuse on B gives the transfer onto the plain face.
    let s = Scratch::new();
    write_image(&s.path("b.exr"), &face, &WriteOptions::default()).unwrap();
    std::fs::copy(&p, s.path("aovs.exr")).unwrap();
    let plain = s.transfer(&[("--target", &s.p("b.exr")), ("-o", &s.p("plain.exr"))], &[]);
    assert_eq!(plain.code, 0, "{}", plain.stderr);
    let layered =
        s.transfer(&[("--target", &s.p("aovs.exr")), ("-o", &s.p("layer.exr"))], &["--layer", "diffuse"]);
    assert_eq!(layered.code, 0, "{}", layered.stderr);
    let (a, b) = (
        read_image(&s.path("plain.exr"), &native()).unwrap(),
        read_image(&s.path("layer.exr"), &native()).unwrap(),
    );
    assert_eq!(a.pixels(), b.pixels());
}

// ---- the CLI (the binary is built with the features this test requires) ----

struct Run {
    code: i32,
    stderr: String,
}

fn cosmetic(args: &[String], env: &[(&str, &str)]) -> Run {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cosmetic"));
    cmd.args(args).env_remove("OCIO");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("run cosmetic");
    Run { code: out.status.code().unwrap_or(-1), stderr: String::from_utf8_lossy(&out.stderr).into_owned() }
}

/// A scratch folder with the Collins pair (A, A* painted) as EXR and B as PNG.
struct Scratch {
    dir: tempfile::TempDir,
}

impl Scratch {
    fn new() -> Scratch {
        let dir = tempfile::tempdir().unwrap();
        let a = common::face("eileen_collins_nasa");
        let a_star = common::painted(&a, &cosmetic::synth::Look::EVENING);
        write_image(&dir.path().join("a.exr"), &a.image, &WriteOptions::default()).unwrap();
        write_image(&dir.path().join("astar.exr"), &a_star.image, &WriteOptions::default()).unwrap();
        std::fs::copy(data("eileen_collins_nasa.pts"), dir.path().join("a.pts")).unwrap();
        std::fs::copy(data("eileen_collins_nasa.png"), dir.path().join("b.png")).unwrap();
        std::fs::copy(data("eileen_collins_nasa.pts"), dir.path().join("b.pts")).unwrap();
        Scratch { dir }
    }
    fn p(&self, name: &str) -> String {
        self.dir.path().join(name).to_string_lossy().into_owned()
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    fn args(&self, over: &[(&str, &str)], extra: &[&str]) -> Vec<String> {
        let mut flags: Vec<(String, String)> = [
            ("--before", self.p("a.exr")),
            ("--after", self.p("astar.exr")),
            ("--target", self.p("b.png")),
            ("--before-landmarks", self.p("a.pts")),
            ("--target-landmarks", self.p("b.pts")),
            ("-o", self.p("out.exr")),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        for (k, v) in over {
            match flags.iter_mut().find(|(f, _)| f == k) {
                Some(slot) => slot.1 = v.to_string(),
                None => flags.push((k.to_string(), v.to_string())),
            }
        }
        let mut args: Vec<String> = vec!["transfer".into(), "--lips-cover".into(), "0.4".into()];
        for (k, v) in flags {
            args.push(k);
            args.push(v);
        }
        args.extend(extra.iter().map(|s| s.to_string()));
        args
    }
    fn transfer(&self, over: &[(&str, &str)], extra: &[&str]) -> Run {
        cosmetic(&self.args(over, extra), &[])
    }
    fn files(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

#[test]
fn transfer_through_oiio_and_ocio_equals_the_native_path() {
    let s = Scratch::new();
    for texture in ["1", "0.5"] {
        let nat = s.transfer(&[("-o", &s.p("native.exr"))], &["--io", "native", "--texture", texture]);
        assert_eq!(nat.code, 0, "{}", nat.stderr);
        let studio = s.transfer(
            &[("-o", &s.p("studio.exr"))],
            &["--io", "oiio", "--ocio", CONFIG, "--texture", texture],
        );
        assert_eq!(studio.code, 0, "{}", studio.stderr);
        let env = cosmetic(
            &s.args(&[("-o", &s.p("env.exr"))], &["--io", "oiio", "--texture", texture]),
            &[("OCIO", CONFIG)],
        );
        assert_eq!(env.code, 0, "{}", env.stderr);
        let a = read_image(&s.path("native.exr"), &native()).unwrap();
        let b = read_image(&s.path("studio.exr"), &native()).unwrap();
        let c = read_image(&s.path("env.exr"), &native()).unwrap();
        let d = max_abs(&a, &b);
        println!("transfer --texture {texture}: max |native - oiio+ocio| = {d:e}");
        assert!(d <= 1e-5, "{d:e}");
        assert_eq!(b.pixels(), c.pixels(), "--ocio and $OCIO differ");
        assert_eq!(b.space, ColourSpace::LinRec709);
        assert_eq!(attr(&b, SPACE_ATTRIBUTE), Some(&AttrValue::Text("lin_rec709".into())));
        // PNG out: sRGB through OCIO, 16-bit grid.
        let png = s.transfer(
            &[("-o", &s.p("studio.png"))],
            &["--io", "oiio", "--ocio", CONFIG, "--texture", texture],
        );
        assert_eq!(png.code, 0, "{}", png.stderr);
        let png_native = s.transfer(&[("-o", &s.p("native.png"))], &["--io", "native", "--texture", texture]);
        assert_eq!(png_native.code, 0, "{}", png_native.stderr);
        let d = max_abs(
            &read_image(&s.path("studio.png"), &native()).unwrap(),
            &read_image(&s.path("native.png"), &native()).unwrap(),
        );
        println!("transfer --texture {texture} PNG: max |native - oiio+ocio| = {d:e}");
        assert!(d <= 1.5 / 65535.0, "{d:e}");
    }
}

#[test]
fn acescg_plate_keeps_space_attributes_chromaticities_and_windows() {
    let s = Scratch::new();
    let src = plate(ColourSpace::AcesCg);
    // The landmarks are in the data window's pixel coordinates (B is never resampled).
    cosmetic_oiio::write_image(s.path("plate.exr"), &to_oiio(&src), &Default::default()).unwrap();
    let run = s.transfer(&[("--target", &s.p("plate.exr"))], &["--io", "oiio", "--ocio", CONFIG, "--half"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let out = cosmetic_oiio::read_image(s.path("out.exr"), None).unwrap();
    let inp = cosmetic_oiio::read_image(s.path("plate.exr"), None).unwrap();
    assert_eq!(out.data_window, inp.data_window);
    assert_eq!(out.display_window, inp.display_window);
    assert_eq!(out.attribute("chromaticities"), inp.attribute("chromaticities"));
    assert_eq!(out.sample_format, cosmetic_oiio::SampleFormat::Half);
    for name in [
        "shot",
        "cam:focal",
        "frame",
        "plate:offset",
        "worldtocamera",
        "reviewers",
        "Copyright",
        "FramesPerSecond",
    ] {
        assert_eq!(out.attribute(name), inp.attribute(name), "{name}");
    }
    assert_eq!(out.attribute(SPACE_ATTRIBUTE).and_then(|a| a.as_str()), Some("acescg"));
    assert!(out.attribute("cosmetic/parameters").is_some());
    assert_eq!(out.channels, ["R", "G", "B", "A"]);
    // Away from the face B is unchanged (to half precision, after ACEScg → lin → ACEScg).
    let back = read_image(&s.path("out.exr"), &native()).unwrap();
    assert_eq!(back.space, ColourSpace::AcesCg);
    let corner = |img: &Image| img.get(2, 2);
    let (a, b) = (corner(&back), corner(&src));
    for k in 0..3 {
        assert!((a[k] - b[k]).abs() <= 1e-3 * b[k].abs().max(1e-2), "{a:?} vs {b:?}");
    }
}

fn to_oiio(img: &Image) -> cosmetic_oiio::ImageData {
    // Written by the core's OIIO backend into a scratch file, read back as plain data.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.exr");
    write_image(&p, img, &WriteOptions { backend: Backend::Oiio, ..Default::default() }).unwrap();
    cosmetic_oiio::read_image(&p, None).unwrap()
}

#[test]
fn broken_ocio_config_is_refused_and_nothing_is_written() {
    let s = Scratch::new();
    std::fs::write(s.path("broken.ocio"), "ocio_profile_version: 2.1\nroles: [this is: not valid\n").unwrap();
    let before = s.files();
    for (cfg, needle) in [(s.p("broken.ocio"), "broken.ocio"), (s.p("missing.ocio"), "missing.ocio")] {
        let run = s.transfer(&[], &["--ocio", &cfg]);
        assert_ne!(run.code, 0, "{}", run.stderr);
        assert!(run.stderr.contains(needle), "{}", run.stderr);
        assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
        assert_eq!(s.files(), before, "something was written");
        println!("{needle}: exit {} — {}", run.code, run.stderr.trim());
    }
    let env = cosmetic(&s.args(&[], &[]), &[("OCIO", &s.p("broken.ocio"))]);
    assert_ne!(env.code, 0);
    assert!(env.stderr.contains("broken.ocio"), "{}", env.stderr);
    assert_eq!(s.files(), before);
}

#[test]
fn unknown_colour_space_names_the_space_and_the_config() {
    let s = Scratch::new();
    let before = s.files();
    for flag in ["--input-space", "--output-space"] {
        let run = s.transfer(&[], &["--ocio", CONFIG, flag, "prophoto"]);
        assert_eq!(run.code, 2, "{}", run.stderr);
        assert!(run.stderr.contains("'prophoto'") && run.stderr.contains("cosmetic.ocio"), "{}", run.stderr);
        assert!(run.stderr.contains("acescg"), "lists the config's spaces: {}", run.stderr);
        assert_eq!(s.files(), before);
    }
    // Config names, aliases and roles are accepted.
    let run = s.transfer(&[], &["--ocio", CONFIG, "--output-space", "ACES - ACEScg"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(read_image(&s.path("out.exr"), &native()).unwrap().space, ColourSpace::AcesCg);
    let run =
        s.transfer(&[("-o", &s.p("il.exr"))], &["--ocio", CONFIG, "--output-space", "aces_interchange"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(read_image(&s.path("il.exr"), &native()).unwrap().space, ColourSpace::Aces2065_1);
}

// ---- the sRGB toe and values below zero: the rules the built-in follows ----

/// The built-in sRGB is IEC 61966-2-1 to the letter (break 0.04045 / 0.0031308, slope
/// 12.92); `cosmetic.ocio`'s ExponentWithLinearTransform has OCIO's exact tangent (break
/// 0.0392857 / 0.0030399, slope 12.9232). Over the toe the two differ by at most
/// 0.0032 × 0.00304 = 9.8e-6 encoding and 7.6e-7 decoding (README "Colour"); this checks
/// exactly that band, finely sampled, plus the IEC constants of the built-in.
#[test]
fn srgb_toe_builtin_is_iec_and_config_within_the_slope_difference() {
    use cosmetic::colour::{linear_to_srgb, srgb_to_linear};
    assert_eq!(linear_to_srgb(0.003_130_8), 0.003_130_8 * 12.92);
    assert_eq!(srgb_to_linear(0.04045), 0.04045 / 12.92);
    assert_eq!(linear_to_srgb(0.001), 0.001 * 12.92);
    let cfg = config(Optimization::None);
    let n = 20_001;
    let mut worst = [0.0f32; 2];
    for (k, (from, to, top)) in [
        (ColourSpace::LinRec709, ColourSpace::Srgb, 0.01f32),
        (ColourSpace::Srgb, ColourSpace::LinRec709, 0.1),
    ]
    .into_iter()
    .enumerate()
    {
        let input: Vec<[f32; 3]> = (0..n).map(|i| [top * i as f32 / (n - 1) as f32; 3]).collect();
        worst[k] = max_diff(&cfg, &input, from, to);
    }
    println!("sRGB toe: max |built-in - cosmetic.ocio| encode {:.3e}, decode {:.3e}", worst[0], worst[1]);
    // Exact-arithmetic bounds plus one f32 ulp of the values involved.
    assert!(worst[0] <= 9.8e-6 + 1e-8, "encode {:e}", worst[0]);
    assert!(worst[1] <= 7.6e-7 + 1e-8, "decode {:e}", worst[1]);
}

/// Below zero both paths are odd-extended ("mirror"): f(−x) = −f(x), i.e. out-of-gamut
/// negatives after ACEScg → sRGB encode like their magnitude with a minus sign, and
/// decode back to the same linear value. Built-in and config agree on it to the toe
/// bound, on every channel, far below the toe too.
#[test]
fn srgb_below_zero_is_mirrored_in_builtin_and_config() {
    use cosmetic::colour::{linear_to_srgb, srgb_to_linear};
    for v in [0.0005f32, 0.003, 0.01, 0.2, 1.0, 7.5] {
        assert_eq!(linear_to_srgb(-v), -linear_to_srgb(v));
        assert_eq!(srgb_to_linear(-v), -srgb_to_linear(v));
    }
    let cfg = config(Optimization::Lossless);
    // Saturated ACEScg colours whose Rec.709 has negatives down to about -1.
    let input: Vec<[f32; 3]> = (0..4096)
        .map(|i| {
            let t = i as f32 / 4095.0;
            [0.02 + 0.5 * t, 1.2 * (1.0 - t), 0.01 + 2.0 * t * t]
        })
        .collect();
    let conv = Conversion::new(ColourSpace::AcesCg, ColourSpace::Srgb);
    let negatives = input.iter().flat_map(|p| conv.apply(*p)).filter(|v| *v < -0.05).count();
    assert!(negatives > 500, "the ramp must reach well below the toe ({negatives})");
    let enc = max_diff(&cfg, &input, ColourSpace::AcesCg, ColourSpace::Srgb);
    let encoded: Vec<[f32; 3]> = input.iter().map(|p| conv.apply(*p)).collect();
    let dec = max_diff(&cfg, &encoded, ColourSpace::Srgb, ColourSpace::AcesCg);
    println!(
        "below zero (ACEScg -> sRGB -> ACEScg): max |built-in - config| encode {enc:.2e}, decode {dec:.2e}"
    );
    assert!(enc <= 1e-5, "{enc:e}");
    assert!(dec <= 1e-5, "{dec:e}");
}

// ---- bad input through the CLI: message names the file, exit code, nothing written ----

#[test]
fn studio_bad_inputs_name_the_file_and_leave_nothing() {
    let s = Scratch::new();
    let face = common::face("eileen_collins_nasa").image;
    write_image(&s.path("plate.exr"), &face, &WriteOptions::default()).unwrap();
    let bytes = std::fs::read(s.path("plate.exr")).unwrap();
    std::fs::write(s.path("cut.exr"), &bytes[..bytes.len() / 3]).unwrap();
    std::fs::write(s.path("junk.dpx"), b"SDPX but not really a DPX file").unwrap();
    let (w, h) = face.dimensions();
    let mut layered = cosmetic_oiio::ImageData::new(
        w as u32,
        h as u32,
        &["R", "G", "B", "diffuse.R", "diffuse.G", "diffuse.B"],
    );
    for (i, p) in face.pixels().iter().enumerate() {
        layered.data[i * 6..i * 6 + 3].copy_from_slice(p);
        layered.data[i * 6 + 3..i * 6 + 6].copy_from_slice(p);
    }
    cosmetic_oiio::write_image(s.path("aovs.exr"), &layered, &Default::default()).unwrap();
    std::fs::write(
        s.path("noroles.ocio"),
        "ocio_profile_version: 2\nroles:\n  default: a\ndisplays:\n  d:\n    - !<View> {name: v, colorspace: a}\ncolorspaces:\n  - !<ColorSpace> {name: a}\n",
    )
    .unwrap();
    std::fs::write(s.path("empty.ocio"), "").unwrap();
    let before = s.files();
    let (empty, noroles) = (s.p("empty.ocio"), s.p("noroles.ocio"));
    // (what, flags replaced, flags added, exit code, words the message must contain)
    type Case<'a> = (&'a str, Vec<(&'a str, String)>, Vec<&'a str>, i32, Vec<String>);
    let cases: Vec<Case> = vec![
        (
            "missing config",
            vec![],
            vec!["--ocio", "/nonexistent/studio.ocio"],
            3,
            vec!["/nonexistent/studio.ocio".into()],
        ),
        ("empty config", vec![], vec!["--ocio", &empty], 2, vec!["empty.ocio".into()]),
        (
            "config without scene_linear",
            vec![],
            vec!["--ocio", &noroles],
            2,
            vec!["noroles.ocio".into(), "scene_linear".into()],
        ),
        (
            "unknown role",
            vec![],
            vec!["--ocio", CONFIG, "--input-space", "matte_painting"],
            2,
            vec!["'matte_painting'".into(), "cosmetic.ocio".into()],
        ),
        (
            "truncated EXR via OIIO",
            vec![("--target", s.p("cut.exr"))],
            vec!["--io", "oiio"],
            4,
            vec!["cut.exr".into()],
        ),
        ("junk DPX", vec![("--target", s.p("junk.dpx"))], vec![], 4, vec!["junk.dpx".into()]),
        (
            "missing file via OIIO",
            vec![("--target", s.p("gone.exr"))],
            vec!["--io", "oiio"],
            3,
            vec!["gone.exr".into()],
        ),
        (
            "missing layer",
            vec![("--target", s.p("aovs.exr"))],
            vec!["--layer", "beauty"],
            4,
            vec!["aovs.exr".into(), "'beauty'".into(), "diffuse".into()],
        ),
    ];
    for (what, over, extra, code, needles) in cases {
        let over: Vec<(&str, &str)> = over.iter().map(|(k, v)| (*k, v.as_str())).collect();
        let run = s.transfer(&over, &extra);
        println!("{what}: exit {} — {}", run.code, run.stderr.trim());
        assert_eq!(run.code, code, "{what}: {}", run.stderr);
        for n in needles {
            assert!(run.stderr.contains(&n), "{what}: message lacks {n}: {}", run.stderr);
        }
        assert!(!run.stderr.contains("panicked"), "{what}: {}", run.stderr);
        assert_eq!(s.files(), before, "{what}: something was written");
    }
    // OpenImageIO that cannot be loaded (it is loaded on first use): a clear error
    // naming the file, not a crash at start-up; the native path still works.
    let bad = cosmetic(
        &s.args(&[("--target", &s.p("plate.exr"))], &["--io", "oiio"]),
        &[("COSMETIC_OIIO_SHIM", "/nonexistent/libcosmetic_oiio_shim.so")],
    );
    println!("unloadable OIIO: exit {} — {}", bad.code, bad.stderr.trim());
    assert_ne!(bad.code, 0);
    // The first file read through OIIO is A (a.exr).
    assert!(bad.stderr.contains("a.exr") && bad.stderr.contains("COSMETIC_OIIO_SHIM"), "{}", bad.stderr);
    assert!(bad.stderr.contains("--io native"), "names the fix: {}", bad.stderr);
    assert_eq!(s.files(), before);
    let native = cosmetic(
        &s.args(&[("--target", &s.p("plate.exr"))], &["--io", "native"]),
        &[("COSMETIC_OIIO_SHIM", "/nonexistent/libcosmetic_oiio_shim.so")],
    );
    assert_eq!(native.code, 0, "{}", native.stderr);
}

#[test]
fn version_names_the_backends() {
    let out = Command::new(env!("CARGO_BIN_EXE_cosmetic")).arg("--version").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    println!("{text}");
    assert!(out.status.success());
    assert!(text.starts_with(&format!("cosmetic {}", env!("CARGO_PKG_VERSION"))), "{text}");
    assert!(text.contains(&format!("OpenImageIO {}", cosmetic_oiio::BUILT_AGAINST)), "{text}");
    assert!(text.contains(&format!("OpenColorIO {}", cosmetic_ocio::version())), "{text}");
    assert!(text.contains("native") && text.contains("built-in"), "{text}");
}
