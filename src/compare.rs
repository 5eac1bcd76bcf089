//! Colour-difference statistics of a result against a reference over a face: the
//! scorer behind `cosmetic compare`, computed exactly as `shared/tools/evaluate.py`
//! (same masks, same Lab conversion with 4 × the face's median luminance as white so
//! exposure does not change the scale, numpy's linear percentiles).

use crate::colour::ciede2000::{delta_e_2000, linear_rec709_to_lab};
use crate::colour::luminance;
use crate::error::{Error, Result};
use crate::image::{Image, Plane};
use crate::landmarks::Landmarks;
use crate::masks::{evaluation_face, evaluation_lips};

/// Statistics of one comparison, in the key order of `evaluate.py`.
pub type Stats = Vec<(String, f64)>;

pub fn round(v: f64, d: i32) -> f64 {
    let k = 10f64.powi(d);
    (v * k).round() / k
}

/// numpy's default (linear) percentile of unsorted values.
pub fn percentile(values: &mut [f64], q: f64) -> f64 {
    values.sort_by(|a, b| a.total_cmp(b));
    let pos = q / 100.0 * (values.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    values[lo] + (values[hi] - values[lo]) * (pos - lo as f64)
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// A disk of spots `[x, y, r?]` (radius `default_r` when absent), as `evaluate.py`.
pub fn disks(w: usize, h: usize, spots: &[Vec<f64>], default_r: f64) -> Vec<bool> {
    let mut m = vec![false; w * h];
    for s in spots {
        let (cx, cy) = (s[0], s[1]);
        let r = s.get(2).copied().unwrap_or(default_r);
        for y in 0..h {
            for x in 0..w {
                if (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= r * r {
                    m[y * w + x] = true;
                }
            }
        }
    }
    m
}

/// Scores `result` against `truth` over the face of `landmarks`; `b` (the untouched
/// target) and `case` add the remaining statistics of `evaluate.py`.
pub fn score(
    result: &Image,
    truth: &Image,
    landmarks: &Landmarks,
    b: Option<&Image>,
    case: Option<&serde_json::Value>,
) -> Result<Stats> {
    if result.dimensions() != truth.dimensions() {
        return Err(Error::parameter(format!(
            "result is {}x{}, reference is {}x{}",
            result.width(),
            result.height(),
            truth.width(),
            truth.height()
        )));
    }
    let (w, h) = truth.dimensions();
    let face: Plane = evaluation_face(landmarks.points(), w, h);
    let lips = evaluation_lips(landmarks.points(), w, h);
    let face_px: Vec<usize> = (0..w * h).filter(|&i| face.data()[i] > 0.0).collect();
    if face_px.is_empty() {
        return Err(Error::parameter("the face mask is empty: are these the reference's landmarks?"));
    }
    let white = 4.0 * median(face_px.iter().map(|&i| luminance(truth.pixels()[i]) as f64).collect());
    let de = |img: &Image, i: usize| {
        delta_e_2000(
            linear_rec709_to_lab(img.pixels()[i], white),
            linear_rec709_to_lab(truth.pixels()[i], white),
        )
    };
    let de_all: Vec<f64> =
        (0..w * h).map(|i| if face.data()[i] > 0.0 { de(result, i) } else { 0.0 }).collect();
    let mut out: Stats = Vec::new();
    let mut stats = |name: &str, sel: &dyn Fn(usize) -> bool| {
        let mut v: Vec<f64> = face_px.iter().filter(|&&i| sel(i)).map(|&i| de_all[i]).collect();
        if v.is_empty() {
            return;
        }
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        out.push((format!("{name}_mean"), round(mean, 3)));
        out.push((format!("{name}_p95"), round(percentile(&mut v, 95.0), 3)));
    };
    stats("face", &|_| true);
    stats("lips", &|i| lips.data()[i] > 0.0);
    if let Some(case) = case {
        let spots = |k: &str| -> Vec<Vec<f64>> {
            case.get(k)
                .and_then(|v| v.as_array())
                .map(|a| {
                    a.iter()
                        .filter_map(|s| s.as_array().map(|s| s.iter().filter_map(|x| x.as_f64()).collect()))
                        .collect()
                })
                .unwrap_or_default()
        };
        let r = case.get("mole_radius_b").and_then(|v| v.as_f64()).unwrap_or(3.0);
        for (key, name, radius) in [
            ("a_moles", "leak", r),
            ("b_moles", "bmole", r),
            ("a_spec", "aspec", 0.0),
            ("b_spec", "bspec", 0.0),
        ] {
            let s = spots(key);
            if !s.is_empty() {
                let m = disks(w, h, &s, radius);
                stats(name, &|i| m[i]);
            }
        }
    }
    if let Some(b) = b {
        let v: f64 = face_px.iter().map(|&i| de(b, i)).sum::<f64>() / face_px.len() as f64;
        out.push(("untouched_face_mean".into(), round(v, 3)));
    }
    let mut mse = 0.0;
    let mut truth_vals = Vec::with_capacity(face_px.len() * 3);
    for &i in &face_px {
        let (p, q) = (result.pixels()[i], truth.pixels()[i]);
        for k in 0..3 {
            mse += ((p[k] - q[k]) as f64).powi(2);
            truth_vals.push(q[k] as f64);
        }
    }
    mse /= (face_px.len() * 3) as f64;
    let peak = percentile(&mut truth_vals, 99.0);
    out.push(("face_psnr_db".into(), round(10.0 * (peak * peak / mse.max(1e-20)).log10(), 2)));
    let mut outside = 0.0f64;
    for i in (0..w * h).filter(|&i| face.data()[i] <= 0.0) {
        let (p, q) = (result.pixels()[i], truth.pixels()[i]);
        for k in 0..3 {
            outside = outside.max(((p[k] - q[k]) as f64).abs());
        }
    }
    out.push(("outside_max_abs".into(), round(outside, 5)));
    Ok(out)
}

/// Formats statistics as one JSON line (keys in order).
pub fn to_json(name: Option<&str>, stats: &Stats) -> String {
    let mut parts = Vec::new();
    if let Some(n) = name {
        parts.push(format!("\"case\": {}", serde_json::Value::String(n.to_string())));
    }
    parts.extend(stats.iter().map(|(k, v)| format!("\"{k}\": {v}")));
    format!("{{{}}}", parts.join(", "))
}
