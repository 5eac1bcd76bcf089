// What each fuzz target does with its input, shared by the targets in
// `fuzz/fuzz_targets/` and by `tests/regression.rs`, which replays every file of
// `tests/regression/<target>/` through the same function in a normal `cargo test`.
// Each function returns `Ok` or the library's typed error; a panic (or an abort) is
// the bug the fuzzer looks for.

use cosmetic::landmarks::{parse_landmarks, Origin};
use cosmetic::limits::Limits;
use cosmetic::mesh::FaceMesh;
use cosmetic::preset::Preset;
use cosmetic::sequence::{parse_frames, Chunk, FramePattern};
use cosmetic::style::Style;
use std::io::Cursor;
use std::path::Path;

/// Limits small enough that a fuzz input cannot make *us* allocate much: a claim of a
/// larger image must be refused with `Error::Limits`, before the pixels are read.
pub fn fuzz_limits() -> Limits {
    Limits { max_pixels: 1 << 20, max_memory: 256 << 20 }
}

/// What a target does with one input.
pub type Target = fn(&[u8]) -> cosmetic::Result<()>;

/// The targets, by the name of their folder under `tests/regression/`.
pub const TARGETS: [(&str, Target); 6] = [
    ("pts", pts),
    ("landmark_json", landmark_json),
    ("exr_image", exr_image),
    ("style_file", style_file),
    ("preset", preset),
    ("frames", frames),
];

/// A landmark file's text, then the mesh the CLI builds from it (folded, collinear and
/// swapped-eye checks).
fn landmarks(data: &[u8], name: &str) -> cosmetic::Result<()> {
    let text = String::from_utf8_lossy(data);
    let path = Path::new(name);
    // Without bounds the points may be anywhere (huge, negative): the mesh must cope.
    if let Ok(lm) = parse_landmarks(&text, path, Origin::OneBased, None) {
        let _ = FaceMesh::new(&lm, path);
    }
    let lm = parse_landmarks(&text, path, Origin::ZeroBased, Some((256, 256)))?;
    FaceMesh::new(&lm, path)?;
    Ok(())
}

/// iBUG `.pts` text.
pub fn pts(data: &[u8]) -> cosmetic::Result<()> {
    landmarks(data, "fuzz.pts")
}

/// Landmark JSON (`{"points": [[x, y], ...]}`).
pub fn landmark_json(data: &[u8]) -> cosmetic::Result<()> {
    landmarks(data, "fuzz.json")
}

/// An EXR file as `cosmetic` reads plates: headers, attributes, parts, channels.
pub fn exr_image(data: &[u8]) -> cosmetic::Result<()> {
    cosmetic::io::exr_file::read_from(Cursor::new(data), Path::new("fuzz.exr"), &fuzz_limits()).map(|_| ())
}

/// A `*.style.exr`: the EXR layers and `cosmetic/*` attributes a style is made of.
pub fn style_file(data: &[u8]) -> cosmetic::Result<()> {
    Style::read_from(Cursor::new(data), Path::new("fuzz.style.exr"), &fuzz_limits()).map(|_| ())
}

/// A look preset (TOML).
pub fn preset(data: &[u8]) -> cosmetic::Result<()> {
    Preset::parse(&String::from_utf8_lossy(data), Path::new("/looks/fuzz.toml")).map(|_| ())
}

/// `pattern \n frames \n chunk \n frame`: a frame pattern formatted at a frame, a frame
/// list, and a chunk of it.
pub fn frames(data: &[u8]) -> cosmetic::Result<()> {
    let text = String::from_utf8_lossy(data);
    let mut lines = text.splitn(4, '\n');
    let (pattern, spec, chunk, frame) =
        (lines.next().unwrap_or(""), lines.next().unwrap_or(""), lines.next(), lines.next());
    let frame: i64 = frame.and_then(|f| f.trim().parse().ok()).unwrap_or(1001);
    let p = FramePattern::parse(pattern);
    if let Ok(p) = &p {
        let _ = p.path(frame);
        let _ = p.format(i64::MIN);
        let _ = p.format(i64::MAX);
    }
    let list = parse_frames(spec);
    if let (Some(c), Ok(list)) = (chunk, &list) {
        if let Ok(c) = Chunk::parse(c) {
            let part = c.select(list);
            assert!(part.len() <= list.len());
        }
    }
    p.and(list).map(|_| ())
}
