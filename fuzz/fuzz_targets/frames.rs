#![no_main]
//! Fuzz target `frames` (fuzz/README.md); the input is handled by `harness/core.rs`.

#[path = "../harness/core.rs"]
#[allow(dead_code)]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = harness::frames(data);
});
