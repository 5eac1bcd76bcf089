//! OCIO (through `configs/cosmetic.ocio`) against hand-computed sRGB and matrix values.
//!
//! The reference here is computed in this file, independently of both OCIO and the
//! core crate: IEC 61966-2-1 sRGB (0.04045 / 12.92 toe, odd-extended below 0) and
//! RGB→XYZ matrices from the published primaries with a Bradford adaptation, all in f64.
//! Ramps: −0.1..16 for linear sources, 0..1 for `srgb`; every ordered pair of the five
//! spaces; optimisation NONE and LOSSLESS must be within 1e-5 abs, DEFAULT is reported.
//!
//! `cargo test -p cosmetic-ocio --test accuracy -- --nocapture` prints the table.

use cosmetic_ocio::{Config, Optimization};

const SPACES: [&str; 5] = ["srgb", "lin_rec709", "acescg", "aces2065-1", "raw"];
const TOL: f64 = 1e-5;

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

fn mulv(a: &M3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

fn inv(m: &M3) -> M3 {
    let [[a, b, c], [d, e, f], [g, h, i]] = *m;
    let det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
    [
        [(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det],
        [(f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det],
        [(d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det],
    ]
}

fn xyz(xy: [f64; 2]) -> [f64; 3] {
    [xy[0] / xy[1], 1.0, (1.0 - xy[0] - xy[1]) / xy[1]]
}

/// (red, green, blue, white) xy.
type Prim = [[f64; 2]; 4];
const REC709: Prim = [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06], [0.3127, 0.3290]];
const AP1: Prim = [[0.713, 0.293], [0.165, 0.830], [0.128, 0.044], [0.32168, 0.33767]];
const AP0: Prim = [[0.7347, 0.2653], [0.0, 1.0], [0.0001, -0.0770], [0.32168, 0.33767]];

fn rgb_to_xyz(p: &Prim) -> M3 {
    let (r, g, b) = (xyz(p[0]), xyz(p[1]), xyz(p[2]));
    let cols: M3 = [[r[0], g[0], b[0]], [r[1], g[1], b[1]], [r[2], g[2], b[2]]];
    let s = mulv(&inv(&cols), xyz(p[3]));
    [0, 1, 2].map(|i| [cols[i][0] * s[0], cols[i][1] * s[1], cols[i][2] * s[2]])
}

fn bradford(src: [f64; 3], dst: [f64; 3]) -> M3 {
    let m: M3 = [[0.8951, 0.2664, -0.1614], [-0.7502, 1.7135, 0.0367], [0.0389, -0.0685, 1.0296]];
    let (s, d) = (mulv(&m, src), mulv(&m, dst));
    let scale: M3 = [[d[0] / s[0], 0.0, 0.0], [0.0, d[1] / s[1], 0.0], [0.0, 0.0, d[2] / s[2]]];
    mul(&inv(&m), &mul(&scale, &m))
}

fn primaries(space: &str) -> Option<Prim> {
    match space {
        "srgb" | "lin_rec709" => Some(REC709),
        "acescg" => Some(AP1),
        "aces2065-1" => Some(AP0),
        _ => None,
    }
}

fn matrix(from: &str, to: &str) -> M3 {
    const I: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    match (primaries(from), primaries(to)) {
        (Some(a), Some(b)) if a != b => {
            let cat = bradford(xyz(a[3]), xyz(b[3]));
            mul(&inv(&rgb_to_xyz(&b)), &mul(&cat, &rgb_to_xyz(&a)))
        }
        _ => I,
    }
}

fn srgb_decode(v: f64) -> f64 {
    let a = v.abs();
    let l = if a <= 0.04045 { a / 12.92 } else { ((a + 0.055) / 1.055).powf(2.4) };
    l.copysign(v)
}

fn srgb_encode(v: f64) -> f64 {
    let a = v.abs();
    let e = if a <= 0.0031308 { a * 12.92 } else { 1.055 * a.powf(1.0 / 2.4) - 0.055 };
    e.copysign(v)
}

fn reference(from: &str, to: &str, p: [f32; 3]) -> [f64; 3] {
    let mut v = p.map(f64::from);
    if from == "raw" || to == "raw" {
        return v;
    }
    if from == "srgb" {
        v = v.map(srgb_decode);
    }
    v = mulv(&matrix(from, to), v);
    if to == "srgb" {
        v = v.map(srgb_encode);
    }
    v
}

/// A ramp of `n` values over [lo, hi] spread over three channels with different
/// phases, so that matrix rows mix different values.
fn ramp(lo: f32, hi: f32, n: usize) -> Vec<[f32; 3]> {
    let v = |i: usize| lo + (hi - lo) * (i % n) as f32 / (n - 1) as f32;
    (0..n).map(|i| [v(i), v(i + n / 3), v(i + 2 * n / 3)]).collect()
}

fn input_ramp(from: &str) -> Vec<[f32; 3]> {
    if from == "srgb" {
        ramp(0.0, 1.0, 4099)
    } else {
        ramp(-0.1, 16.0, 4099)
    }
}

/// Errors of one processor over a set of input pixels.
struct Errors {
    /// max |ocio - reference|
    abs: f64,
    /// max of |ocio - reference| - allowance, where the allowance is the f32 rounding
    /// of the matrix step carried through the sRGB curve (see `f32_allowance`).
    excess: f64,
    /// the input pixel and reference output where `abs` is largest
    at: ([f32; 3], [f64; 3]),
}

/// What f32 arithmetic alone may cost on top of 1e-5 for output channel `c`: a 3-term
/// f32 dot product is off by up to ~2 eps * sum |m_cj x_j| (catastrophic cancellation
/// on saturated colours: e.g. acescg (4.2, 9.6, 15.0) is Rec.709 red -0.0012 from terms
/// of size 7), and the sRGB encode multiplies linear errors by its slope (12.92 in the
/// toe). Zero when the pair has no matrix.
fn f32_allowance(from: &str, to: &str, p: [f32; 3], c: usize) -> f64 {
    if from == "raw" || to == "raw" || primaries(from) == primaries(to) {
        return 0.0;
    }
    let x = if from == "srgb" { p.map(|v| srgb_decode(f64::from(v))) } else { p.map(f64::from) };
    let m = matrix(from, to);
    let terms: f64 = (0..3).map(|j| (m[c][j] * x[j]).abs()).sum();
    let y = mulv(&m, x)[c].abs();
    let slope = if to != "srgb" {
        1.0
    } else if y <= 0.0031308 {
        12.92
    } else {
        1.055 / 2.4 * y.powf(1.0 / 2.4 - 1.0)
    };
    2.0 * f64::from(f32::EPSILON) * terms * slope
}

fn errors(config: &Config, from: &str, to: &str, level: Optimization, input: &[[f32; 3]]) -> Errors {
    let cpu = config.cpu_processor(from, to, level).unwrap();
    let mut out = input.to_vec();
    cpu.apply_rgb(&mut out).unwrap();
    let mut e = Errors { abs: 0.0, excess: f64::MIN, at: ([0.0; 3], [0.0; 3]) };
    for (i, o) in input.iter().zip(&out) {
        let r = reference(from, to, *i);
        for c in 0..3 {
            let d = (f64::from(o[c]) - r[c]).abs();
            assert!(d.is_finite(), "{from} -> {to} {level:?}: {o:?} for {i:?}");
            e.excess = e.excess.max(d - f32_allowance(from, to, *i, c));
            if d > e.abs {
                e.abs = d;
                e.at = (*i, r);
            }
        }
    }
    e
}

/// Grey and single-primary ramps: (v, v, v), (v, 0, 0), (0, v, 0), (0, 0, v).
fn axis_ramps(from: &str) -> Vec<[f32; 3]> {
    let (lo, hi) = if from == "srgb" { (0.0, 1.0) } else { (-0.1, 16.0) };
    let n = 2049;
    (0..n)
        .flat_map(|i| {
            let v = lo + (hi - lo) * i as f32 / (n - 1) as f32;
            [[v, v, v], [v, 0.0, 0.0], [0.0, v, 0.0], [0.0, 0.0, v]]
        })
        .collect()
}

const LEVELS: [Optimization; 3] = [Optimization::None, Optimization::Lossless, Optimization::Default];

/// Every ordered pair on grey and primary ramps, NONE and LOSSLESS: strict 1e-5 abs.
#[test]
fn every_pair_within_1e5_abs_on_axis_ramps() {
    let config = Config::cosmetic().unwrap();
    config.validate().unwrap();
    let mut worst = [0.0f64; 3];
    eprintln!("axis ramps (grey, R, G, B): max abs error");
    eprintln!("{:<11} {:<11} {:>10} {:>10} {:>10}", "from", "to", "NONE", "LOSSLESS", "DEFAULT");
    for from in SPACES {
        let input = axis_ramps(from);
        for to in SPACES {
            let e = LEVELS.map(|l| errors(&config, from, to, l, &input));
            eprintln!("{from:<11} {to:<11} {:>10.2e} {:>10.2e} {:>10.2e}", e[0].abs, e[1].abs, e[2].abs);
            for k in 0..3 {
                worst[k] = worst[k].max(e[k].abs);
            }
            for k in 0..2 {
                assert!(
                    e[k].abs <= TOL,
                    "{from} -> {to} {:?}: abs error {:e} at {:?}",
                    LEVELS[k],
                    e[k].abs,
                    e[k].at
                );
            }
        }
    }
    eprintln!("worst abs: NONE {:.3e}  LOSSLESS {:.3e}  DEFAULT {:.3e}", worst[0], worst[1], worst[2]);
}

/// Every ordered pair on mixed-channel ramps (three phases of one ramp, so saturated
/// colours far outside any gamut): within 1e-5 abs plus the f32 allowance. Strict 1e-5
/// abs holds for every pair but `acescg -> srgb` (1.2e-5, at a Rec.709 red of -0.0012
/// that f32 gets from terms of size 7, times the toe's slope 12.92): plain f32
/// arithmetic, which the core's own f32 path shares. The table prints with --nocapture.
#[test]
fn every_pair_within_1e5_on_mixed_ramps() {
    let config = Config::cosmetic().unwrap();
    let mut worst = [0.0f64; 3];
    eprintln!("mixed ramps: max abs error; worst NONE at input -> reference");
    eprintln!("{:<11} {:<11} {:>10} {:>10} {:>10}", "from", "to", "NONE", "LOSSLESS", "DEFAULT");
    for from in SPACES {
        let input = input_ramp(from);
        for to in SPACES {
            let e = LEVELS.map(|l| errors(&config, from, to, l, &input));
            eprintln!(
                "{from:<11} {to:<11} {:>10.2e} {:>10.2e} {:>10.2e}  {:?} -> {:?}",
                e[0].abs, e[1].abs, e[2].abs, e[0].at.0, e[0].at.1
            );
            for k in 0..3 {
                worst[k] = worst[k].max(e[k].abs);
            }
            for k in 0..2 {
                assert!(
                    e[k].excess <= TOL,
                    "{from} -> {to} {:?}: abs error {:e} beyond 1e-5 + f32 allowance",
                    LEVELS[k],
                    e[k].abs
                );
            }
        }
    }
    eprintln!("worst abs: NONE {:.3e}  LOSSLESS {:.3e}  DEFAULT {:.3e}", worst[0], worst[1], worst[2]);
}

#[test]
fn srgb_within_1e5_abs_on_the_sdr_range() {
    // Linear 0..1 (encoded 0..1) in and out: strict 1e-5 abs for the encodings.
    let config = Config::cosmetic().unwrap();
    for level in [Optimization::None, Optimization::Lossless] {
        let enc = config.cpu_processor("lin_rec709", "srgb", level).unwrap();
        let input = ramp(-0.1, 1.0, 4099);
        let mut out = input.clone();
        enc.apply_rgb(&mut out).unwrap();
        for (i, o) in input.iter().zip(&out) {
            for c in 0..3 {
                let d = (f64::from(o[c]) - srgb_encode(f64::from(i[c]))).abs();
                assert!(d <= TOL, "{level:?}: encode {} -> {} ({d:e})", i[c], o[c]);
            }
        }
    }
}

#[test]
fn srgb_negative_values_are_mirrored_like_the_core() {
    // The core's srgb_to_linear / linear_to_srgb are odd: f(-x) = -f(x). `style: mirror`
    // in cosmetic.ocio makes OCIO do the same; check beyond the linear toe, where
    // OCIO's default (style: linear) would differ.
    let config = Config::cosmetic().unwrap();
    for level in [Optimization::None, Optimization::Lossless] {
        let dec = config.cpu_processor("srgb", "lin_rec709", level).unwrap();
        let enc = config.cpu_processor("lin_rec709", "srgb", level).unwrap();
        for v in [-1.0f32, -0.5, -0.2, -0.05, -0.01, -0.001] {
            // Every channel, both signs: OCIO 2.1's scalar (non-SSE) mirror renderer
            // takes blue's sign from red; the SSE one is right. Catch either.
            let d = dec.apply_pixel([v, -v, v]).unwrap();
            assert!((d[2] - d[0]).abs() < 1e-7, "decode blue sign at {v}: {d:?}");
            let d2 = dec.apply_pixel([-v, v, v]).unwrap();
            assert!((d2[2] - d2[1]).abs() < 1e-7, "decode blue sign at {v}: {d2:?}");
            assert!((f64::from(d[0]) - srgb_decode(f64::from(v))).abs() < TOL, "decode {v}: {d:?}");
            assert!((d[0] + d[1]).abs() < 1e-7, "decode not odd at {v}: {d:?}");
            let e = enc.apply_pixel([v, -v, v]).unwrap();
            assert!((e[2] - e[0]).abs() < 1e-7, "encode blue sign at {v}: {e:?}");
            let e2 = enc.apply_pixel([-v, v, v]).unwrap();
            assert!((e2[2] - e2[1]).abs() < 1e-7, "encode blue sign at {v}: {e2:?}");
            assert!((f64::from(e[0]) - srgb_encode(f64::from(v))).abs() < TOL, "encode {v}: {e:?}");
            assert!((e[0] + e[1]).abs() < 1e-7, "encode not odd at {v}: {e:?}");
        }
    }
}

/// OCIO derives the linear toe of ExponentWithLinear from gamma and offset (break at
/// encoded 0.0392857 = offset / (gamma - 1), linear 0.0030399, slope 12.9232); the sRGB
/// standard and the core round it (0.04045, 0.0031308, 12.92). Measured finely around
/// the break, where the difference is largest. In exact arithmetic: decode 7.55e-7 at
/// encoded 0.0393, encode 9.76e-6 at linear 0.00304 (the slope difference 0.0032 times
/// the toe's top).
#[test]
fn srgb_toe_difference() {
    let config = Config::cosmetic().unwrap();
    let n = 20001;
    let dec = config.cpu_processor("srgb", "lin_rec709", Optimization::None).unwrap();
    let mut px: Vec<[f32; 3]> = (0..n).map(|i| [0.1 * i as f32 / (n - 1) as f32; 3]).collect();
    let input = px.clone();
    dec.apply_rgb(&mut px).unwrap();
    let worst_dec = input
        .iter()
        .zip(&px)
        .map(|(i, o)| (f64::from(o[0]) - srgb_decode(f64::from(i[0]))).abs())
        .fold(0.0, f64::max);
    let enc = config.cpu_processor("lin_rec709", "srgb", Optimization::None).unwrap();
    let mut px: Vec<[f32; 3]> = (0..n).map(|i| [0.01 * i as f32 / (n - 1) as f32; 3]).collect();
    let input = px.clone();
    enc.apply_rgb(&mut px).unwrap();
    let worst_enc = input
        .iter()
        .zip(&px)
        .map(|(i, o)| (f64::from(o[0]) - srgb_encode(f64::from(i[0]))).abs())
        .fold(0.0, f64::max);
    eprintln!("sRGB toe: max |OCIO - IEC 61966-2-1|: decode (encoded 0..0.1) {worst_dec:.3e}, encode (linear 0..0.01) {worst_enc:.3e}");
    assert!(worst_dec < 1e-6, "{worst_dec:e}");
    assert!(worst_enc <= TOL, "{worst_enc:e}");
}

#[test]
fn roles_and_aliases_resolve() {
    let config = Config::cosmetic().unwrap();
    for (name, want, data) in [
        ("scene_linear", "lin_rec709", false),
        ("reference", "lin_rec709", false),
        ("data", "raw", true),
        ("color_picking", "srgb", false),
        ("aces_interchange", "aces2065-1", false),
        ("ACES - ACEScg", "acescg", false),
        ("lin_srgb", "lin_rec709", false),
        ("SRGB", "srgb", false),
    ] {
        let info = config.resolve(name).unwrap();
        assert_eq!((info.name.as_str(), info.is_data), (want, data), "{name}");
    }
    // A role converts like the space it names.
    let a = config.cpu_processor("scene_linear", "acescg", Optimization::None).unwrap();
    let b = config.cpu_processor("lin_rec709", "acescg", Optimization::None).unwrap();
    assert_eq!(a.apply_pixel([0.2, 0.5, 3.0]).unwrap(), b.apply_pixel([0.2, 0.5, 3.0]).unwrap());
    assert!(config.cpu_processor("raw", "srgb", Optimization::None).unwrap().is_noop().unwrap());
}

#[test]
fn parallel_apply_equals_serial() {
    use rayon::prelude::*;
    let config = Config::cosmetic().unwrap();
    let cpu = config.cpu_processor("srgb", "acescg", Optimization::Lossless).unwrap();
    let input = ramp(0.0, 1.0, 1 << 18);
    let mut serial = input.clone();
    cpu.apply_rgb(&mut serial).unwrap();
    let mut parallel = input;
    parallel.par_chunks_mut(997).try_for_each(|c| cpu.apply_rgb(c)).unwrap();
    assert_eq!(serial, parallel);
}

#[test]
fn rgba_keeps_alpha_and_matches_rgb() {
    let config = Config::cosmetic().unwrap();
    let cpu = config.cpu_processor("aces2065-1", "srgb", Optimization::Lossless).unwrap();
    let rgb = [0.18f32, 0.5, 2.0];
    let mut rgba = [[rgb[0], rgb[1], rgb[2], 0.25]];
    cpu.apply_rgba(&mut rgba).unwrap();
    let want = cpu.apply_pixel(rgb).unwrap();
    assert_eq!([rgba[0][0], rgba[0][1], rgba[0][2]], want);
    assert_eq!(rgba[0][3], 0.25);
    let mut flat = vec![0.18f32, 0.5, 2.0];
    cpu.apply_rgb_interleaved(&mut flat).unwrap();
    assert_eq!(flat, want.to_vec());
    assert!(cpu.apply_rgb_interleaved(&mut [0.0; 4]).is_err());
}

#[test]
fn one_config_serves_many_threads() {
    // `Config` is Sync (calls serialised by its mutex): threads make their own
    // processors from one config and get the same numbers.
    let config = Config::cosmetic().unwrap();
    let want = config
        .cpu_processor("acescg", "srgb", Optimization::Lossless)
        .unwrap()
        .apply_pixel([0.3, 0.6, 2.0])
        .unwrap();
    std::thread::scope(|s| {
        for _ in 0..4 {
            s.spawn(|| {
                for _ in 0..50 {
                    let cpu = config.cpu_processor("acescg", "srgb", Optimization::Lossless).unwrap();
                    assert_eq!(cpu.apply_pixel([0.3, 0.6, 2.0]).unwrap(), want);
                    assert!(config.processor("acescg", "nope").is_err());
                }
            });
        }
    });
}

#[test]
fn long_buffers_are_cut_into_lines_without_losing_a_pixel() {
    // The shim feeds OCIO whole lines of 512 pixels plus a short last line: every pixel
    // of a buffer that is not a multiple of 512 must convert as it does on its own.
    let config = Config::cosmetic().unwrap();
    let cpu = config.cpu_processor("acescg", "srgb", Optimization::Lossless).unwrap();
    let input = ramp(-0.1, 4.0, 3 * 512 + 7);
    let mut rgb = input.clone();
    cpu.apply_rgb(&mut rgb).unwrap();
    let mut rgba: Vec<[f32; 4]> =
        input.iter().enumerate().map(|(i, p)| [p[0], p[1], p[2], i as f32]).collect();
    cpu.apply_rgba(&mut rgba).unwrap();
    for (i, p) in input.iter().enumerate() {
        assert_eq!(rgb[i], cpu.apply_pixel(*p).unwrap(), "RGB pixel {i}");
        // (OCIO runs alpha through the curve's alpha parameters, an identity up to
        // rounding: compare with the same pixel converted alone.)
        let mut one = [[p[0], p[1], p[2], i as f32]];
        cpu.apply_rgba(&mut one).unwrap();
        assert_eq!(rgba[i], one[0], "RGBA pixel {i}");
    }
}
