//! Side-by-side runner for the warp peer (`shared/peers/warp.py`): reads the same
//! `.npy` image and `.pts` landmark files, warps src → dst with our piecewise-affine
//! warp over the extended face mesh, and prints one JSON line with the kernel time
//! (mesh raster + sampling, no file I/O), like the peer.
//!
//! ```sh
//! cargo run --release --example warp_npy -- /tmp/peers-data/warp/image_1024x1024.npy \
//!     /tmp/peers-data/warp/src_1024x1024.pts /tmp/peers-data/warp/dst_1024x1024.pts [bilinear|bicubic]
//! ```
use cosmetic::colour::ColourSpace;
use cosmetic::landmarks::{read_landmarks, Origin};
use cosmetic::mesh::extend;
use cosmetic::warp::{Interpolation, Warp};
use cosmetic::Image;
use std::path::Path;
use std::time::Instant;

#[path = "../benches/common/npy.rs"]
mod npy;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (shape, data) = npy::read_npy(Path::new(&args[0])).expect("npy image (H, W, 3) f32");
    let (h, w) = (shape[0], shape[1]);
    let rgb: Vec<[f32; 3]> = data.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    let img = Image::from_rgb(w, h, rgb, ColourSpace::LinRec709).unwrap();
    let src = read_landmarks(Path::new(&args[1]), Origin::ZeroBased, None).unwrap();
    let dst = read_landmarks(Path::new(&args[2]), Origin::ZeroBased, None).unwrap();
    let interp = match args.get(3).map(|s| s.as_str()) {
        Some("bicubic") => Interpolation::Bicubic,
        _ => Interpolation::Bilinear,
    };
    let (sp, dp) = (extend(src.points()), extend(dst.points()));
    let mut best = f64::MAX;
    let mut covered = 0;
    for _ in 0..5 {
        let t = Instant::now();
        let warp = Warp::new(&dp, &sp, w, h);
        let out = warp.apply(&img, interp);
        best = best.min(t.elapsed().as_secs_f64());
        covered = warp.coverage().data().iter().filter(|v| **v > 0.0).count();
        std::hint::black_box(out);
    }
    println!(
        "{{\"peer\": \"cosmetic-{:?}\", \"seconds\": {best:.4}, \"size\": \"{w}x{h}\", \"covered_fraction\": {:.3}}}",
        interp,
        covered as f64 / (w * h) as f64
    );
}
