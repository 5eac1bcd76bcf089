//! Replays every fuzz crasher kept under `tests/regression/<target>/` (issue 7,
//! fuzz/README.md) through the same function the fuzz target runs
//! (`fuzz/harness/core.rs`): each must give `Ok` or a typed error naming the input,
//! never a panic. `ofx_params` files are replayed by `plugin/tests/regression.rs`.

#[path = "../fuzz/harness/core.rs"]
mod harness;

use std::path::Path;

fn files(target: &str) -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/regression").join(target);
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .map(|d| d.map(|e| e.unwrap().path()).filter(|p| p.is_file()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn every_regression_file_gives_ok_or_a_typed_error() {
    let mut replayed = 0;
    for (target, run) in harness::TARGETS {
        for file in files(target) {
            let data = std::fs::read(&file).unwrap();
            let outcome = std::panic::catch_unwind(|| run(&data));
            match outcome {
                Ok(Ok(())) => eprintln!("{}: ok", file.display()),
                Ok(Err(e)) => {
                    eprintln!("{}: {e}", file.display());
                    // A typed error that says which input it is about (the fuzz names).
                    let m = e.to_string();
                    assert!(!m.trim().is_empty(), "{}: empty message", file.display());
                    assert!(
                        m.contains("fuzz") || matches!(e, cosmetic::Error::Parameter { .. }),
                        "{}: error does not name its input: {m}",
                        file.display()
                    );
                }
                Err(_) => panic!("{} ({target}) panicked", file.display()),
            }
            replayed += 1;
        }
    }
    eprintln!("replayed {replayed} regression files");
    // Every folder holds at least one file (a crasher, or the seed that found it).
    for (target, _) in harness::TARGETS {
        assert!(!files(target).is_empty(), "tests/regression/{target}/ is empty");
    }
}
