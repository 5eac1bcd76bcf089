//! Shared test helpers: deterministic test images.
#![allow(dead_code)]

use cosmetic_oiio::{ImageData, Window};

/// A small deterministic generator (no dependency, same numbers everywhere).
pub struct Lcg(u64);

impl Lcg {
    pub fn new(seed: u64) -> Lcg {
        Lcg(seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407))
    }
    pub fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / ((1u64 << 24) as f32)
    }
}

/// An image with HDR values (> 1), small negatives and tiny values, on an offset data
/// window inside a larger display window.
pub fn hdr_image(channels: &[&str], width: u32, height: u32, seed: u64) -> ImageData {
    let mut img = ImageData::new(width, height, channels);
    let mut rng = Lcg::new(seed);
    for (i, v) in img.data.iter_mut().enumerate() {
        let r = rng.next_f32();
        *v = match i % 5 {
            0 => r * 40.0, // HDR
            1 => r - 0.05, // small negatives
            2 => r * 1e-3, // tiny
            3 => r,        // [0, 1)
            _ => (r * 255.0).round() / 255.0,
        };
    }
    img.data_window = Window { x: 3, y: -2, width, height };
    img.display_window = Window { x: 0, y: 0, width: width + 8, height: height + 4 };
    img
}

/// `v` rounded to half precision and back.
pub fn to_half(v: f32) -> f32 {
    exr::prelude::f16::from_f32(v).to_f32()
}
