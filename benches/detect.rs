//! Detection + landmarks per face at 1080p on one core (issue 8: ≤ 20 ms). The frame is
//! the public-domain `tests/data/obama_official_2012.png` (601×720) scaled ×1.5 to the
//! full 1080 rows, centred, with its mirror images either side filling the 1920 columns
//! (real image texture everywhere, one face of ~450 px). Skips (prints why) when the
//! models are absent. One core: tract runs single-threaded and the sampling has no
//! threads; pin it anyway:
//!
//!   RAYON_NUM_THREADS=1 taskset -c 1 cargo bench --features detect --bench detect

use cosmetic::detect::crop::Crop;
use cosmetic::detect::{blazeface, choose, facemesh, models, Detector};
use cosmetic::io::{read_image, ReadOptions};
use cosmetic::warp::bilinear;
use cosmetic::Image;
use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec2;
use std::path::Path;

/// Scale of the face image in the frame.
const SCALE: f32 = 1.5;

fn frame_1080p() -> Image {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/obama_official_2012.png");
    let face = read_image(&p, &ReadOptions::default()).expect("test face");
    let (fw, _) = face.dimensions();
    let sw = fw as f32 * SCALE;
    let x0 = (1920.0 - sw) / 2.0;
    Image::from_fn(1920, 1080, face.space, |x, y| {
        // Column in the scaled face, reflected at its sides (period 2·sw).
        let u = (x as f32 - x0).rem_euclid(2.0 * sw);
        let u = if u < sw { u } else { 2.0 * sw - u };
        bilinear(&face, Vec2::new(u / SCALE - 0.5, (y as f32 + 0.5) / SCALE - 0.5))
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
    let faces = det.faces(&img).unwrap();
    eprintln!("{} face(s) in the 1920×1080 frame, largest {:.0} px", faces.len(), faces[0].size());
    let face = choose(faces, None, Path::new("bench")).unwrap();
    let (w, h) = img.dimensions();
    let mut g = c.benchmark_group("detect_1080p");
    g.sample_size(20);
    g.bench_function("sample_detector_input", |b| {
        b.iter(|| Crop::whole(w, h).sample(&img, blazeface::INPUT, -1.0, 1.0))
    });
    g.bench_function("sample_mesh_input", |b| b.iter(|| face.roi.sample(&img, facemesh::INPUT, 0.0, 1.0)));
    g.bench_function("detector_only", |b| b.iter(|| det.detect(&img).unwrap()));
    // Every face found fitted (the frame holds the portrait and its two mirror images).
    g.bench_function("detect_and_fit_every_face", |b| b.iter(|| det.faces(&img).unwrap()));
    // The chosen face only: what transfer, batch (on loss) and the plugin run.
    g.bench_function("detect_and_fit_chosen_face", |b| {
        b.iter(|| det.face(&img, Some(0), Path::new("bench")).unwrap())
    });
    // The mirrored pass from the last frame's points: two runs of the mesh model, one sampling.
    g.bench_function("track_mirrored_pass", |b| b.iter(|| det.track(&img, &face.mesh).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
