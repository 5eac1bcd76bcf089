//! `cosmetic batch --verify`: is a rendered sequence complete? (DESIGN.md "Scale-out":
//! the last step of a farm job checks what the tasks left.)
//!
//! Every frame of the range (or of the `--chunk`) must have its output file, the file
//! must decode, and it must carry the provenance attributes that this batch writes
//! (`cosmetic/version`, `cosmetic/parameters`, the style or example paths, the target,
//! `cosmetic/frame`, `cosmetic/smoothLandmarks`), with the same values: a frame left by
//! another version, other parameters or another style is as bad as a missing one. The
//! exit code is non-zero when any frame is missing or bad, and the report lists them,
//! with the frame list to render again. Temporary files that a killed writer left
//! beside the outputs are listed too (they are not frames and do not fail the check).

use crate::error::{Error, Result};
use crate::image::AttrValue;
use crate::io::{self, Format, ReadOptions};
use crate::sequence::{format_frames, FramePattern};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// What is wrong with one frame's output.
#[derive(Debug, Clone, PartialEq)]
pub enum Problem {
    /// No file at the frame's output path.
    Missing,
    /// The file exists but does not decode.
    Unreadable(String),
    /// An expected provenance attribute is absent or has another value.
    Provenance { name: String, expected: String, found: Option<String> },
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Problem::Missing => write!(f, "missing"),
            Problem::Unreadable(m) => write!(f, "unreadable: {m}"),
            Problem::Provenance { name, expected, found: None } => {
                write!(f, "no {name} attribute (expected '{expected}'): not written by this batch")
            }
            Problem::Provenance { name, expected, found: Some(v) } => {
                let (v, expected) = (difference(v, expected), difference(expected, v));
                write!(f, "{name} is '{v}', this batch writes '{expected}'")
            }
        }
    }
}

/// Values longer than this are shown around where they differ (the parameters are a
/// few hundred characters).
const SHOWN: usize = 100;
/// Characters kept before and after the differing part.
const CONTEXT: usize = 30;

/// `a` shortened to where it differs from `b`, with `…` for what is left out: the
/// common start and end of the two, beyond [`CONTEXT`] characters, are dropped.
fn difference(a: &str, b: &str) -> String {
    let (ac, bc): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    if ac.len() <= SHOWN && bc.len() <= SHOWN {
        return a.to_string();
    }
    let prefix = ac.iter().zip(&bc).take_while(|(x, y)| x == y).count();
    let rest = ac.len().min(bc.len()) - prefix;
    let suffix = ac.iter().rev().zip(bc.iter().rev()).take(rest).take_while(|(x, y)| x == y).count();
    let start = prefix.saturating_sub(CONTEXT);
    let end = (ac.len() - suffix + CONTEXT).min(ac.len());
    let mut out = String::new();
    if start > 0 {
        out.push('…');
    }
    out.extend(&ac[start..end]);
    if end < ac.len() {
        out.push('…');
    }
    out
}

fn show(v: &AttrValue) -> String {
    match v {
        AttrValue::Text(t) => t.clone(),
        AttrValue::Int(i) => i.to_string(),
        other => format!("{other:?}"),
    }
}

/// Checks one frame's output: present, decodes, and (when `expected` is `Some`) carries
/// every expected attribute with its value.
pub fn check_frame(path: &Path, expected: Option<&[(String, AttrValue)]>) -> Option<Problem> {
    if !path.is_file() {
        return Some(Problem::Missing);
    }
    let image = match io::read_image(path, &ReadOptions::default()) {
        Ok(i) => i,
        Err(e) => return Some(Problem::Unreadable(e.to_string())),
    };
    // Ours first (`cosmetic/version` leads), so a foreign file is named by what matters.
    let expected = expected.unwrap_or_default();
    let ours = expected.iter().filter(|(k, _)| k.starts_with("cosmetic/"));
    for (name, want) in ours.chain(expected.iter().filter(|(k, _)| !k.starts_with("cosmetic/"))) {
        let found = image.attributes.iter().find(|(k, _)| k == name).map(|(_, v)| v);
        if found != Some(want) {
            return Some(Problem::Provenance {
                name: name.clone(),
                expected: show(want),
                found: found.map(show),
            });
        }
    }
    None
}

/// Whether the provenance of files of `format` can be checked: EXR headers keep it
/// (both writers); the built-in PNG/TIFF/JPEG writers do not write it, and what other
/// formats keep through OpenImageIO (names, integer types) is not pinned down.
pub(crate) fn carries_attributes(format: Format) -> bool {
    format == Format::Exr
}

/// Verifies `frames` of `output`, `jobs` files at once; `expected(frame)` is the
/// provenance that the batch writes on that frame. Prints the report; `Err` (non-zero
/// exit) when a frame is missing or bad.
pub fn run(
    frames: &[i64],
    output: &FramePattern,
    jobs: usize,
    expected: impl Fn(i64) -> Vec<(String, AttrValue)> + Sync,
) -> Result<()> {
    let format = Format::from_path(&output.path(frames[0]))?;
    let check_attributes = carries_attributes(format);
    if !check_attributes {
        eprintln!(
            "cosmetic batch --verify: provenance is checked in EXR headers only: checking that the {format:?} \
             frames are present and decode (write EXR to check provenance too)"
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::parameter(format!("cannot start {jobs} threads: {e}")))?;
    let problems: Vec<(i64, PathBuf, Option<Problem>)> = pool.install(|| {
        frames
            .par_iter()
            .map(|&f| {
                let path = output.path(f);
                let want = check_attributes.then(|| expected(f));
                let p = check_frame(&path, want.as_deref());
                (f, path, p)
            })
            .collect()
    });
    let bad: Vec<&(i64, PathBuf, Option<Problem>)> =
        problems.iter().filter(|(_, _, p)| p.is_some()).collect();
    let missing = bad.iter().filter(|(_, _, p)| *p == Some(Problem::Missing)).count();
    eprintln!(
        "cosmetic batch --verify: {} frames: {} complete, {missing} missing, {} bad",
        frames.len(),
        frames.len() - bad.len(),
        bad.len() - missing
    );
    for (f, path, p) in &bad {
        eprintln!("  frame {f}: {}: {}", path.display(), p.as_ref().expect("bad"));
    }
    let leftovers: Vec<PathBuf> =
        frames.iter().flat_map(|&f| io::stale_temporaries(&output.path(f))).collect();
    for t in &leftovers {
        eprintln!(
            "  leftover temporary file {} (a writer was killed mid-write; the frame's own file is checked above; \
             safe to delete)",
            t.display()
        );
    }
    if bad.is_empty() {
        return Ok(());
    }
    let redo: Vec<i64> = bad.iter().map(|(f, _, _)| *f).collect();
    let list = format_frames(&redo);
    eprintln!(
        "cosmetic batch --verify: render again with --frames {list} (or the whole range with --skip-existing: \
         it keeps only the frames that pass this check)"
    );
    let first = &bad[0];
    let message = format!(
        "{} of {} frames missing or bad (frames {list}); first: frame {}: {}",
        bad.len(),
        frames.len(),
        first.0,
        first.2.as_ref().expect("bad")
    );
    Err(match missing {
        0 => Error::decoding(&first.1, message),
        _ => Error::io(&first.1, std::io::Error::new(std::io::ErrorKind::NotFound, message)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Image;
    use crate::io::{write_image, WriteOptions};

    fn attrs(frame: i64, params: &str) -> Vec<(String, AttrValue)> {
        vec![
            ("cosmetic/parameters".to_string(), AttrValue::Text(params.to_string())),
            ("cosmetic/frame".to_string(), AttrValue::Int(frame)),
        ]
    }

    fn write(path: &Path, extra: Vec<(String, AttrValue)>) {
        let img = Image::new(4, 3, crate::colour::ColourSpace::LinRec709);
        write_image(path, &img, &WriteOptions { extra_attributes: extra, ..WriteOptions::default() })
            .unwrap();
    }

    #[test]
    fn each_kind_of_bad_frame_is_told_apart() {
        let dir = tempfile::tempdir().unwrap();
        let p = |n: &str| dir.path().join(n);
        write(&p("good.exr"), attrs(7, "a"));
        assert_eq!(check_frame(&p("good.exr"), Some(&attrs(7, "a"))), None);
        assert_eq!(check_frame(&p("absent.exr"), Some(&attrs(7, "a"))), Some(Problem::Missing));
        std::fs::write(p("cut.exr"), &std::fs::read(p("good.exr")).unwrap()[..40]).unwrap();
        assert!(matches!(check_frame(&p("cut.exr"), None), Some(Problem::Unreadable(_))));
        // Other parameters, or another frame's file copied in: wrong provenance.
        let other = check_frame(&p("good.exr"), Some(&attrs(7, "b")));
        assert_eq!(
            other,
            Some(Problem::Provenance {
                name: "cosmetic/parameters".into(),
                expected: "b".into(),
                found: Some("a".into())
            })
        );
        assert!(matches!(
            check_frame(&p("good.exr"), Some(&attrs(8, "a"))),
            Some(Problem::Provenance { .. })
        ));
        // A plain EXR that this batch did not write.
        write(&p("plain.exr"), vec![]);
        assert!(matches!(
            check_frame(&p("plain.exr"), Some(&attrs(7, "a"))),
            Some(Problem::Provenance { found: None, .. })
        ));
        assert!(!carries_attributes(Format::Png) && carries_attributes(Format::Exr));
    }

    #[test]
    fn long_values_are_shown_where_they_differ() {
        let a = format!("Params {{ skin: {{ amount: 1.0, texture: 0.8 }}, {} }}", "x: 1, ".repeat(40));
        let b = a.replace("texture: 0.8", "texture: 1.0");
        let p = Problem::Provenance { name: "cosmetic/parameters".into(), expected: b, found: Some(a) };
        let text = p.to_string();
        assert!(text.contains("texture: 0.8") && text.contains("texture: 1.0"), "{text}");
        assert!(text.chars().count() < 220 && text.matches('…').count() == 4, "{text}");
        // Short values are shown whole.
        assert_eq!(difference("abc", "abd"), "abc");
    }
}
