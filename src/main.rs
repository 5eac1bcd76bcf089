//! The `cosmetic` command line (see `cosmetic --help` and README.md).
#![forbid(unsafe_code)]

// Image-sized buffers (tens to hundreds of MB) are allocated and freed at every stage; glibc
// maps each one afresh above its 32 MB mmap threshold, so every page faults again. mimalloc
// keeps freed memory for reuse (README "Performance").
#[cfg(feature = "mimalloc")]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    std::process::exit(cosmetic::cli::run(std::env::args_os()));
}
