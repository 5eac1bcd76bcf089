//! Writes a float-EXR example pair and target at a chosen size (default 1024²) from the
//! public-domain test faces, for timing the whole `cosmetic transfer` (README
//! "Performance").
//!
//! ```sh
//! cargo run --release --example make_bench_pair -- /tmp/bench 1024
//! ```
use cosmetic::colour::{converted, ColourSpace};
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::landmarks::{read_landmarks, Origin};
use cosmetic::synth::{paint, Look};
use cosmetic::warp::resize;
use glam::Vec2;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = Path::new(args.first().map(|s| s.as_str()).unwrap_or("/tmp/bench"));
    let n: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(1024);
    std::fs::create_dir_all(out)?;
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    for (stem, name) in [("obama_official_2012", "a"), ("biden_blue_room_2010", "b")] {
        let img = read_image(&data.join(format!("{stem}.png")), &ReadOptions::default())?;
        let img = converted(&img, ColourSpace::LinRec709);
        let lm = read_landmarks(&data.join(format!("{stem}.pts")), Origin::ZeroBased, None)?;
        let (sx, sy) = (n as f32 / img.width() as f32, n as f32 / img.height() as f32);
        let lm = lm.map(|p| Vec2::new((p.x + 0.5) * sx - 0.5, (p.y + 0.5) * sy - 0.5));
        let big = resize(&img, n, n);
        write_image(&out.join(format!("{name}.exr")), &big, &WriteOptions::default())?;
        let mut pts = String::from("version: 1\nn_points: 68\n{\n");
        for p in lm.points() {
            pts.push_str(&format!("{:.3} {:.3}\n", p.x, p.y));
        }
        pts.push_str("}\n");
        std::fs::write(out.join(format!("{name}.pts")), pts)?;
        if name == "a" {
            write_image(
                &out.join("astar.exr"),
                &paint(&big, &lm, &Look::EVENING)?,
                &WriteOptions::default(),
            )?;
        }
    }
    Ok(())
}
