//! Render-farm fan-out on real engines (issue 9): `cosmetic batch --verify`, the Slurm
//! job array of `examples/farm/slurm/` on a one-node cluster started here
//! (`scripts/slurm-local.sh`), and the Open Job Description template of
//! `examples/farm/openjd/` under `openjd check` / `openjd run`. Every farm output is
//! compared byte for byte with a single-process `cosmetic batch` of the same frames.
//!
//! The two engine tests are `#[ignore]`d (they start daemons or install a venv); `.ci/run`
//! runs them with `cargo test --test farm -- --ignored`. Each skips with the reason
//! printed when its engine is not there (not root, packages not installed, no PyPI).

mod common;

use common::data;
use cosmetic::image::AttrValue;
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::style::{ExtractOptions, Style};
use cosmetic::synth::Look;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const COSMETIC: &str = env!("CARGO_BIN_EXE_cosmetic");

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A shot in a temporary folder: `plates/b.####.exr` + `plates/b.####.pts` from frame
/// 1001 (the public-domain Collins face, exposure stepped per frame) and a style.
struct Shot {
    dir: tempfile::TempDir,
    frames: usize,
}

impl Shot {
    fn new(frames: usize) -> Shot {
        let dir = tempfile::tempdir().unwrap();
        let a = common::face("eileen_collins_nasa");
        std::fs::create_dir(dir.path().join("plates")).unwrap();
        for k in 0..frames {
            let f = 1001 + k;
            let mut img = a.image.scaled(1.0 + 0.02 * k as f32);
            img.attributes.push(("shot/name".into(), AttrValue::Text("sh020".into())));
            write_image(&dir.path().join(format!("plates/b.{f}.exr")), &img, &WriteOptions::default())
                .unwrap();
            std::fs::copy(data("eileen_collins_nasa.pts"), dir.path().join(format!("plates/b.{f}.pts")))
                .unwrap();
        }
        let a_star = common::painted(&a, &Look::EVENING);
        let options = ExtractOptions { resolution: 256, ..ExtractOptions::default() };
        Style::extract(&a, &a_star, &options, ["collins", "evening"])
            .unwrap()
            .write(&dir.path().join("evening.style.exr"))
            .unwrap();
        Shot { dir, frames }
    }
    fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }
    fn p(&self, rel: &str) -> String {
        self.path(rel).to_string_lossy().into_owned()
    }
    fn last(&self) -> usize {
        1000 + self.frames
    }
    /// `cosmetic batch` (or `--verify`, in `extra`) of this shot into `out/`.
    fn batch(&self, out: &str, extra: &[&str]) -> Output {
        std::fs::create_dir_all(self.path(out)).unwrap();
        let frames = format!("1001-{}", self.last());
        Command::new(COSMETIC)
            .args(["batch", "--style", &self.p("evening.style.exr")])
            .args([
                "--target",
                &self.p("plates/b.####.exr"),
                "--target-landmarks",
                &self.p("plates/b.####.pts"),
            ])
            .args(["-o", &self.p(&format!("{out}/b.####.exr")), "--frames", &frames])
            .args(extra)
            .output()
            .unwrap()
    }
    /// File names in `out/`, sorted (hidden temporaries included).
    fn files(&self, out: &str) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.path(out))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
    /// Every frame of `out/` has the bytes of the same frame in `reference/`, and `out/`
    /// holds nothing else (no partial or temporary file).
    fn assert_identical(&self, out: &str, reference: &str) {
        let expected: Vec<String> = (1001..=self.last()).map(|f| format!("b.{f}.exr")).collect();
        assert_eq!(self.files(out), expected, "{out}: exactly the frames, nothing partial");
        for name in &expected {
            let a = std::fs::read(self.path(&format!("{out}/{name}"))).unwrap();
            let b = std::fs::read(self.path(&format!("{reference}/{name}"))).unwrap();
            assert!(a == b, "{out}/{name} differs from the single-process {reference}/{name}");
        }
    }
}

#[test]
fn verify_passes_a_complete_sequence_and_lists_missing_and_bad_frames() {
    let shot = Shot::new(5);
    let r = shot.batch("out", &["--jobs", "2"]);
    assert!(r.status.success(), "{}", text(&r));
    let v = shot.batch("out", &["--verify"]);
    assert!(v.status.success(), "{}", text(&v));
    assert!(text(&v).contains("5 frames: 5 complete, 0 missing, 0 bad"), "{}", text(&v));
    // --verify renders nothing.
    assert_eq!(shot.files("out").len(), 5);

    // Other parameters than the frames were rendered with: every frame is bad.
    let v = shot.batch("out", &["--verify", "--amount", "0.5"]);
    assert_eq!(v.status.code(), Some(4), "{}", text(&v));
    assert!(text(&v).contains("5 bad") && text(&v).contains("cosmetic/parameters is"), "{}", text(&v));

    // One frame missing, one cut short, one replaced by a plate (no provenance), one
    // copied from another frame (wrong cosmetic/frame).
    std::fs::remove_file(shot.path("out/b.1002.exr")).unwrap();
    let bytes = std::fs::read(shot.path("out/b.1003.exr")).unwrap();
    std::fs::write(shot.path("out/b.1003.exr"), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::copy(shot.path("plates/b.1004.exr"), shot.path("out/b.1004.exr")).unwrap();
    std::fs::copy(shot.path("out/b.1001.exr"), shot.path("out/b.1005.exr")).unwrap();
    let v = shot.batch("out", &["--verify"]);
    let t = text(&v);
    assert_eq!(v.status.code(), Some(3), "missing frames exit as I/O errors: {t}");
    assert!(t.contains("5 frames: 1 complete, 1 missing, 3 bad"), "{t}");
    assert!(t.contains("frame 1002: ") && t.contains("b.1002.exr: missing"), "{t}");
    assert!(t.contains("frame 1003: ") && t.contains("unreadable"), "{t}");
    assert!(t.contains("frame 1004: ") && t.contains("no cosmetic/version attribute"), "{t}");
    assert!(t.contains("frame 1005: ") && t.contains("plates/b.1001.exr', this batch writes '"), "{t}");
    assert!(t.contains("render again with --frames 1002-1005"), "{t}");
    // A chunk is verified on its own.
    let v = shot.batch("out", &["--verify", "--chunk", "1/5"]);
    assert!(v.status.success(), "{}", text(&v));
}

#[test]
fn verify_checks_an_example_pair_batch_by_its_before_and_after() {
    let shot = Shot::new(2);
    let a = common::face("eileen_collins_nasa");
    write_image(&shot.path("a.exr"), &a.image, &WriteOptions::default()).unwrap();
    for (name, look) in [("evening.exr", &Look::EVENING), ("natural.exr", &Look::NATURAL)] {
        write_image(&shot.path(name), &common::painted(&a, look).image, &WriteOptions::default()).unwrap();
    }
    std::fs::copy(data("eileen_collins_nasa.pts"), shot.path("a.pts")).unwrap();
    let pair = |after: &str| {
        let mut cmd = Command::new(COSMETIC);
        cmd.args(["batch", "--before", &shot.p("a.exr"), "--after", &shot.p(after)])
            .args(["--before-landmarks", &shot.p("a.pts"), "--target", &shot.p("plates/b.####.exr")])
            .args(["--target-landmarks", &shot.p("plates/b.####.pts"), "-o", &shot.p("b.####.exr")])
            .args(["--frames", "1001-1002"]);
        cmd
    };
    let r = pair("evening.exr").output().unwrap();
    assert!(r.status.success(), "{}", text(&r));
    let v = pair("evening.exr").arg("--verify").output().unwrap();
    assert!(v.status.success() && text(&v).contains("2 frames: 2 complete"), "{}", text(&v));
    let v = pair("natural.exr").arg("--verify").output().unwrap();
    assert_eq!(v.status.code(), Some(4), "{}", text(&v));
    assert!(text(&v).contains("cosmetic/after is '") && text(&v).contains("evening.exr', this batch writes"));
}

#[test]
fn a_write_killed_midway_leaves_no_partial_frame_and_the_rerun_cleans_up() {
    let shot = Shot::new(3);
    let r = shot.batch("out", &["--jobs", "1"]);
    assert!(r.status.success(), "{}", text(&r));
    let reference: Vec<Vec<u8>> =
        (1001..=1003).map(|f| std::fs::read(shot.path(&format!("out/b.{f}.exr"))).unwrap()).collect();
    // What a writer killed during its write leaves (src/io/mod.rs temporary_path): half
    // a file under the temporary name, and no frame.
    std::fs::remove_file(shot.path("out/b.1002.exr")).unwrap();
    let tmp = shot.path("out/.b.1002.exr.4242-0.tmp.exr");
    std::fs::write(&tmp, &reference[1][..reference[1].len() / 3]).unwrap();
    let v = shot.batch("out", &["--verify"]);
    assert!(!v.status.success());
    assert!(text(&v).contains("leftover temporary file") && text(&v).contains(".b.1002.exr.4242-0.tmp.exr"));
    let r = shot.batch("out", &["--skip-existing"]);
    assert!(r.status.success(), "{}", text(&r));
    assert!(text(&r).contains("1 written, 2 skipped"), "{}", text(&r));
    assert!(text(&r).contains("left by an interrupted write"), "{}", text(&r));
    assert_eq!(shot.files("out"), ["b.1001.exr", "b.1002.exr", "b.1003.exr"]);
    assert_eq!(std::fs::read(shot.path("out/b.1002.exr")).unwrap(), reference[1]);
    let v = shot.batch("out", &["--verify"]);
    assert!(v.status.success() && !text(&v).contains("leftover"), "{}", text(&v));
}

// ---------------------------------------------------------------- Slurm

/// A one-node Slurm cluster (scripts/slurm-local.sh), stopped on drop.
struct Slurm {
    dir: tempfile::TempDir,
    conf: PathBuf,
}

impl Slurm {
    /// Starts the cluster, or `None` with the reason printed when this machine cannot.
    fn start() -> Option<Slurm> {
        let uid = Command::new("id").arg("-u").output().map(|o| text(&o).trim().to_string());
        if uid.ok().as_deref() != Some("0") {
            eprintln!("skipped: the Slurm test starts slurmctld/slurmd and must run as root (CI does)");
            return None;
        }
        for bin in ["munged", "slurmctld", "slurmd", "sbatch"] {
            if !Command::new("sh")
                .args(["-c", &format!("command -v {bin}")])
                .output()
                .unwrap()
                .status
                .success()
            {
                eprintln!("skipped: {bin} is not installed (scripts/setup.sh installs slurm-wlm and munge)");
                return None;
            }
        }
        let dir = tempfile::Builder::new().prefix("cosmetic-slurm").tempdir().unwrap();
        let o = Command::new("bash")
            .arg(repo("scripts/slurm-local.sh"))
            .arg("start")
            .arg(dir.path())
            .output()
            .unwrap();
        // Installed and root, so a failure to start is a failure, with the daemons' logs.
        assert!(o.status.success(), "scripts/slurm-local.sh start failed:\n{}", text(&o));
        let conf = dir.path().join("slurm.conf");
        Some(Slurm { dir, conf })
    }
    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }
    fn run(&self, program: &str, args: &[&str]) -> String {
        let o = self.cmd(program).args(args).output().unwrap();
        assert!(o.status.success(), "{program} {args:?}: {}", text(&o));
        text(&o)
    }
    /// `JobState` and `ExitCode` of a job (or array task `ID_N`).
    fn state(&self, job: &str) -> (String, String) {
        let out = self.cmd("scontrol").args(["show", "job", "-o", job]).output().unwrap();
        let t = text(&out);
        let field =
            |k: &str| t.split_whitespace().find_map(|w| w.strip_prefix(k)).unwrap_or("UNKNOWN").to_string();
        (field("JobState="), field("ExitCode="))
    }
    /// Waits for `job` to end; its final state and exit code.
    fn wait(&self, job: &str, logs: &Path) -> (String, String) {
        let start = Instant::now();
        loop {
            let (state, code) = self.state(job);
            if !["PENDING", "RUNNING", "CONFIGURING", "COMPLETING", "REQUEUED", "UNKNOWN"]
                .contains(&state.as_str())
            {
                return (state, code);
            }
            if start.elapsed() > Duration::from_secs(600) {
                panic!("job {job} still {state} after 10 minutes\n{}", self.diagnose(logs));
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }
    fn diagnose(&self, logs: &Path) -> String {
        let mut s = self.cmd("squeue").output().map(|o| text(&o)).unwrap_or_default();
        for dir in [logs.to_path_buf(), self.dir.path().join("log")] {
            for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
                let body = std::fs::read_to_string(e.path()).unwrap_or_default();
                let tail: Vec<&str> = body.lines().rev().take(30).collect();
                s += &format!(
                    "\n== {}\n{}",
                    e.path().display(),
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n")
                );
            }
        }
        s
    }
    /// `examples/farm/slurm/submit.sh` of the shot into `out/`: (render array, verify job).
    fn submit(&self, shot: &Shot, out: &str, chunks: usize) -> (String, String) {
        std::fs::create_dir_all(shot.path(out)).unwrap();
        let o = self
            .cmd("bash")
            .arg(repo("examples/farm/slurm/submit.sh"))
            .current_dir(shot.dir.path())
            .env("COSMETIC", COSMETIC)
            .env("STYLE", shot.p("evening.style.exr"))
            .env("PLATES", shot.p("plates/b.####.exr"))
            .env("LANDMARKS", shot.p("plates/b.####.pts"))
            .env("OUTPUT", shot.p(&format!("{out}/b.####.exr")))
            .env("FRAMES", format!("1001-{}", shot.last()))
            .env("CHUNKS", chunks.to_string())
            .env("MEM_PER_FRAME_MB", "200")
            .env("MEM_BASE_MB", "100")
            .env("LOGS", shot.p(&format!("logs-{out}")))
            .output()
            .unwrap();
        let t = text(&o);
        assert!(o.status.success(), "submit.sh: {t}");
        let id = |what: &str| {
            t.lines()
                .find_map(|l| l.strip_prefix(what))
                .and_then(|r| r.split_whitespace().next())
                .unwrap()
                .to_string()
        };
        (id("render "), id("verify "))
    }
}

impl Drop for Slurm {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(repo("scripts/slurm-local.sh"))
            .arg("stop")
            .arg(self.dir.path())
            .status();
    }
}

#[test]
#[ignore = "starts a one-node Slurm cluster as root; .ci/run runs it (cargo test --test farm -- --ignored)"]
fn a_slurm_job_array_renders_the_same_bytes_and_survives_a_killed_task() {
    let Some(slurm) = Slurm::start() else { return };
    let shot = Shot::new(24);
    let r = shot.batch("reference", &["--jobs", "2"]);
    assert!(r.status.success(), "{}", text(&r));

    // 24 frames as a 4-task array, then the dependent verify job.
    let (render, verify) = slurm.submit(&shot, "farm", 4);
    let logs = shot.path("logs-farm");
    let (state, code) = slurm.wait(&verify, &logs);
    assert_eq!((state.as_str(), code.as_str()), ("COMPLETED", "0:0"), "{}", slurm.diagnose(&logs));
    for task in 1..=4 {
        let log = std::fs::read_to_string(logs.join(format!("render-{render}_{task}.log"))).unwrap();
        assert!(log.contains(&format!("task {task}/4")) && log.contains("6 frames: 6 written"), "{log}");
    }
    let vlog = std::fs::read_to_string(logs.join(format!("verify-{verify}.log"))).unwrap();
    assert!(vlog.contains("24 frames: 24 complete, 0 missing, 0 bad"), "{vlog}");
    shot.assert_identical("farm", "reference");

    // Again, with task 2 (frames 1007-1012) killed mid-frame once it has written its
    // first frame, then requeued: it carries on and the sequence is the same bytes.
    let (render, verify) = slurm.submit(&shot, "killed", 4);
    let logs = shot.path("logs-killed");
    let task = format!("{render}_2");
    let log2 = logs.join(format!("render-{task}.log"));
    let start = Instant::now();
    while !std::fs::read_to_string(&log2).unwrap_or_default().contains("frame 1007 written") {
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "task 2 wrote nothing\n{}",
            slurm.diagnose(&logs)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    slurm.run("scancel", &["--signal=KILL", "--full", &task]);
    let (state, _) = slurm.wait(&task, &logs);
    assert_eq!(state, "CANCELLED", "task 2 ended otherwise than by the kill\n{}", slurm.diagnose(&logs));
    let written: Vec<String> = shot.files("killed");
    // What the kill left: whole frames only (a frame being written is under a hidden
    // temporary name, removed when the frame is rendered again).
    for name in written.iter().filter(|n| !n.starts_with('.')) {
        assert!(read_image(&shot.path(&format!("killed/{name}")), &ReadOptions::default()).is_ok(), "{name}");
    }
    let task2_frames = (1007..=1012).filter(|f| written.contains(&format!("b.{f}.exr"))).count();
    assert!((1..6).contains(&task2_frames), "killed mid-chunk: {task2_frames} of 6 frames of task 2 written");
    slurm.run("scontrol", &["requeue", &task]);
    // slurmctld holds a requeued job back two minutes (BeginTime); start it now.
    slurm.run("scontrol", &["update", &format!("jobid={task}"), "StartTime=now"]);
    let (state, code) = slurm.wait(&verify, &logs);
    assert_eq!((state.as_str(), code.as_str()), ("COMPLETED", "0:0"), "{}", slurm.diagnose(&logs));
    let log = std::fs::read_to_string(&log2).unwrap();
    assert!(log.contains("(restart 1,"), "{log}");
    assert!(
        log.contains(&format!(
            "6 frames: {} written, {task2_frames} skipped (existing), 0 failed",
            6 - task2_frames
        )),
        "{log}"
    );
    shot.assert_identical("killed", "reference");
    eprintln!(
        "slurm: task 2 killed after {task2_frames} of its 6 frames, requeued, finished; 24 frames identical"
    );
}

// ---------------------------------------------------------------- Open Job Description

/// A venv with `openjd-cli` outside the repository (made once, then reused), or `None`
/// with the reason printed.
fn openjd() -> Option<PathBuf> {
    let venv = std::env::temp_dir().join("cosmetic-openjd-venv");
    let bin = venv.join("bin/openjd");
    if Command::new(&bin).arg("--version").output().is_ok_and(|o| o.status.success()) {
        return Some(bin);
    }
    let made = Command::new("python3").args(["-m", "venv"]).arg(&venv).output();
    if !made.as_ref().is_ok_and(|o| o.status.success()) {
        eprintln!("skipped: cannot make a venv with python3 -m venv: {:?}", made.map(|o| text(&o)));
        return None;
    }
    let pip = Command::new(venv.join("bin/pip")).args(["install", "--quiet", "openjd-cli"]).output().unwrap();
    if !pip.status.success() {
        eprintln!("skipped: pip install openjd-cli failed (no PyPI?): {}", text(&pip));
        return None;
    }
    Some(bin)
}

#[test]
#[ignore = "installs openjd-cli from PyPI into a venv; .ci/run runs it (cargo test --test farm -- --ignored)"]
fn the_openjd_template_checks_and_runs_locally_with_the_same_bytes() {
    let Some(openjd) = openjd() else { return };
    let template = repo("examples/farm/openjd/template.yaml");
    let o = Command::new(&openjd).arg("check").arg(&template).output().unwrap();
    assert!(o.status.success() && text(&o).contains("passes validation"), "{}", text(&o));

    let shot = Shot::new(12);
    let r = shot.batch("reference", &["--jobs", "1"]);
    assert!(r.status.success(), "{}", text(&r));
    std::fs::create_dir_all(shot.path("openjd")).unwrap();
    let params = [
        format!("Cosmetic={COSMETIC}"),
        format!("Style={}", shot.p("evening.style.exr")),
        format!("Plates={}", shot.p("plates/b.####.exr")),
        format!("Landmarks={}", shot.p("plates/b.####.pts")),
        format!("Output={}", shot.p("openjd/b.####.exr")),
        "FrameStart=1001".to_string(),
        "FrameEnd=1012".to_string(),
        "ChunkSize=5".to_string(),
    ];
    let run = |step: &str| {
        let mut c = Command::new(&openjd);
        c.arg("run").arg(&template).args(["--step", step]);
        for p in &params {
            c.args(["-p", p]);
        }
        let o = c.output().unwrap();
        (o.status.success(), text(&o))
    };
    // The Render step: 3 tasks (chunks of at most 5 frames of 12).
    let (ok, log) = run("Render");
    assert!(ok, "openjd run --step Render:\n{log}");
    for (i, frames) in [(1, 4), (2, 4), (3, 4)] {
        assert!(log.contains(&format!("chunk {i}/3 of frames 1001-1012")), "{log}");
        assert!(log.contains(&format!("{frames} frames: {frames} written")), "{log}");
    }
    shot.assert_identical("openjd", "reference");
    // The Verify step passes, and fails once a frame is gone.
    let (ok, log) = run("Verify");
    assert!(ok && log.contains("12 frames: 12 complete"), "{log}");
    std::fs::remove_file(shot.path("openjd/b.1006.exr")).unwrap();
    let (ok, log) = run("Verify");
    assert!(!ok && log.contains("render again with --frames 1006"), "{log}");
}
