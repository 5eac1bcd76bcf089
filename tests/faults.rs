//! Faults (issue 7): a batch killed with SIGKILL mid-frame then resumed with
//! `--skip-existing` (no partial file ever visible, every frame byte-identical to an
//! uninterrupted run), SIGINT during a batch (in-flight frames finish, the rest are not
//! started, the message says what finished, exit code 130), and an output disk that
//! fills mid-write (an ignored test: it mounts a small tmpfs, so it needs root; CI runs
//! it, see .ci/run).

mod common;

use common::cli::{cosmetic, Scratch};
use common::file_names;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A shot of `n` plates (the Collins face, exposure varied per frame) with landmarks
/// and a style, in a scratch folder.
fn shot(n: usize) -> (Scratch, String) {
    let s = Scratch::new();
    let a = common::face("eileen_collins_nasa");
    let a_star = common::painted(&a, &cosmetic::synth::Look::EVENING);
    std::fs::create_dir(s.path("plates")).unwrap();
    for k in 0..n {
        let img = a.image.scaled(1.0 + 0.01 * k as f32);
        let f = 1001 + k;
        cosmetic::io::write_image(&s.path(&format!("plates/b.{f}.exr")), &img, &Default::default()).unwrap();
    }
    let o = cosmetic::style::ExtractOptions { resolution: 128, ..Default::default() };
    cosmetic::style::Style::extract(&a, &a_star, &o, ["a", "astar"])
        .unwrap()
        .write(&s.path("look.style.exr"))
        .unwrap();
    let style = s.p("look.style.exr");
    (s, style)
}

fn batch_args(s: &Scratch, style: &str, out: &str, frames: &str, extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "batch",
        "--style",
        style,
        "--target",
        &s.p("plates/b.####.exr"),
        "--target-landmarks",
        &s.p("b.pts"),
        "--frames",
        frames,
        "-o",
        &s.p(&format!("{out}/b.####.exr")),
    ]
    .iter()
    .map(|a| a.to_string())
    .collect();
    v.extend(extra.iter().map(|a| a.to_string()));
    v
}

fn spawn(args: &[String]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_cosmetic"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start cosmetic")
}

/// Waits until `dir` holds at least `n` visible (non-dot) files.
fn wait_for_outputs(dir: &Path, n: usize, child: &mut Child) {
    let start = Instant::now();
    while file_names(dir).iter().filter(|f| !f.starts_with('.')).count() < n {
        assert!(child.try_wait().unwrap().is_none(), "the batch ended before it was interrupted");
        assert!(start.elapsed() < Duration::from_secs(300), "no output after 300 s");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A reference run of every frame, uninterrupted.
fn reference(s: &Scratch, style: &str, frames: &str) -> PathBuf {
    std::fs::create_dir_all(s.path("ref")).unwrap();
    let args = batch_args(s, style, "ref", frames, &["--jobs", "2"]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = cosmetic(&refs);
    assert_eq!(run.code, 0, "{}", run.stderr);
    s.path("ref")
}

/// Every visible file of `out` is complete: byte-identical to the reference frame.
fn assert_complete(out: &Path, reference: &Path) -> usize {
    let mut n = 0;
    for f in file_names(out).iter().filter(|f| !f.starts_with('.')) {
        let (a, b) = (std::fs::read(out.join(f)).unwrap(), std::fs::read(reference.join(f)).unwrap());
        assert!(a == b, "{f} differs from the uninterrupted run (partial or wrong)");
        n += 1;
    }
    n
}

#[test]
fn a_batch_killed_mid_frame_resumes_with_skip_existing() {
    // 16 frames: on a loaded machine the poll below can wake late, and with 8 the batch
    // once finished before the kill (session 8, two CI runs side by side on 2 cores).
    const N: usize = 16;
    let (s, style) = shot(N);
    let reference = reference(&s, &style, "1001-1016");
    std::fs::create_dir(s.path("out")).unwrap();
    let args = batch_args(&s, &style, "out", "1001-1016", &["--jobs", "1"]);
    let mut child = spawn(&args);
    wait_for_outputs(&s.path("out"), 2, &mut child);
    // Mid-frame: frame 3 is being computed or written.
    std::thread::sleep(Duration::from_millis(150));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let finished = assert_complete(&s.path("out"), &reference);
    assert!((2..N).contains(&finished), "{finished} frames finished before the kill");

    let mut resume = args.clone();
    resume.push("--skip-existing".into());
    let refs: Vec<&str> = resume.iter().map(String::as_str).collect();
    let run = cosmetic(&refs);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stderr.contains(&format!("{} written, {finished} skipped (existing), 0 failed", N - finished)),
        "{}",
        run.stderr
    );
    // All frames, each exactly the uninterrupted run's, and no temporary file left.
    assert_eq!(assert_complete(&s.path("out"), &reference), N);
    assert_eq!(file_names(&s.path("out")), file_names(&reference));
}

#[test]
fn sigint_stops_a_batch_cleanly_and_says_what_finished() {
    let (s, style) = shot(12);
    let reference = reference(&s, &style, "1001-1012");
    std::fs::create_dir(s.path("out")).unwrap();
    let args = batch_args(&s, &style, "out", "1001-1012", &["--jobs", "2"]);
    let mut child = spawn(&args);
    wait_for_outputs(&s.path("out"), 1, &mut child);
    let pid = child.id().to_string();
    let status = Command::new("kill").args(["-INT", &pid]).status().unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted:") && stderr.contains("--skip-existing"), "{stderr}");
    let finished = assert_complete(&s.path("out"), &reference);
    assert!(finished < 12, "the batch was not stopped: {stderr}");
    assert!(stderr.contains(&format!("interrupted: {finished} of 12 frames finished")), "{stderr}");
    // In-flight frames were finished or abandoned atomically: no temporary file.
    assert!(
        file_names(&s.path("out")).iter().all(|f| !f.starts_with('.')),
        "{:?}",
        file_names(&s.path("out"))
    );
}

/// Needs root (mount). Run: `cargo test --test faults -- --ignored disk_full`.
#[test]
#[ignore = "mounts a tmpfs: needs root; .ci/run runs it"]
fn disk_full_mid_write_leaves_nothing() {
    let s = Scratch::new();
    let mnt = s.path("full");
    std::fs::create_dir(&mnt).unwrap();
    // 128 KiB: the 195×242 float EXR (uncompressed, ≈ 570 KB) cannot fit.
    let mounted =
        Command::new("mount").args(["-t", "tmpfs", "-o", "size=128k", "tmpfs"]).arg(&mnt).status().unwrap();
    assert!(mounted.success(), "mount failed (not root?)");
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _guard = Unmount(mnt.clone());
    let out = mnt.join("out.exr");
    let run = s.transfer(&[("-o", out.to_str().unwrap())], &["--compression", "none"]);
    assert_eq!(run.code, 3, "{}", run.stderr);
    assert!(run.stderr.contains("out.exr") && run.stderr.contains("No space left"), "{}", run.stderr);
    assert_eq!(file_names(&mnt), Vec::<String>::new(), "partial or temporary file left on the full disk");
    // A batch onto the full disk: every frame fails, nothing is left, the exit is ≠ 0.
    let (shot_dir, style) = shot(2);
    let o = format!("{}/b.####.exr", mnt.display());
    let run = cosmetic(&[
        "batch",
        "--style",
        &style,
        "--target",
        &shot_dir.p("plates/b.####.exr"),
        "--target-landmarks",
        &shot_dir.p("b.pts"),
        "--frames",
        "1001-1002",
        "-o",
        &o,
        "--compression",
        "none",
    ]);
    assert_ne!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("No space left"), "{}", run.stderr);
    assert_eq!(file_names(&mnt), Vec::<String>::new(), "partial or temporary file left on the full disk");
}
