//! Writes the plugin's icon PNG (used by `bundle.sh`): `write_icon OUT.png`.
fn main() {
    let Some(out) = std::env::args_os().nth(1) else {
        eprintln!("usage: write_icon OUT.png");
        std::process::exit(2);
    };
    if let Err(e) = std::fs::write(&out, cosmetic_ofx::icon::png()) {
        eprintln!("{}: {e}", std::path::Path::new(&out).display());
        std::process::exit(1);
    }
}
