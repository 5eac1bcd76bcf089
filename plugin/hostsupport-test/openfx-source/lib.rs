//! Empty: this package only pins openfx-sys 0.1.0 for `cargo fetch` (see Cargo.toml).
