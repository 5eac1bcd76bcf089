#![no_main]
//! Fuzz target `ofx_params` (fuzz/README.md); the input is handled by `harness/ofx.rs`.

#[path = "../harness/ofx.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    harness::ofx_params(data);
});
