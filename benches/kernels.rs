//! Criterion benchmarks of the warp and the whole transfer at the peer sizes (1024²,
//! 2048², 4096×2160). Compare with `../shared/peers/` (`warp.py --method cv2`,
//! README figures) run side by side on the same machine; see README "Performance".
//!
//! `cargo bench --bench kernels`

use cosmetic::colour::ColourSpace;
use cosmetic::landmarks::Landmarks;
use cosmetic::mesh::{canonical_extended, extend};
use cosmetic::pipeline::{transfer, Face, Params};
use cosmetic::synth::{paint, Look};
use cosmetic::warp::{resize, Interpolation, Warp};
use cosmetic::Image;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use glam::Vec2;

/// Smooth-but-random test image (sum of sinusoids), like the peers' inputs.
fn smooth_image(w: usize, h: usize) -> Image {
    Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
        let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
        [
            0.4 + 0.2 * (11.0 * u + 3.0 * v).sin() + 0.05 * (97.0 * u * v).cos(),
            0.3 + 0.2 * (7.0 * v - 5.0 * u).cos(),
            0.2 + 0.1 * (13.0 * (u + v)).sin(),
        ]
    })
}

/// The canonical face filling a `w`×`h` frame, and a perturbed copy (wider mouth,
/// raised brows, as the peers' warp data).
fn meshes(w: usize, h: usize) -> (Vec<Vec2>, Vec<Vec2>) {
    let s = Vec2::new(w as f32 / 0.72, h as f32 / 0.93);
    let place = |p: Vec2| (p - Vec2::new(0.14, 0.05)) * s;
    let src: Vec<Vec2> = canonical_extended()[..68].iter().map(|p| place(*p)).collect();
    let mut dst = src.clone();
    let mouth_c = dst[48..68].iter().copied().sum::<Vec2>() / 20.0;
    for p in &mut dst[48..68] {
        p.x = mouth_c.x + 1.15 * (p.x - mouth_c.x);
    }
    for p in &mut dst[17..27] {
        p.y -= 0.03 * h as f32;
    }
    (extend(&src), extend(&dst))
}

fn bench_warp(c: &mut Criterion) {
    let mut g = c.benchmark_group("warp");
    g.sample_size(10);
    for (w, h) in [(1024, 1024), (2048, 2048), (4096, 2160)] {
        let img = smooth_image(w, h);
        let (src, dst) = meshes(w, h);
        g.bench_with_input(BenchmarkId::new("build+bilinear", format!("{w}x{h}")), &img, |b, img| {
            b.iter(|| Warp::new(&dst, &src, w, h).apply(img, Interpolation::Bilinear))
        });
        g.bench_with_input(BenchmarkId::new("build+bicubic", format!("{w}x{h}")), &img, |b, img| {
            b.iter(|| Warp::new(&dst, &src, w, h).apply(img, Interpolation::Bicubic))
        });
    }
    g.finish();
}

fn scaled_face(img: &Image, lm: &Landmarks, w: usize, h: usize) -> Face {
    let (sx, sy) = (w as f32 / img.width() as f32, h as f32 / img.height() as f32);
    Face {
        image: resize(img, w, h),
        landmarks: lm.map(|p| Vec2::new((p.x + 0.5) * sx - 0.5, (p.y + 0.5) * sy - 0.5)),
    }
}

fn load(stem: &str) -> (Image, Landmarks) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let img = cosmetic::io::read_image(&dir.join(format!("{stem}.png")), &Default::default()).unwrap();
    let img = cosmetic::colour::converted(&img, ColourSpace::LinRec709);
    let lm = cosmetic::landmarks::read_landmarks(
        &dir.join(format!("{stem}.pts")),
        cosmetic::landmarks::Origin::ZeroBased,
        None,
    )
    .unwrap();
    (img, lm)
}

fn bench_transfer(c: &mut Criterion) {
    let mut g = c.benchmark_group("transfer");
    g.sample_size(10);
    let (ai, al) = load("obama_official_2012");
    let (bi, bl) = load("biden_blue_room_2010");
    for (w, h) in [(1024, 1024), (2048, 2048)] {
        let a = scaled_face(&ai, &al, w, h);
        let a_star = Face {
            image: paint(&a.image, &a.landmarks, &Look::EVENING).unwrap(),
            landmarks: a.landmarks.clone(),
        };
        let b = scaled_face(&bi, &bl, w, h);
        for (name, texture) in [("beta1", 1.0), ("beta0.7", 0.7)] {
            let mut p = Params::default();
            p.skin.texture = texture;
            p.eyes.texture = texture;
            p.lips.texture = texture;
            g.bench_function(BenchmarkId::new(name, format!("{w}x{h}")), |bch| {
                bch.iter(|| transfer(&a, &a_star, &b, &p).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench_warp, bench_transfer);
criterion_main!(benches);
