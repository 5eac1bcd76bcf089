//! How much the detected landmarks move with the crop the mesh model sees (issue 8
//! accuracy). For each FACE.png with a reference FACE.pts (0-based, e.g. dlib's points
//! in `shared/data/faces/`): the error of the detected 68 points per group (issue 8's
//! measure, as `tests/detect.rs`: mean point distance in % of the reference's IOD), then
//! the inner-51 error again with the final mesh pass (with its mirror) run on slightly
//! different crops — the side × 0.9 and × 1.1, the centre moved by 5 % of the side along each crop axis,
//! the angle turned by ±0.1 rad — and the min / mean / max over those 8 crops. A spread
//! of a percent or more says a single face's number is partly the luck of one crop.
//!
//!   cargo run --release --features detect --example landmark_crop_sensitivity -- FACE.png...

use cosmetic::detect::crop::Crop;
use cosmetic::detect::{models, Detector};
use cosmetic::io::{read_image, ReadOptions};
use cosmetic::landmarks::{groups, read_landmarks, Landmarks, Origin};
use glam::Vec2;
use std::ops::Range;
use std::path::Path;

/// Mean distance over `idx` in % of the reference's IOD (as tests/detect.rs measures).
fn err(got: &Landmarks, truth: &Landmarks, idx: Range<usize>) -> f32 {
    let n = idx.len() as f32;
    100.0 * idx.map(|i| got.points()[i].distance(truth.points()[i])).sum::<f32>() / n / truth.iod()
}

/// The 8 perturbed crops of `r`, named.
fn perturbed(r: &Crop) -> Vec<(&'static str, Crop)> {
    let (s, c) = r.angle.sin_cos();
    let (ex, ey) = (Vec2::new(c, s) * (0.05 * r.side), Vec2::new(-s, c) * (0.05 * r.side));
    vec![
        ("side×0.9", Crop { side: r.side * 0.9, ..*r }),
        ("side×1.1", Crop { side: r.side * 1.1, ..*r }),
        ("x+5%", Crop { centre: r.centre + ex, ..*r }),
        ("x−5%", Crop { centre: r.centre - ex, ..*r }),
        ("y+5%", Crop { centre: r.centre + ey, ..*r }),
        ("y−5%", Crop { centre: r.centre - ey, ..*r }),
        ("angle+0.1", Crop { angle: r.angle + 0.1, ..*r }),
        ("angle−0.1", Crop { angle: r.angle - 0.1, ..*r }),
    ]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    assert!(!args.is_empty(), "usage: landmark_crop_sensitivity FACE.png... (each with FACE.pts beside it)");
    let det = Detector::load(&models::models_dir(None)).expect("models (run scripts/fetch-models.sh)");
    println!(
        "{:<24} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} | 8 crops: {:>5} {:>5} {:>5}",
        "face", "inner", "brows", "nose", "eyes", "lips", "jaw", "min", "mean", "max"
    );
    for a in &args {
        let path = Path::new(a);
        let img = read_image(path, &ReadOptions::default()).expect("image");
        let truth = read_landmarks(&path.with_extension("pts"), Origin::ZeroBased, None).expect("FACE.pts");
        let fit = det.face(&img, None, path).expect("a face");
        let got = fit.landmarks();
        let e: Vec<f32> = perturbed(&fit.roi)
            .into_iter()
            .map(|(_, c)| err(&det.mesh_with_mirror(&img, c).expect("mesh").landmarks(), &truth, 17..68))
            .collect();
        println!(
            "{:<24} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} | {:>17.2} {:>5.2} {:>5.2}",
            path.file_stem().unwrap_or_default().to_string_lossy(),
            err(&got, &truth, 17..68),
            err(&got, &truth, groups::BROW_R.start..groups::BROW_L.end),
            err(&got, &truth, groups::NOSE),
            err(&got, &truth, groups::EYE_R.start..groups::EYE_L.end),
            err(&got, &truth, groups::LIP_OUT.start..groups::LIP_IN.end),
            err(&got, &truth, groups::JAW),
            e.iter().copied().fold(f32::INFINITY, f32::min),
            e.iter().sum::<f32>() / e.len() as f32,
            e.iter().copied().fold(f32::NEG_INFINITY, f32::max),
        );
    }
}
