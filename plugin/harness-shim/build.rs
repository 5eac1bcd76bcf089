//! Compiles `src/shim.c`: C-variadic functions cannot be defined in stable Rust.
fn main() {
    println!("cargo:rerun-if-changed=src/shim.c");
    cc::Build::new().file("src/shim.c").warnings(true).extra_warnings(true).compile("ofx_harness_shim");
}
