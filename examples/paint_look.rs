//! Paints a procedural make-up look onto a face: how `examples/data/*_after.png` were
//! made from public-domain portraits.
//!
//! ```sh
//! cargo run --release --example paint_look -- tests/data/obama_official_2012.png \
//!     tests/data/obama_official_2012.pts evening examples/data/obama_after.png
//! ```
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::landmarks::{read_landmarks, Origin};
use cosmetic::synth::{paint, Look};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [image, pts, look, out] = args.as_slice() else {
        return Err("usage: paint_look IMAGE PTS evening|natural OUT".into());
    };
    let img = read_image(Path::new(image), &ReadOptions::default())?;
    let lm = read_landmarks(Path::new(pts), Origin::ZeroBased, Some(img.dimensions()))?;
    let look = match look.as_str() {
        "evening" => Look::EVENING,
        "natural" => Look::NATURAL,
        other => return Err(format!("unknown look {other}").into()),
    };
    let painted = paint(&img, &lm, &look)?;
    write_image(Path::new(out), &painted, &WriteOptions::default())?;
    Ok(())
}
