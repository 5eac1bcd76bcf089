//! Lays images side by side at one height (sRGB PNG out): the README's picture.
//!
//! ```sh
//! cargo run --release --example figure -- docs/result.png B.png A.png Astar.png Bstar.png
//! ```
use cosmetic::colour::{converted, ColourSpace};
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::warp::resize;
use cosmetic::Image;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (out, inputs) = args.split_first().ok_or("usage: figure OUT.png IMAGE...")?;
    let height = 360;
    let tiles: Vec<Image> = inputs
        .iter()
        .map(|p| {
            let img = converted(&read_image(Path::new(p), &ReadOptions::default())?, ColourSpace::LinRec709);
            let w = img.width() * height / img.height();
            Ok(resize(&img, w, height))
        })
        .collect::<Result<_, cosmetic::Error>>()?;
    let total: usize = tiles.iter().map(|t| t.width() + 4).sum();
    let mut sheet = Image::new(total, height, ColourSpace::LinRec709);
    let mut x0 = 0;
    for t in &tiles {
        for y in 0..height {
            for x in 0..t.width() {
                sheet.set(x0 + x, y, t.get(x, y));
            }
        }
        x0 += t.width() + 4;
    }
    let sheet = converted(&sheet, ColourSpace::Srgb);
    write_image(Path::new(out), &sheet, &WriteOptions { eight_bit: true, ..Default::default() })?;
    Ok(())
}
