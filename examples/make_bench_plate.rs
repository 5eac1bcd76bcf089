//! Writes a synthetic plate sequence for the style / batch benchmarks (README
//! "Performance", `benches/styles_report.sh`): the public-domain Biden portrait scaled
//! to the frame height and centred (a head-and-shoulders close-up; the sides continue
//! the photo's edge columns), as half-float ZIP EXRs `DIR/plate.####.exr` (frames 1001…)
//! with their landmarks `DIR/plate.####.pts`. Frame k is the plate times 1 + 0.002 k so
//! every frame's pixels differ.
//!
//! ```sh
//! cargo run --release --example make_bench_plate -- /tmp/plates 4096 2160 1
//! cargo run --release --example make_bench_plate -- /tmp/hd 1920 1080 48
//! ```
use cosmetic::colour::{converted, ColourSpace};
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::landmarks::{read_landmarks, Origin};
use cosmetic::warp::resize;
use cosmetic::Image;
use glam::Vec2;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = Path::new(args.first().map(|s| s.as_str()).unwrap_or("/tmp/plates"));
    let arg =
        |i: usize, d: usize| args.get(i).map(|s| s.parse::<usize>()).transpose().map(|v| v.unwrap_or(d));
    let (w, h, frames) = (arg(1, 4096)?, arg(2, 2160)?, arg(3, 1)?);
    std::fs::create_dir_all(out)?;
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let photo = read_image(&data.join("biden_blue_room_2010.png"), &ReadOptions::default())?;
    let photo = converted(&photo, ColourSpace::LinRec709);
    let lm = read_landmarks(&data.join("biden_blue_room_2010.pts"), Origin::ZeroBased, None)?;
    // Scale to the frame height, keep the aspect ratio, centre horizontally.
    let s = h as f32 / photo.height() as f32;
    let pw = ((photo.width() as f32 * s).round() as usize).min(w);
    let scaled = resize(&photo, pw, h);
    let x0 = (w - pw) / 2;
    let plate =
        Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| scaled.get(x.saturating_sub(x0).min(pw - 1), y));
    let sx = pw as f32 / photo.width() as f32;
    let lm = lm.map(|p| Vec2::new((p.x + 0.5) * sx - 0.5 + x0 as f32, (p.y + 0.5) * s - 0.5));
    let mut pts = String::from("version: 1\nn_points: 68\n{\n");
    for p in lm.points() {
        pts.push_str(&format!("{:.3} {:.3}\n", p.x, p.y));
    }
    pts.push_str("}\n");
    let options = WriteOptions { half: true, ..WriteOptions::default() };
    for k in 0..frames {
        let f = 1001 + k;
        write_image(&out.join(format!("plate.{f}.exr")), &plate.scaled(1.0 + 0.002 * k as f32), &options)?;
        std::fs::write(out.join(format!("plate.{f}.pts")), &pts)?;
    }
    eprintln!("{frames} frame(s) of {w}x{h} (face {pw}x{h}, IOD {:.0} px) in {}", lm.iod(), out.display());
    Ok(())
}
