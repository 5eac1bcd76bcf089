//! The `cosmetic` command line (see `cosmetic --help` and README.md).
#![forbid(unsafe_code)]

fn main() {
    std::process::exit(cosmetic::cli::run(std::env::args_os()));
}
