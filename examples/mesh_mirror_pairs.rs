//! The data that `scripts/fit-mesh-mirror.py` pairs the Face Mesh's vertices from
//! (`src/detect/mirror.rs`): for each FACE.png, the final crop of its detection, and on it
//! the model's 468 points for the crop itself and for the crop seen in a mirror (points
//! reflected back into the image, labels as the model gave them in the mirror image).
//! Written as JSON, image pixels: `{"FACE": {"side": S, "angle": A, "direct": [[x, y], ...],
//! "mirror": [...]}}` (the crop's side in pixels and its angle in radians).
//!
//!   cargo run --release --features detect --example mesh_mirror_pairs -- OUT.json FACE.png...

use cosmetic::detect::{models, Detector};
use cosmetic::io::{read_image, ReadOptions};
use glam::Vec2;
use std::fmt::Write;
use std::path::Path;

fn points(m: &[Vec2]) -> String {
    let v: Vec<String> = m.iter().map(|p| format!("[{:.4},{:.4}]", p.x, p.y)).collect();
    format!("[{}]", v.join(","))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    assert!(args.len() >= 2, "usage: mesh_mirror_pairs OUT.json FACE.png...");
    let det = Detector::load(&models::models_dir(None)).expect("models (run scripts/fetch-models.sh)");
    let mut out = String::from("{");
    for (k, a) in args[1..].iter().enumerate() {
        let path = Path::new(a);
        let img = read_image(path, &ReadOptions::default()).expect("image");
        let roi = det.face(&img, None, path).expect("a face").roi;
        let direct = det.mesh_in(&img, roi).expect("mesh");
        let mirror = det.mesh_in_mirror_raw(&img, roi).expect("mesh");
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        let sep = if k == 0 { "" } else { "," };
        write!(
            out,
            "{sep}\n\"{stem}\":{{\"side\":{},\"angle\":{},\"direct\":{},\"mirror\":{}}}",
            roi.side,
            roi.angle,
            points(&direct.mesh),
            points(&mirror.mesh)
        )
        .unwrap();
    }
    out.push_str("\n}\n");
    std::fs::write(&args[0], out).expect("writing OUT.json");
}
