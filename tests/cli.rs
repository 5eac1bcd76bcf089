//! The `cosmetic` command line: a working run, and every bad input of the issue
//! giving a clear message (naming the file and the problem), a non-zero exit code and
//! nothing written — no output, no temporary file.

mod common;

use common::data;
use cosmetic::colour::ColourSpace;
use cosmetic::io::{write_image, WriteOptions};
use std::path::{Path, PathBuf};
use std::process::Command;

struct Run {
    code: i32,
    stderr: String,
    stdout: String,
}

fn cosmetic(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_cosmetic")).args(args).output().expect("run cosmetic");
    Run {
        code: out.status.code().unwrap_or(-1),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
    }
}

/// A scratch folder holding the small public-domain example pair (Collins, with the
/// project's painted look as A*) and its landmarks.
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
    /// `transfer` with the defaults, `over` replacing (flag, value) pairs.
    fn transfer(&self, over: &[(&str, &str)], extra: &[&str]) -> Run {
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
        let mut args: Vec<String> = vec!["transfer".into()];
        for (k, v) in flags {
            args.push(k);
            args.push(v);
        }
        args.extend(extra.iter().map(|s| s.to_string()));
        let refs: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        cosmetic(&refs)
    }
    /// Files in the folder other than the inputs.
    fn leftovers(&self, inputs: &[&str]) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| !["a.exr", "astar.exr", "a.pts", "b.png", "b.pts"].contains(&n.as_str()))
            .filter(|n| !inputs.contains(&n.as_str()))
            .collect();
        v.sort();
        v
    }
}

/// Asserts a failed run: exit code ≠ 0, each of `needles` in the message, nothing left.
fn assert_refused(s: &Scratch, run: &Run, needles: &[&str], inputs: &[&str]) {
    assert_ne!(run.code, 0, "should fail; stderr: {}", run.stderr);
    for n in needles {
        assert!(run.stderr.contains(n), "message lacks '{n}': {}", run.stderr);
    }
    assert!(!run.stderr.contains("panicked"), "panic: {}", run.stderr);
    assert_eq!(s.leftovers(inputs), Vec::<String>::new(), "files left behind");
}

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
fn missing_input_file() {
    let s = Scratch::new();
    let run = s.transfer(&[("--before", &s.p("nope.exr"))], &[]);
    assert_refused(&s, &run, &["nope.exr", "not found"], &[]);
}

#[test]
fn input_is_a_directory() {
    let s = Scratch::new();
    std::fs::create_dir(s.path("dir.png")).unwrap();
    let run = s.transfer(&[("--target", &s.p("dir.png"))], &[]);
    assert_refused(&s, &run, &["dir.png", "directory"], &["dir.png"]);
}

#[test]
fn truncated_exr() {
    let s = Scratch::new();
    let bytes = std::fs::read(s.path("a.exr")).unwrap();
    std::fs::write(s.path("cut.exr"), &bytes[..bytes.len() / 2]).unwrap();
    let run = s.transfer(&[("--before", &s.p("cut.exr"))], &[]);
    assert_refused(&s, &run, &["cut.exr"], &["cut.exr"]);
}

#[test]
fn not_an_image() {
    let s = Scratch::new();
    std::fs::write(s.path("junk.png"), b"this is not a png").unwrap();
    let run = s.transfer(&[("--target", &s.p("junk.png"))], &[]);
    assert_refused(&s, &run, &["junk.png"], &["junk.png"]);
}

#[test]
fn before_and_after_of_different_sizes() {
    let s = Scratch::new();
    let small = cosmetic::Image::new(100, 100, ColourSpace::LinRec709);
    write_image(&s.path("small.exr"), &small, &WriteOptions::default()).unwrap();
    let run = s.transfer(&[("--after", &s.p("small.exr"))], &[]);
    assert_refused(&s, &run, &["small.exr", "same photo size"], &["small.exr"]);
}

fn write_pts(path: &Path, pts: &[(f32, f32)]) {
    let mut t = format!("version: 1\nn_points: {}\n{{\n", pts.len());
    for (x, y) in pts {
        t.push_str(&format!("{x} {y}\n"));
    }
    t.push_str("}\n");
    std::fs::write(path, t).unwrap();
}

fn collins_points() -> Vec<(f32, f32)> {
    common::face("eileen_collins_nasa").landmarks.points().iter().map(|p| (p.x, p.y)).collect()
}

#[test]
fn wrong_landmark_count() {
    let s = Scratch::new();
    let mut p = collins_points();
    p.pop();
    write_pts(&s.path("short.pts"), &p);
    let run = s.transfer(&[("--target-landmarks", &s.p("short.pts"))], &[]);
    assert_refused(&s, &run, &["short.pts", "67"], &["short.pts"]);
}

#[test]
fn landmarks_outside_the_image() {
    let s = Scratch::new();
    let mut p = collins_points();
    p[8].1 += 500.0;
    write_pts(&s.path("out.pts"), &p);
    let run = s.transfer(&[("--target-landmarks", &s.p("out.pts"))], &[]);
    assert_refused(&s, &run, &["out.pts", "outside"], &["out.pts"]);
}

#[test]
fn swapped_eyes() {
    let s = Scratch::new();
    let mut p = collins_points();
    for i in 0..6 {
        p.swap(36 + i, 42 + i);
    }
    write_pts(&s.path("swap.pts"), &p);
    let run = s.transfer(&[("--before-landmarks", &s.p("swap.pts"))], &[]);
    assert_refused(&s, &run, &["swap.pts", "swapped"], &["swap.pts"]);
}

#[test]
fn folded_mesh() {
    let s = Scratch::new();
    let mut p = collins_points();
    // The whole jaw pulled across to the other side of the face.
    for q in p.iter_mut().take(8) {
        q.0 += 70.0;
    }
    write_pts(&s.path("fold.pts"), &p);
    let run = s.transfer(&[("--target-landmarks", &s.p("fold.pts"))], &[]);
    assert_refused(&s, &run, &["fold.pts", "folded"], &["fold.pts"]);
}

#[test]
fn collinear_landmarks() {
    let s = Scratch::new();
    let p: Vec<(f32, f32)> = (0..68).map(|i| (10.0 + i as f32, 100.0)).collect();
    write_pts(&s.path("line.pts"), &p);
    let run = s.transfer(&[("--target-landmarks", &s.p("line.pts"))], &[]);
    assert_refused(&s, &run, &["line.pts"], &["line.pts"]);
}

#[test]
fn nan_pixels_refused_or_repaired() {
    let s = Scratch::new();
    let mut img = cosmetic::io::read_image(&s.path("a.exr"), &Default::default()).unwrap();
    img.set(100, 120, [f32::NAN, 0.2, f32::INFINITY]);
    write_image(&s.path("nan.exr"), &img, &WriteOptions::default()).unwrap();
    let run = s.transfer(&[("--before", &s.p("nan.exr"))], &[]);
    assert_refused(&s, &run, &["nan.exr", "NaN", "--fix-nonfinite"], &["nan.exr"]);
    let run = s.transfer(&[("--before", &s.p("nan.exr"))], &["--fix-nonfinite"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("replaced 2"), "{}", run.stderr);
}

#[test]
fn unknown_colour_space() {
    let s = Scratch::new();
    let run = s.transfer(&[], &["--input-space", "prophoto"]);
    assert_refused(&s, &run, &["prophoto", "lin_rec709"], &[]);
    let run = s.transfer(&[], &["--working-space", "srgb"]);
    assert_refused(&s, &run, &["srgb", "not a linear"], &[]);
}

#[test]
fn parameters_out_of_range() {
    let s = Scratch::new();
    for (flag, value, needle) in [
        ("--amount", "1.5", "amount"),
        ("--lips-amount", "-0.1", "lips amount"),
        ("--cover", "2", "cover"),
        ("--texture", "-1", "texture"),
        ("--texture", "nan", "not a finite number"),
        ("--eyes-amount", "inf", "not a finite number"),
        ("--texture-scale", "0", "texture scale"),
    ] {
        let run = s.transfer(&[], &[flag, value]);
        assert_refused(&s, &run, &[needle], &[]);
    }
    let run = s.transfer(&[], &["--solver", "gauss-seidel"]);
    assert_refused(&s, &run, &["--iterations"], &[]);
}

#[test]
fn output_is_never_an_input() {
    let s = Scratch::new();
    let before = std::fs::read(s.path("b.png")).unwrap();
    let run = s.transfer(&[("-o", &s.p("b.png"))], &[]);
    assert_refused(&s, &run, &["b.png", "never overwritten"], &[]);
    assert_eq!(std::fs::read(s.path("b.png")).unwrap(), before);
}

#[test]
fn unknown_output_format_and_missing_folder() {
    let s = Scratch::new();
    let run = s.transfer(&[("-o", &s.p("out.bmpx"))], &[]);
    assert_refused(&s, &run, &["out.bmpx", "format"], &[]);
    let run = s.transfer(&[("-o", &s.p("no/such/dir/out.exr"))], &[]);
    assert_refused(&s, &run, &["out.exr", "folder"], &[]);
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
