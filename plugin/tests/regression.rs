//! Replays every fuzz crasher kept under `tests/regression/ofx_params/` (issue 7,
//! fuzz/README.md) through the same function the `ofx_params` fuzz target runs
//! (`fuzz/harness/ofx.rs`): the plugin's parameter and property paths must never panic
//! (a panic in a host is caught, but fails the render).

#[path = "../../fuzz/harness/ofx.rs"]
mod harness;

#[test]
fn every_ofx_params_regression_file_runs_without_a_panic() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/regression/ofx_params");
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert!(!files.is_empty(), "{} is empty", dir.display());
    for file in files {
        let data = std::fs::read(&file).unwrap();
        if std::panic::catch_unwind(|| harness::ofx_params(&data)).is_err() {
            panic!("{} panicked", file.display());
        }
    }
}
