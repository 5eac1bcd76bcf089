//! Running the `cosmetic` binary in a scratch folder: the helpers of the CLI tests
//! (`tests/cli.rs`) and of the bad-input table (`tests/bad_input.rs`).

use cosmetic::io::{write_image, WriteOptions};
use std::path::{Path, PathBuf};
use std::process::Command;

pub struct Run {
    pub code: i32,
    pub stderr: String,
    pub stdout: String,
}

/// Runs the binary with `args` (and `env` added to the environment).
pub fn cosmetic_env(args: &[&str], env: &[(&str, &str)]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_cosmetic"))
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("run cosmetic");
    Run {
        code: out.status.code().unwrap_or(-1),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
    }
}

pub fn cosmetic(args: &[&str]) -> Run {
    cosmetic_env(args, &[])
}

/// The inputs every [`Scratch`] starts with.
pub const INPUTS: [&str; 5] = ["a.exr", "astar.exr", "a.pts", "b.png", "b.pts"];

/// A scratch folder holding the small public-domain example pair (Collins, with the
/// project's painted look as A*) and its landmarks.
pub struct Scratch {
    pub dir: tempfile::TempDir,
}

impl Scratch {
    pub fn new() -> Scratch {
        let dir = tempfile::tempdir().unwrap();
        let a = super::face("eileen_collins_nasa");
        let a_star = super::painted(&a, &cosmetic::synth::Look::EVENING);
        write_image(&dir.path().join("a.exr"), &a.image, &WriteOptions::default()).unwrap();
        write_image(&dir.path().join("astar.exr"), &a_star.image, &WriteOptions::default()).unwrap();
        std::fs::copy(super::data("eileen_collins_nasa.pts"), dir.path().join("a.pts")).unwrap();
        std::fs::copy(super::data("eileen_collins_nasa.png"), dir.path().join("b.png")).unwrap();
        std::fs::copy(super::data("eileen_collins_nasa.pts"), dir.path().join("b.pts")).unwrap();
        Scratch { dir }
    }
    pub fn p(&self, name: &str) -> String {
        self.dir.path().join(name).to_string_lossy().into_owned()
    }
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    /// `transfer` with the defaults, `over` replacing (flag, value) pairs (an empty
    /// value drops the flag).
    pub fn transfer(&self, over: &[(&str, &str)], extra: &[&str]) -> Run {
        self.run("transfer", over, extra)
    }
    /// `batch` with the inputs of [`Scratch::transfer`] (`--target` and `-o` are
    /// patterns to give in `over`).
    pub fn batch(&self, over: &[(&str, &str)], extra: &[&str]) -> Run {
        self.run("batch", over, extra)
    }
    /// `inspect` with the inputs of [`Scratch::transfer`] and `-o` the folder `look`.
    pub fn inspect(&self, over: &[(&str, &str)], extra: &[&str]) -> Run {
        let look = self.p("look");
        let mut over = over.to_vec();
        if !over.iter().any(|(k, _)| *k == "-o") {
            over.push(("-o", &look));
        }
        self.run("inspect", &over, extra)
    }
    /// `command` (transfer or inspect) with the defaults of [`Scratch::transfer`].
    fn run(&self, command: &str, over: &[(&str, &str)], extra: &[&str]) -> Run {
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
        let mut args: Vec<String> = vec![command.into()];
        for (k, v) in flags.into_iter().filter(|(_, v)| !v.is_empty()) {
            args.push(k);
            args.push(v);
        }
        args.extend(extra.iter().map(|s| s.to_string()));
        let refs: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        cosmetic(&refs)
    }
    /// Files in the folder other than the inputs (outputs and temporary files).
    pub fn leftovers(&self, inputs: &[&str]) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| !INPUTS.contains(&n.as_str()))
            .filter(|n| !inputs.contains(&n.as_str()))
            .collect();
        v.sort();
        v
    }
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch::new()
    }
}

/// Asserts a failed run: exit code ≠ 0, each of `needles` in the message, no panic,
/// nothing left in the folder but the inputs (`inputs`: extra inputs the test made).
pub fn assert_refused(s: &Scratch, run: &Run, needles: &[&str], inputs: &[&str]) {
    assert_ne!(run.code, 0, "should fail; stderr: {}", run.stderr);
    for n in needles {
        assert!(run.stderr.contains(n), "message lacks '{n}': {}", run.stderr);
    }
    assert!(!run.stderr.contains("panicked"), "panic: {}", run.stderr);
    assert_eq!(s.leftovers(inputs), Vec::<String>::new(), "files left behind");
}

/// Writes an iBUG `.pts` file.
pub fn write_pts(path: &Path, pts: &[(f32, f32)]) {
    let mut t = format!("version: 1\nn_points: {}\n{{\n", pts.len());
    for (x, y) in pts {
        t.push_str(&format!("{x} {y}\n"));
    }
    t.push_str("}\n");
    std::fs::write(path, t).unwrap();
}

/// The Collins face's 68 landmarks.
pub fn collins_points() -> Vec<(f32, f32)> {
    super::face("eileen_collins_nasa").landmarks.points().iter().map(|p| (p.x, p.y)).collect()
}
