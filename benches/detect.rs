//! Detection + landmarks per face at 1080p on one core (issue 8: ≤ 20 ms): a
//! public-domain face of `tests/data/` pasted into a 1920×1080 frame. Skips (prints why)
//! when the models are absent.
//!
//!   cargo bench --features detect --bench detect

use cosmetic::detect::{choose, models, Detector};
use cosmetic::io::{read_image, ReadOptions};
use cosmetic::Image;
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

fn frame_1080p() -> Image {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/obama_official_2012.png");
    let face = read_image(&p, &ReadOptions::default()).expect("test face");
    let (fw, fh) = face.dimensions();
    let (ox, oy) = (700, 200);
    Image::from_fn(1920, 1080, face.space, |x, y| {
        if x >= ox && y >= oy && x - ox < fw && y - oy < fh {
            face.get(x - ox, y - oy)
        } else {
            [0.25, 0.3, 0.35]
        }
    })
}

fn bench(c: &mut Criterion) {
    let det = match Detector::load(&models::models_dir(None)) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("skipped: {e}");
            return;
        }
    };
    let img = frame_1080p();
    let face = choose(det.faces(&img).unwrap(), None, Path::new("bench")).unwrap();
    let mut g = c.benchmark_group("detect_1080p");
    g.sample_size(20);
    g.bench_function("detector_only", |b| b.iter(|| det.detect(&img).unwrap()));
    g.bench_function("detect_and_two_mesh_passes", |b| b.iter(|| det.faces(&img).unwrap()));
    g.bench_function("track_one_mesh_pass", |b| b.iter(|| det.track(&img, &face.mesh).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
