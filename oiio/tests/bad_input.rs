//! Damaged or missing files: an error naming the file with OIIO's message, never a
//! panic or an abort.

mod common;

use common::hdr_image;
use cosmetic_oiio::{list_subimages, read_image, write_image, Error, WriteOptions};
use std::path::Path;

fn write_exr(path: &Path, compression: &str) {
    let img = hdr_image(&["R", "G", "B", "A"], 64, 48, 11);
    let opts = WriteOptions { compression: Some(compression.into()), ..Default::default() };
    write_image(path, &img, &opts).unwrap();
}

fn assert_names_file(e: &Error, path: &Path) {
    let msg = e.to_string();
    assert!(msg.contains(&path.display().to_string()), "message does not name the file: {msg}");
}

#[test]
fn missing_file_is_not_found() {
    let e = read_image("/nonexistent/plate.exr", None).unwrap_err();
    assert!(matches!(e, Error::NotFound { .. }), "{e:?}");
    assert!(e.to_string().contains("/nonexistent/plate.exr"));
    assert!(matches!(list_subimages("/nonexistent/plate.exr"), Err(Error::NotFound { .. })));
}

#[test]
fn truncated_exr_is_an_error_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    for comp in ["none", "zip", "piz"] {
        let full = dir.path().join(format!("full_{comp}.exr"));
        write_exr(&full, comp);
        let bytes = std::fs::read(&full).unwrap();
        for frac in [0.1, 0.5, 0.9] {
            let path = dir.path().join(format!("trunc_{comp}_{frac}.exr"));
            std::fs::write(&path, &bytes[..(bytes.len() as f64 * frac) as usize]).unwrap();
            let e = read_image(&path, None).unwrap_err();
            eprintln!("truncated {comp} at {frac}: {e}");
            assert!(matches!(e, Error::Read { .. } | Error::Open { .. }), "{e:?}");
            assert_names_file(&e, &path);
        }
    }
}

#[test]
fn corrupt_exr_is_an_error_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    // Pixel data overwritten (header intact): the line offset table or the compressed
    // blocks no longer make sense.
    let full = dir.path().join("full.exr");
    write_exr(&full, "zip");
    let mut bytes = std::fs::read(&full).unwrap();
    let n = bytes.len();
    for b in &mut bytes[n / 3..] {
        *b = b.wrapping_mul(31).wrapping_add(7);
    }
    let path = dir.path().join("scrambled.exr");
    std::fs::write(&path, &bytes).unwrap();
    let e = read_image(&path, None).unwrap_err();
    eprintln!("scrambled: {e}");
    assert_names_file(&e, &path);

    // Not an EXR at all.
    let path = dir.path().join("garbage.exr");
    std::fs::write(&path, b"this is not an image, just some bytes that pretend to be one").unwrap();
    let e = read_image(&path, None).unwrap_err();
    eprintln!("garbage: {e}");
    assert!(matches!(e, Error::Open { .. }), "{e:?}");
    assert_names_file(&e, &path);

    // Empty file.
    let path = dir.path().join("empty.exr");
    std::fs::write(&path, b"").unwrap();
    let e = read_image(&path, None).unwrap_err();
    eprintln!("empty: {e}");
    assert_names_file(&e, &path);
}

#[test]
fn unknown_extension_and_directory_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.xyz");
    std::fs::write(&path, b"hello").unwrap();
    let e = read_image(&path, None).unwrap_err();
    eprintln!("unknown format: {e}");
    assert!(matches!(e, Error::Open { .. }), "{e:?}");
    assert!(read_image(dir.path(), None).is_err());
    let img = hdr_image(&["R", "G", "B"], 4, 4, 12);
    let e = write_image(dir.path().join("out.unknownformat"), &img, &WriteOptions::default()).unwrap_err();
    eprintln!("no writer: {e}");
    assert!(matches!(e, Error::Write { .. }), "{e:?}");
    let e = write_image("/nonexistent/dir/out.exr", &img, &WriteOptions::default()).unwrap_err();
    eprintln!("unwritable: {e}");
    assert!(matches!(e, Error::Write { .. }), "{e:?}");
}

#[test]
fn errors_do_not_leak_between_calls() {
    // A failure leaves nothing in the shim's error slots: the next good read succeeds
    // and a later failure reports its own file, not a stale one.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.exr");
    std::fs::write(&bad, b"nope").unwrap();
    let good = dir.path().join("good.exr");
    write_exr(&good, "zip");
    for _ in 0..3 {
        assert!(read_image(&bad, None).is_err());
        read_image(&good, None).unwrap();
    }
    let other = dir.path().join("other.exr");
    std::fs::write(&other, b"also nope").unwrap();
    let e = read_image(&other, None).unwrap_err();
    assert!(!e.to_string().contains("bad.exr"), "{e}");
}

#[test]
fn absurd_data_window_is_an_error_not_an_abort() {
    // Patch the header's dataWindow (box2i: xmin, ymin, xmax, ymax) to claim ~2^31 x 2^31
    // pixels: OpenEXR or this crate must refuse it before allocating.
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full.exr");
    write_exr(&full, "zip");
    let mut bytes = std::fs::read(&full).unwrap();
    let key = b"dataWindow\0box2i\0";
    let at = bytes.windows(key.len()).position(|w| w == key).expect("dataWindow attribute") + key.len() + 4;
    for (k, v) in [(0usize, -1_000_000_000i32), (4, -1_000_000_000), (8, 1_000_000_000), (12, 1_000_000_000)]
    {
        bytes[at + k..at + k + 4].copy_from_slice(&v.to_le_bytes());
    }
    let path = dir.path().join("huge.exr");
    std::fs::write(&path, &bytes).unwrap();
    let e = read_image(&path, None).unwrap_err();
    eprintln!("huge: {e}");
    assert_names_file(&e, &path);
}
