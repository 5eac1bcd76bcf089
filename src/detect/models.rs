//! Where the two model files live, their pinned sha256, and loading them into nets
//! (models/README.md; fetched by scripts/fetch-models.sh, which pins the same hashes).

use super::graph::{self, Net};
use super::tflite;
use crate::error::{Error, Result};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// One model file: its name in the models folder, byte size and sha256.
#[derive(Clone, Copy, Debug)]
pub struct ModelFile {
    pub name: &'static str,
    pub bytes: usize,
    pub sha256: &'static str,
}

/// BlazeFace short range (128×128 input, 896 anchors).
pub const DETECTOR: ModelFile = ModelFile {
    name: "face_detection_short_range.tflite",
    bytes: 229_032,
    sha256: "3bc182eb9f33925d9e58b5c8d59308a760f4adea8f282370e428c51212c26633",
};

/// Face Mesh (192×192 input, 468 points).
pub const MESH: ModelFile = ModelFile {
    name: "face_landmark.tflite",
    bytes: 1_241_896,
    sha256: "c603fa6149219a3e9487dc9abd7a0c24474c77263273d24868378cdf40aa26d1",
};

/// Environment variable naming the models folder.
pub const ENV_VAR: &str = "COSMETIC_MODELS";

/// The models folder: `explicit` (`--models DIR`), else `$COSMETIC_MODELS`, else
/// `$XDG_CACHE_HOME/cosmetic/models`, else `~/.cache/cosmetic/models` (the rule of
/// scripts/fetch-models.sh).
pub fn models_dir(explicit: Option<&Path>) -> PathBuf {
    if let Some(d) = explicit {
        return d.to_path_buf();
    }
    let env = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(d) = env(ENV_VAR) {
        return d;
    }
    if let Some(d) = env("XDG_CACHE_HOME") {
        return d.join("cosmetic").join("models");
    }
    env("HOME").unwrap_or_else(|| PathBuf::from(".")).join(".cache").join("cosmetic").join("models")
}

/// Reads `file` from `dir` and checks its sha256.
pub fn read_verified(dir: &Path, file: &ModelFile) -> Result<Vec<u8>> {
    let path = dir.join(file.name);
    let bytes = std::fs::read(&path).map_err(|e| {
        let hint = if e.kind() == std::io::ErrorKind::NotFound {
            format!(
                "face model not found: run `bash scripts/fetch-models.sh --models {}` (or point --models / \
                 ${ENV_VAR} at the folder holding {})",
                dir.display(),
                file.name
            )
        } else {
            e.to_string()
        };
        Error::io(&path, std::io::Error::new(e.kind(), hint))
    })?;
    let got = Sha256::digest(&bytes).iter().fold(String::new(), |mut s, b| {
        use std::fmt::Write;
        let _ = write!(s, "{b:02x}");
        s
    });
    if got != file.sha256 {
        return Err(Error::decoding(
            &path,
            format!(
                "face model is corrupt or the wrong file: sha256 {got} ({} bytes), expected {} ({} bytes); \
                 delete it and run `bash scripts/fetch-models.sh`",
                bytes.len(),
                file.sha256,
                file.bytes
            ),
        ));
    }
    Ok(bytes)
}

/// Parses and builds a verified model file into a runnable net.
pub fn load_net(dir: &Path, file: &ModelFile) -> Result<Net> {
    let path = dir.join(file.name);
    let bytes = read_verified(dir, file)?;
    let model =
        tflite::parse(&bytes).map_err(|e| Error::decoding(&path, format!("TFLite model: {}", e.0)))?;
    graph::build(&model).map_err(|e| Error::unsupported(&path, format!("building the network: {e:#}")))
}
