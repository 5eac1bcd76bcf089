//! Temporal jitter of detected landmarks (issue 8): a 48-frame sequence made by moving
//! and slightly rotating one face (a known similarity per frame), landmarks found per
//! frame by the detector, and by tracking + smoothing; each frame's points are mapped
//! back through the inverse of its known motion, and the jitter is the mean
//! frame-to-frame displacement of those residual points, in % of the IOD.
//!
//!   cargo run --release --features detect --example landmark_jitter -- FACE.png [RADIUS]

use cosmetic::colour::{converted, ColourSpace};
use cosmetic::detect::{choose, models, track::Tracker, Detector};
use cosmetic::io::{read_image, ReadOptions};
use cosmetic::landmarks::Landmarks;
use cosmetic::sequence::smooth_landmarks;
use cosmetic::warp::bilinear;
use cosmetic::Image;
use glam::Vec2;
use std::path::Path;

const FRAMES: usize = 48;

/// Frame t's motion: rotation by `angle` about the image centre, then a shift.
fn motion(t: usize) -> (f32, Vec2) {
    let s = t as f32 / FRAMES as f32 * std::f32::consts::TAU;
    (3.0f32.to_radians() * s.sin(), Vec2::new(24.0 * s.sin(), 12.0 * (0.5 * s).sin()))
}

fn inverse(p: Vec2, t: usize, c: Vec2) -> Vec2 {
    let (a, d) = motion(t);
    let (s, co) = a.sin_cos();
    let q = p - d - c;
    c + Vec2::new(co * q.x + s * q.y, -s * q.x + co * q.y)
}

fn jitter(seq: &[Landmarks], c: Vec2, iod: f32) -> f32 {
    let back: Vec<Vec<Vec2>> =
        seq.iter().enumerate().map(|(t, l)| l.points().iter().map(|p| inverse(*p, t, c)).collect()).collect();
    let mut sum = 0.0;
    let mut n = 0;
    for t in 1..back.len() {
        for (p, q) in back[t].iter().zip(&back[t - 1]) {
            sum += p.distance(*q);
            n += 1;
        }
    }
    100.0 * sum / n as f32 / iod
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = Path::new(args.get(1).expect("usage: landmark_jitter FACE.png [RADIUS]"));
    let radius: usize = args.get(2).map_or(6, |r| r.parse().expect("radius"));
    let det = Detector::load(&models::models_dir(None)).expect("models (run scripts/fetch-models.sh)");
    let src = converted(&read_image(path, &ReadOptions::default()).expect("image"), ColourSpace::LinRec709);
    let (w, h) = src.dimensions();
    let c = Vec2::new(w as f32 / 2.0, h as f32 / 2.0);
    let frames: Vec<Image> = (0..FRAMES)
        .map(|t| {
            Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
                bilinear(&src, inverse(Vec2::new(x as f32, y as f32), t, c))
            })
        })
        .collect();
    let per_frame: Vec<Landmarks> =
        frames.iter().map(|f| choose(det.faces(f).unwrap(), None, path).unwrap().landmarks()).collect();
    let mut tracker = Tracker::new(&det, None);
    let tracked: Vec<Landmarks> = frames.iter().map(|f| tracker.next(f, path).unwrap().landmarks()).collect();
    let smoothed: Vec<Landmarks> =
        smooth_landmarks(&tracked.iter().cloned().map(Some).collect::<Vec<_>>(), radius)
            .into_iter()
            .map(|l| l.unwrap())
            .collect();
    let iod = per_frame[0].iod();
    let jd = jitter(&per_frame, c, iod);
    let jt = jitter(&tracked, c, iod);
    let js = jitter(&smoothed, c, iod);
    println!("{}: {FRAMES} frames, IOD {iod:.1} px, smoothing radius {radius}", path.display());
    println!("per-frame detection      jitter {jd:.3} % IOD");
    println!("tracking                 jitter {jt:.3} % IOD ({} detector runs)", tracker.detections);
    println!("tracking + smoothing     jitter {js:.3} % IOD  (ratio {:.2}x lower)", jd / js);
}
