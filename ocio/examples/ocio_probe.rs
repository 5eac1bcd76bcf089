//! Prints what a config holds and converts a few values (a quick manual check).
//!
//! ```text
//! cargo run -p cosmetic-ocio --example ocio_probe [CONFIG] [SRC DST]
//! ```
use cosmetic_ocio::{Config, Optimization};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let config = match args.first() {
        Some(p) => Config::from_file(p)?,
        None => Config::cosmetic()?,
    };
    config.validate()?;
    println!("OCIO {} config '{}' from {}", cosmetic_ocio::version(), config.name()?, config.origin());
    println!("colour spaces: {:?}", config.colour_spaces()?);
    println!("roles: {:?}", config.roles()?);
    let (src, dst) = match (args.get(1), args.get(2)) {
        (Some(s), Some(d)) => (s.clone(), d.clone()),
        _ => ("srgb".to_owned(), "scene_linear".to_owned()),
    };
    for level in [Optimization::None, Optimization::Lossless, Optimization::Default] {
        let cpu = config.cpu_processor(&src, &dst, level)?;
        let mut px = [[-0.1f32, 0.0, 0.04], [0.2, 0.5, 1.0], [2.0, 16.0, 0.04045]];
        cpu.apply_rgb(&mut px)?;
        println!("{src} -> {dst} {level:?}: {px:?}");
    }
    Ok(())
}
