//! `cosmetic style` and `cosmetic batch` from the command line (issue 5): a small
//! generated sequence (the public-domain Collins face, the project's painted look as
//! A*), one corrupt frame, resume with --skip-existing, byte-identical output whatever
//! the thread count or chunking, landmark smoothing against jitter, presets.

mod common;

use common::{cosmetic, data, Run};
use cosmetic::image::AttrValue;
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::landmarks::Landmarks;
use cosmetic::masks::evaluation_face;
use cosmetic::style::{ExtractOptions, Style};
use cosmetic::synth::Look;
use glam::Vec2;
use std::path::{Path, PathBuf};

fn write_pts(path: &Path, lm: &Landmarks) {
    let mut s = String::from("version: 1\nn_points: 68\n{\n");
    for p in lm.points() {
        s.push_str(&format!("{:.4} {:.4}\n", p.x, p.y));
    }
    s.push_str("}\n");
    std::fs::write(path, s).unwrap();
}

/// A folder with `plates/b.####.exr` + `.pts` (frames 1001..), a style and an A/A* pair.
struct Shot {
    dir: tempfile::TempDir,
}

impl Shot {
    fn new(frames: usize, jitter: f32) -> Shot {
        let dir = tempfile::tempdir().unwrap();
        let a = common::face("eileen_collins_nasa");
        let a_star = common::painted(&a, &Look::EVENING);
        std::fs::create_dir(dir.path().join("plates")).unwrap();
        // A deterministic LCG so the jitter is the same on every machine.
        let mut seed = 0x2545_f491_u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
        };
        for k in 0..frames {
            let f = 1001 + k;
            let mut img = a.image.scaled(1.0 + 0.01 * k as f32);
            img.attributes.push(("shot/name".into(), AttrValue::Text("sh010".into())));
            write_image(&dir.path().join(format!("plates/b.{f}.exr")), &img, &WriteOptions::default())
                .unwrap();
            let lm = if jitter > 0.0 {
                let shift = Vec2::new(rnd(), rnd()) * jitter;
                let noise: Vec<Vec2> = (0..68).map(|_| Vec2::new(rnd(), rnd()) * (0.5 * jitter)).collect();
                let pts = a.landmarks.points().iter().zip(&noise).map(|(p, n)| *p + shift + *n).collect();
                Landmarks::new(pts).unwrap()
            } else {
                a.landmarks.clone()
            };
            write_pts(&dir.path().join(format!("plates/b.{f}.pts")), &lm);
        }
        write_image(&dir.path().join("a.exr"), &a.image, &WriteOptions::default()).unwrap();
        write_image(&dir.path().join("astar.exr"), &a_star.image, &WriteOptions::default()).unwrap();
        std::fs::copy(data("eileen_collins_nasa.pts"), dir.path().join("a.pts")).unwrap();
        let options = ExtractOptions { resolution: 256, ..ExtractOptions::default() };
        let style = Style::extract(&a, &a_star, &options, ["a.exr", "astar.exr"]).unwrap();
        style.write(&dir.path().join("evening.style.exr")).unwrap();
        let natural = common::painted(&a, &Look::NATURAL);
        Style::extract(&a, &natural, &options, ["a.exr", "natural"])
            .unwrap()
            .write(&dir.path().join("natural.style.exr"))
            .unwrap();
        Shot { dir }
    }
    fn p(&self, name: &str) -> String {
        self.dir.path().join(name).to_string_lossy().into_owned()
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    fn batch(&self, out: &str, extra: &[&str]) -> Run {
        std::fs::create_dir_all(self.path(out)).unwrap();
        let (target, lms, o) =
            (self.p("plates/b.####.exr"), self.p("plates/b.%04d.pts"), self.p(&format!("{out}/b.####.exr")));
        let mut args = vec!["batch", "--target", &target, "--target-landmarks", &lms, "-o", &o];
        args.extend_from_slice(extra);
        cosmetic(&args)
    }
    fn outputs(&self, out: &str) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.path(out))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

#[test]
fn a_corrupt_frame_is_reported_and_the_batch_carries_on_then_resumes() {
    let shot = Shot::new(6, 0.0);
    std::fs::write(shot.path("plates/b.1003.exr"), b"this is not an EXR file").unwrap();
    let style = shot.p("evening.style.exr");
    let r = shot.batch("out", &["--style", &style, "--frames", "1001-1006", "--jobs", "2"]);
    assert_ne!(r.code, 0, "{}", r.stderr);
    assert_eq!(shot.outputs("out"), ["b.1001.exr", "b.1002.exr", "b.1004.exr", "b.1005.exr", "b.1006.exr"]);
    assert!(r.stderr.contains("5 written, 0 skipped (existing), 1 failed"), "{}", r.stderr);
    assert!(r.stderr.contains("failed frame 1003") && r.stderr.contains("b.1003.exr"), "{}", r.stderr);
    // Attributes of the plate kept, provenance added.
    let out = read_image(&shot.path("out/b.1002.exr"), &ReadOptions::default()).unwrap();
    let attr = |k: &str| out.attributes.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
    assert_eq!(attr("shot/name"), Some(AttrValue::Text("sh010".into())));
    assert_eq!(attr("cosmetic/frame"), Some(AttrValue::Int(1002)));
    assert!(
        matches!(attr("cosmetic/style/lips"), Some(AttrValue::Text(t)) if t.ends_with("evening.style.exr"))
    );
    assert!(attr("cosmetic/parameters").is_some() && attr("cosmetic/version").is_some());

    // Repair the frame, damage another output (cut short) and resume: only 1003 and the
    // damaged 1005 are computed, the others are left alone.
    let good = read_image(&shot.path("plates/b.1002.exr"), &ReadOptions::default()).unwrap();
    write_image(&shot.path("plates/b.1003.exr"), &good, &WriteOptions::default()).unwrap();
    let whole = std::fs::read(shot.path("out/b.1005.exr")).unwrap();
    std::fs::write(shot.path("out/b.1005.exr"), &whole[..whole.len() / 2]).unwrap();
    let mtime = |f: &str| std::fs::metadata(shot.path(f)).unwrap().modified().unwrap();
    let before: Vec<_> = ["out/b.1001.exr", "out/b.1006.exr"].iter().map(|f| mtime(f)).collect();
    std::thread::sleep(std::time::Duration::from_millis(20));
    let r = shot.batch("out", &["--style", &style, "--frames", "1001-1006", "--skip-existing"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("2 written, 4 skipped (existing), 0 failed"), "{}", r.stderr);
    assert!(r.stderr.contains("frame 1005") && r.stderr.contains("does not pass --verify"), "{}", r.stderr);
    let after: Vec<_> = ["out/b.1001.exr", "out/b.1006.exr"].iter().map(|f| mtime(f)).collect();
    assert_eq!(before, after);
    assert_eq!(shot.outputs("out").len(), 6);
    assert_eq!(std::fs::read(shot.path("out/b.1005.exr")).unwrap(), whole, "re-rendered frame differs");
    // The style spelled another way is the same style: provenance paths are canonical.
    let other_spelling = shot.p("plates/../evening.style.exr");
    let v = shot.batch("out", &["--style", &other_spelling, "--frames", "1001-1006", "--verify"]);
    assert_eq!(v.code, 0, "{}", v.stderr);
    assert!(v.stderr.contains("6 frames: 6 complete"), "{}", v.stderr);
    // Plain progress lines when stderr is not a terminal.
    assert!(r.stderr.contains("frames/s") && r.stderr.contains("ETA"), "{}", r.stderr);
}

#[test]
fn output_is_byte_identical_whatever_the_threads_or_chunks() {
    let shot = Shot::new(5, 0.8);
    let (ev, nat) = (shot.p("evening.style.exr"), shot.p("natural.style.exr"));
    let look = [
        "--style",
        &nat,
        "--lips-style",
        &ev,
        "--frames",
        "1001-1005",
        "--smooth-landmarks",
        "1",
        "--texture",
        "0.7",
    ];
    let r = shot.batch("j1", &[&look[..], &["--jobs", "1"]].concat());
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = shot.batch("j3", &[&look[..], &["--jobs", "3"]].concat());
    assert_eq!(r.code, 0, "{}", r.stderr);
    for chunk in ["1/2", "2/2"] {
        let r = shot.batch("chunked", &[&look[..], &["--jobs", "2", "--chunk", chunk]].concat());
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    assert_eq!(shot.outputs("j1").len(), 5);
    for f in shot.outputs("j1") {
        let one = std::fs::read(shot.path(&format!("j1/{f}"))).unwrap();
        assert!(one == std::fs::read(shot.path(&format!("j3/{f}"))).unwrap(), "{f}: --jobs 1 vs 3 differ");
        assert!(one == std::fs::read(shot.path(&format!("chunked/{f}"))).unwrap(), "{f}: chunked differs");
    }
    // A chunk beyond the frames has nothing to do and says so.
    let r = shot.batch("empty", &["--style", &ev, "--frames", "1001-1002", "--chunk", "3/3"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("nothing to do"), "{}", r.stderr);
}

#[test]
fn an_example_pair_works_like_transfer_per_frame() {
    let shot = Shot::new(2, 0.0);
    let (a, astar, apts) = (shot.p("a.exr"), shot.p("astar.exr"), shot.p("a.pts"));
    let r = shot.batch(
        "pair",
        &[
            "--before",
            &a,
            "--after",
            &astar,
            "--before-landmarks",
            &apts,
            "--frames",
            "1001,1002",
            "--jobs",
            "1",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    // The pair is prepared once for the batch: its exposure gain is said once.
    assert_eq!(r.stderr.matches("exposure of A* relative to A").count(), 1, "{}", r.stderr);
    let t = shot.p("t.exr");
    let r = cosmetic(&[
        "transfer",
        "--before",
        &a,
        "--after",
        &astar,
        "--before-landmarks",
        &apts,
        "--target",
        &shot.p("plates/b.1002.exr"),
        "--target-landmarks",
        &shot.p("plates/b.1002.pts"),
        "-o",
        &t,
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let x = read_image(&shot.path("pair/b.1002.exr"), &ReadOptions::default()).unwrap();
    let y = read_image(&shot.path("t.exr"), &ReadOptions::default()).unwrap();
    assert_eq!(x.pixels(), y.pixels());
    // A pair and a style at once is refused.
    let r = shot.batch(
        "x",
        &["--before", &a, "--after", &astar, "--before-landmarks", &apts, "--style", &a, "--frames", "1001"],
    );
    assert_ne!(r.code, 0);
    // A pattern without a frame token for the output is refused before any work.
    let r = cosmetic(&[
        "batch",
        "--style",
        &shot.p("evening.style.exr"),
        "--target",
        &shot.p("plates/b.####.exr"),
        "--target-landmarks",
        &shot.p("plates/b.####.pts"),
        "--frames",
        "1001-1002",
        "-o",
        &shot.p("out.exr"),
    ]);
    assert_ne!(r.code, 0);
    assert!(r.stderr.contains("no frame token"), "{}", r.stderr);
}

/// Mean absolute frame-to-frame difference over the face of a static plate.
fn crawl(shot: &Shot, out: &str, frames: usize) -> f64 {
    let a = common::face("eileen_collins_nasa");
    let (w, h) = a.image.dimensions();
    let face = evaluation_face(a.landmarks.points(), w, h);
    let load = |f: usize| {
        let img = read_image(&shot.path(&format!("{out}/b.{f}.exr")), &ReadOptions::default()).unwrap();
        // Undo the per-frame exposure step of the plates.
        img.scaled(1.0 / (1.0 + 0.01 * (f - 1001) as f32))
    };
    let mut total = 0.0;
    for f in 1001..1000 + frames {
        let (x, y) = (load(f), load(f + 1));
        let (mut s, mut n) = (0.0f64, 0usize);
        for i in (0..w * h).filter(|&i| face.data()[i] > 0.0) {
            for k in 0..3 {
                s += (x.pixels()[i][k] - y.pixels()[i][k]).abs() as f64;
            }
            n += 3;
        }
        total += s / n as f64;
    }
    total / (frames - 1) as f64
}

#[test]
fn smoothing_landmarks_reduces_crawl_on_a_jittered_sequence() {
    let frames = 8;
    let shot = Shot::new(frames, 1.5);
    let ev = shot.p("evening.style.exr");
    let spec = format!("1001-{}", 1000 + frames);
    let r = shot.batch("raw", &["--style", &ev, "--frames", &spec]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = shot.batch("smooth", &["--style", &ev, "--frames", &spec, "--smooth-landmarks", "3"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let (raw, smooth) = (crawl(&shot, "raw", frames), crawl(&shot, "smooth", frames));
    eprintln!("frame-to-frame mean |Δ| over the face: raw {raw:.5}, smoothed (N = 3) {smooth:.5}");
    assert!(smooth < 0.6 * raw, "smoothed {smooth} vs raw {raw}");
}

#[test]
fn style_extract_and_apply_with_presets() {
    let shot = Shot::new(1, 0.0);
    let (a, astar, apts) = (shot.p("a.exr"), shot.p("astar.exr"), shot.p("a.pts"));
    let style = shot.p("cli.style.exr");
    let r = cosmetic(&[
        "style",
        "extract",
        "--before",
        &a,
        "--after",
        &astar,
        "--before-landmarks",
        &apts,
        "-o",
        &style,
        "--resolution",
        "256",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let (b, bpts) = (shot.p("plates/b.1001.exr"), shot.p("plates/b.1001.pts"));
    let out = shot.p("out.exr");
    let natural = shot.p("natural.style.exr");
    let r = cosmetic(&[
        "style",
        "apply",
        "--style",
        &style,
        "--lips-style",
        &natural,
        "--lips-cover",
        "0.3",
        "--target",
        &b,
        "--target-landmarks",
        &bpts,
        "-o",
        &out,
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let img = read_image(&shot.path("out.exr"), &ReadOptions::default()).unwrap();
    let attr = |k: &str| img.attributes.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
    assert!(
        matches!(attr("cosmetic/style/lips"), Some(AttrValue::Text(t)) if t.ends_with("natural.style.exr"))
    );
    assert!(matches!(attr("cosmetic/style/skin"), Some(AttrValue::Text(t)) if t.ends_with("cli.style.exr")));

    // A preset naming the same styles (relative paths) gives the same image.
    std::fs::write(
        shot.path("look.toml"),
        "style = \"cli.style.exr\"\n\n[lips]\nstyle = \"natural.style.exr\"\ncover = 0.3\n",
    )
    .unwrap();
    let out2 = shot.p("out2.exr");
    let r = cosmetic(&[
        "style",
        "apply",
        "--preset",
        &shot.p("look.toml"),
        "--target",
        &b,
        "--target-landmarks",
        &bpts,
        "-o",
        &out2,
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let img2 = read_image(&shot.path("out2.exr"), &ReadOptions::default()).unwrap();
    assert_eq!(img.pixels(), img2.pixels());

    // A bad preset: the error names the file and the line; nothing written.
    std::fs::write(shot.path("bad.toml"), "style = \"cli.style.exr\"\n[lips]\ncover = 2.0\n").unwrap();
    let out3 = shot.p("out3.exr");
    let r = cosmetic(&[
        "style",
        "apply",
        "--preset",
        &shot.p("bad.toml"),
        "--target",
        &b,
        "--target-landmarks",
        &bpts,
        "-o",
        &out3,
    ]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert!(
        r.stderr.contains("bad.toml: line 3, column 9") && r.stderr.contains("lips cover"),
        "{}",
        r.stderr
    );
    assert!(!shot.path("out3.exr").exists());

    // A plate given as a style: a clear error.
    let r = cosmetic(&[
        "style",
        "apply",
        "--style",
        &b,
        "--target",
        &b,
        "--target-landmarks",
        &bpts,
        "-o",
        &out3,
    ]);
    assert_ne!(r.code, 0);
    assert!(r.stderr.contains("not a cosmetic style"), "{}", r.stderr);
    // No style at all.
    let r = cosmetic(&["style", "apply", "--target", &b, "--target-landmarks", &bpts, "-o", &out3]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--style"), "{}", r.stderr);
}

#[test]
fn a_contact_sheet_shows_the_face_in_every_style() {
    let shot = Shot::new(1, 0.0);
    let (b, bpts) = (shot.p("plates/b.1001.exr"), shot.p("plates/b.1001.pts"));
    let (ev, nat) = (shot.p("evening.style.exr"), shot.p("natural.style.exr"));
    let out = shot.p("sheet.png");
    let r = cosmetic(&[
        "sheet",
        "--target",
        &b,
        "--target-landmarks",
        &bpts,
        "--style",
        &ev,
        "--style",
        &nat,
        "--cell",
        "128",
        "-o",
        &out,
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let img = read_image(&shot.path("sheet.png"), &ReadOptions::default()).unwrap();
    // Three tiles (B, evening, natural) in a 2 x 2 grid: 128 px cells, 4 px gaps, 11 px labels.
    assert_eq!(img.dimensions(), (2 * 128 + 3 * 4, 2 * (128 + 11) + 3 * 4));
    assert_eq!(img.space, cosmetic::colour::ColourSpace::Srgb);
    // The evening tile differs from the original tile; labels are drawn.
    let tile = |k: usize, x: usize, y: usize| img.get(4 + (k % 2) * 132 + x, 4 + (k / 2) * 143 + y);
    let differs = (0..128)
        .flat_map(|y| (0..128).map(move |x| (x, y)))
        .filter(|&(x, y)| tile(0, x, y) != tile(1, x, y))
        .count();
    assert!(differs > 1000, "{differs}");
    let label_lit = (0..11)
        .flat_map(|y| (0..128).map(move |x| (x, y)))
        .filter(|&(x, y)| tile(1, x, 128 + y)[0] > 0.5)
        .count();
    assert!(label_lit > 30, "{label_lit}");
}

/// Issue 5 "Bad input": missing frames in a range, a landmark file missing for one
/// frame, an output pattern equal to the input pattern, a style from a newer format
/// version, a style whose pixels disagree with its canonical resolution, a preset
/// naming a style that does not exist. Each: exit code, a message naming the file and
/// the problem, nothing half-written (no output, no temporary file), inputs untouched.
#[test]
fn bad_sequences_styles_and_presets_are_refused_clearly() {
    let shot = Shot::new(4, 0.0);
    let ev = shot.p("evening.style.exr");
    let (target, lms) = (shot.p("plates/b.####.exr"), shot.p("plates/b.####.pts"));
    std::fs::remove_file(shot.path("plates/b.1002.exr")).unwrap();
    std::fs::remove_file(shot.path("plates/b.1004.pts")).unwrap();
    let r = shot.batch("out", &["--style", &ev, "--frames", "1001-1004", "--jobs", "2"]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("2 written, 0 skipped (existing), 2 failed"), "{}", r.stderr);
    for (frame, file) in [("1002", "b.1002.exr"), ("1004", "b.1004.pts")] {
        let line = r.stderr.lines().find(|l| l.contains(&format!("failed frame {frame}"))).unwrap_or("");
        assert!(line.contains(file) && line.contains("not found"), "{frame}: {}", r.stderr);
    }
    assert_eq!(shot.outputs("out"), ["b.1001.exr", "b.1003.exr"]);

    // Output pattern = input pattern (written differently), refused before any work even
    // when the first frame is one of the missing ones.
    let plate = std::fs::read(shot.path("plates/b.1003.exr")).unwrap();
    let same = shot.p("plates/b.%04d.exr");
    let args = ["batch", "--style", &ev, "--target", &target, "--target-landmarks", &lms, "-o", &same];
    let r = cosmetic(&[&args[..], &["--frames", "1002-1003"]].concat());
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("b.1003.exr") && r.stderr.contains("never overwritten"), "{}", r.stderr);
    assert_eq!(std::fs::read(shot.path("plates/b.1003.exr")).unwrap(), plate);
    assert!(!r.stderr.contains("frames/s"), "work started: {}", r.stderr);

    // A style from a newer cosmetic, and one whose pixels are not its stated resolution.
    let newer = shot.path("newer.style.exr");
    common::write_exr_with_format(&newer, Some("cosmetic-style 2"), None);
    let r = shot.batch("n", &["--style", newer.to_str().unwrap(), "--frames", "1001"]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    for needle in ["newer.style.exr", "cosmetic-style 2", "upgrade cosmetic"] {
        assert!(r.stderr.contains(needle), "{needle}: {}", r.stderr);
    }
    assert!(shot.outputs("n").is_empty());
    let odd = shot.path("odd.style.exr");
    common::write_exr_with_format(&odd, Some("cosmetic-style 1"), Some(256));
    let (b, bpts, out) = (shot.p("plates/b.1001.exr"), shot.p("plates/b.1001.pts"), shot.p("x.exr"));
    let apply = |style: &[&str]| {
        let args = ["style", "apply", "--target", &b, "--target-landmarks", &bpts, "-o", &out];
        cosmetic(&[&args[..], style].concat())
    };
    let r = apply(&["--style", odd.to_str().unwrap()]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert!(
        r.stderr.contains("odd.style.exr") && r.stderr.contains("4x4 but cosmetic/resolution says 256"),
        "{}",
        r.stderr
    );
    assert!(!shot.path("x.exr").exists());
    // Styles of different canonical resolutions mix: each is warped into B's frame on its own.
    let a = common::face("eileen_collins_nasa");
    let small = ExtractOptions { resolution: 128, ..ExtractOptions::default() };
    Style::extract(&a, &common::painted(&a, &Look::NATURAL), &small, ["a", "natural"])
        .unwrap()
        .write(&shot.path("natural128.style.exr"))
        .unwrap();
    let r = apply(&["--style", &ev, "--lips-style", &shot.p("natural128.style.exr")]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    std::fs::remove_file(shot.path("x.exr")).unwrap();

    // A preset naming a style that does not exist: the style and the preset are named.
    std::fs::write(
        shot.path("look.toml"),
        "style = \"evening.style.exr\"\n[lips]\nstyle = \"gone.style.exr\"\n",
    )
    .unwrap();
    let preset = shot.p("look.toml");
    for r in [apply(&["--preset", &preset]), shot.batch("p", &["--preset", &preset, "--frames", "1001"])] {
        assert_eq!(r.code, 3, "{}", r.stderr);
        assert!(
            r.stderr.contains("gone.style.exr")
                && r.stderr.contains("look.toml")
                && r.stderr.contains("lips")
                && r.stderr.contains("not found"),
            "{}",
            r.stderr
        );
    }
    assert!(!shot.path("x.exr").exists() && shot.outputs("p").is_empty());
}

/// `--memory-budget` bounds the frames in flight below `--jobs` and says so; the
/// output is the same.
#[test]
fn the_memory_budget_limits_frames_in_flight() {
    let shot = Shot::new(2, 0.0);
    let ev = shot.p("evening.style.exr");
    let r =
        shot.batch("m", &["--style", &ev, "--frames", "1001-1002", "--jobs", "2", "--memory-budget", "1"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr.contains("1 frame(s) at once, not 2") && r.stderr.contains("--memory-budget"),
        "{}",
        r.stderr
    );
    let r = shot.batch("n", &["--style", &ev, "--frames", "1001-1002", "--jobs", "2"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(!r.stderr.contains("at once"), "{}", r.stderr);
    for f in ["b.1001.exr", "b.1002.exr"] {
        assert!(
            std::fs::read(shot.path(&format!("m/{f}"))).unwrap()
                == std::fs::read(shot.path(&format!("n/{f}"))).unwrap()
        );
    }
}
