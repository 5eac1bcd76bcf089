//! Shared helpers of the integration tests: the public-domain faces shipped in
//! `tests/data/`, the project's procedural looks, and `../shared` when present.
#![allow(dead_code)]

pub mod cli;

use cosmetic::colour::{converted, ColourSpace};
use cosmetic::io::{read_image, ReadOptions};
use cosmetic::landmarks::{read_landmarks, Landmarks, Origin};
use cosmetic::pipeline::Face;
use cosmetic::synth::{paint, Look};
use cosmetic::Image;
use std::path::{Path, PathBuf};

pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

/// A public-domain face from `tests/data/`, in linear Rec.709.
pub fn face(stem: &str) -> Face {
    let img = read_image(&data(&format!("{stem}.png")), &ReadOptions::default()).expect("test face");
    let img = converted(&img, ColourSpace::LinRec709);
    let lm =
        read_landmarks(&data(&format!("{stem}.pts")), Origin::ZeroBased, Some(img.dimensions())).unwrap();
    Face { image: img, landmarks: lm }
}

/// The face with a procedural look painted on (the project's own A*).
pub fn painted(f: &Face, look: &Look) -> Face {
    Face { image: paint(&f.image, &f.landmarks, look).unwrap(), landmarks: f.landmarks.clone() }
}

/// `../shared/data/synthetic`, or `None` with a printed reason when absent.
pub fn shared_synthetic() -> Option<PathBuf> {
    shared_data("synthetic")
}

/// `../shared/data/<sub>`, or `None` with a printed reason when absent.
pub fn shared_data(sub: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(sub);
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent (the shared data sits beside the checkout in CI)", p.display());
        None
    }
}

pub fn load_case_face(dir: &Path, stem: &str, pts: &str) -> Face {
    let img = read_image(&dir.join(format!("{stem}.exr")), &ReadOptions::default()).unwrap();
    let lm: Landmarks = read_landmarks(&dir.join(pts), Origin::ZeroBased, Some(img.dimensions())).unwrap();
    Face { image: img, landmarks: lm }
}

/// Largest relative difference |a − b| / max(|b|, floor) over all channels where `sel`.
pub fn max_rel_diff(a: &Image, b: &Image, floor: f32) -> f32 {
    a.pixels()
        .iter()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs() / q[k].abs().max(floor)))
        .fold(0.0, f32::max)
}

/// Exit code and stderr of one `cosmetic` run.
pub struct Run {
    pub code: i32,
    pub stderr: String,
}

/// Runs the `cosmetic` binary with `args`.
pub fn cosmetic(args: &[&str]) -> Run {
    let out =
        std::process::Command::new(env!("CARGO_BIN_EXE_cosmetic")).args(args).output().expect("run cosmetic");
    Run { code: out.status.code().unwrap_or(-1), stderr: String::from_utf8_lossy(&out.stderr).into_owned() }
}

/// A 4×4 one-channel EXR with a `cosmetic/format` attribute (and a
/// `cosmetic/resolution`), to stand for foreign, newer or damaged style files.
pub fn write_exr_with_format(path: &Path, format: Option<&str>, resolution: Option<i32>) {
    use exr::meta::attribute::{AttributeValue, Text};
    use exr::prelude::*;
    let mut attrs = LayerAttributes::default();
    if let Some(f) = format {
        attrs.other.insert(Text::from("cosmetic/format"), AttributeValue::Text(Text::from(f)));
    }
    if let Some(r) = resolution {
        attrs.other.insert(Text::from("cosmetic/resolution"), AttributeValue::I32(r));
    }
    let channels =
        AnyChannels::sort(smallvec::smallvec![AnyChannel::new("R", FlatSamples::F32(vec![0.5; 16]))]);
    let layer = Layer::new((4, 4), attrs, Encoding::UNCOMPRESSED, channels);
    exr::prelude::Image::from_layer(layer).write().to_file(path).unwrap();
}

/// The names of the entries of `dir`, sorted.
pub fn file_names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
