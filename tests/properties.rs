//! Property tests (proptest) of the whole pipeline on small procedural faces:
//! γ = 0 is the identity, finite in ⇒ finite out, exposure invariance, pixels
//! without make-up are B's bit for bit, HDR values pass unclamped.

use cosmetic::colour::ColourSpace;
use cosmetic::landmarks::canonical::CANONICAL_68;
use cosmetic::landmarks::Landmarks;
use cosmetic::pipeline::{transfer, transfer_detailed, Appearance, Face, Params};
use cosmetic::poisson::Solver;
use cosmetic::transfer::RegionParams;
use cosmetic::Image;
use glam::Vec2;
use proptest::prelude::*;

const W: usize = 96;
const H: usize = 112;

/// The canonical face placed in a W×H frame with a small affine perturbation.
fn landmarks(dx: f32, dy: f32, sx: f32) -> Landmarks {
    Landmarks::new(
        CANONICAL_68
            .iter()
            .map(|p| Vec2::new(8.0 + dx + p[0] * 80.0 * sx, 4.0 + dy + p[1] * 100.0))
            .collect(),
    )
    .unwrap()
}

/// A skin-like procedural image: smooth shading, some texture, lit by `gain`; pigment
/// texture (melanin and hemoglobin, ±2 % optical density) and a mole on the left cheek,
/// so that the skin-feature stage finds pigment directions and a spot to fill.
fn skin(seed: u32, gain: f32) -> Image {
    let s = seed as f32 * 0.37;
    let hash = |x: usize, y: usize, k: usize| {
        ((x * 73 + y * 151 + k * 29 + seed as usize) % 101) as f32 / 50.0 - 1.0
    };
    Image::from_fn(W, H, ColourSpace::LinRec709, |x, y| {
        let (u, v) = (x as f32 / W as f32, y as f32 / H as f32);
        let shade = 0.6 + 0.4 * (3.0 * u + s).sin() * (2.0 * v + 0.5 * s).cos();
        let tex = 1.0 + 0.05 * ((x * 7 + y * 13 + seed as usize) % 17) as f32 / 17.0;
        let d2 = (x as f32 - 34.0).powi(2) + (y as f32 - 60.0).powi(2);
        let m = 0.02 * hash(x, y, 1) + if d2 <= 2.0 { 0.5 } else { 0.0 };
        let hb = 0.02 * hash(y, x, 2);
        // Density along melanin (0.32, 0.49, 0.81) and hemoglobin (0.20, 0.78, 0.59).
        let od = [0.32 * m + 0.20 * hb, 0.49 * m + 0.78 * hb, 0.81 * m + 0.59 * hb];
        let base = [0.45, 0.30, 0.22];
        std::array::from_fn(|c| gain * base[c] * shade * tex * (-od[c]).exp())
    })
}

fn region() -> impl Strategy<Value = RegionParams> {
    (0.0f32..=1.0, 0.0f32..=1.5, 0.0f32..=1.0).prop_map(|(amount, texture, cover)| RegionParams {
        amount,
        texture,
        cover,
    })
}

fn case() -> impl Strategy<Value = (Face, Face, Face, Params)> {
    (0u32..50, 0u32..50, -3.0f32..3.0, -3.0f32..3.0, 0.92f32..1.08, region(), region(), region()).prop_map(
        |(sa, sb, dx, dy, sx, skin_p, eyes_p, lips_p)| {
            let la = landmarks(0.0, 0.0, 1.0);
            let a = Face { image: skin(sa, 1.0), landmarks: la.clone() };
            // A*: a look painted as a smooth multiplicative tint.
            let mut astar = a.image.clone();
            for (i, p) in astar.pixels_mut().iter_mut().enumerate() {
                let (x, y) = ((i % W) as f32, (i / W) as f32);
                let t = 1.0 + 0.3 * ((x * 0.2).sin() * (y * 0.15).cos());
                *p = [p[0] * t, p[1] * 0.8, p[2] * (2.0 - t)];
            }
            let a_star = Face { image: astar, landmarks: la };
            let b = Face { image: skin(sb, 1.3), landmarks: landmarks(dx, dy, sx) };
            let params = Params {
                skin: skin_p,
                eyes: eyes_p,
                lips: lips_p,
                appearance: Appearance::Screened {
                    scale: 0.1,
                    solver: Solver::Multigrid { tolerance: 1e-7, max_cycles: 200 },
                },
                ..Params::default()
            };
            (a, a_star, b, params)
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn zero_amount_is_identity((a, a_star, b, mut p) in case()) {
        p.skin.amount = 0.0;
        p.eyes.amount = 0.0;
        p.lips.amount = 0.0;
        let out = transfer(&a, &a_star, &b, &p).unwrap();
        prop_assert_eq!(out.pixels(), b.image.pixels());
    }

    #[test]
    fn finite_in_finite_out_and_untouched_outside((a, a_star, b, p) in case()) {
        let d = transfer_detailed(&a, &a_star, &b, &p).unwrap();
        prop_assert!(d.image.find_nonfinite().is_none());
        for (i, (x, y)) in d.image.pixels().iter().zip(b.image.pixels()).enumerate() {
            if d.amount.data()[i] == 0.0 {
                prop_assert_eq!(x, y);
            }
        }
    }

    #[test]
    fn exposure_of_the_target_scales_the_result((a, a_star, b, p) in case(), k in 0.05f32..20.0) {
        let base = transfer(&a, &a_star, &b, &p).unwrap();
        let bk = Face { image: b.image.scaled(k), landmarks: b.landmarks.clone() };
        let out = transfer(&a, &a_star, &bk, &p).unwrap();
        for (x, y) in out.pixels().iter().zip(base.pixels()) {
            for c in 0..3 {
                let want = y[c] * k;
                // 3e-4: the solve's f32 rounding floor on these small faces (the saved
                // regression cases found that B's ICA feature split, then always on, broke
                // the contract by 0.6 %).
                prop_assert!((x[c] - want).abs() <= 3e-4 * want.abs().max(0.02 * k), "{} vs {}", x[c], want);
            }
        }
    }

    #[test]
    fn exposure_of_the_example_pair_changes_nothing((a, a_star, b, p) in case(), k in 0.05f32..20.0) {
        let base = transfer(&a, &a_star, &b, &p).unwrap();
        let ak = Face { image: a.image.scaled(k), landmarks: a.landmarks.clone() };
        let ask = Face { image: a_star.image.scaled(k), landmarks: a_star.landmarks.clone() };
        let out = transfer(&ak, &ask, &b, &p).unwrap();
        for (x, y) in out.pixels().iter().zip(base.pixels()) {
            for c in 0..3 {
                prop_assert!((x[c] - y[c]).abs() <= 3e-4 * y[c].abs().max(0.02), "{} vs {}", x[c], y[c]);
            }
        }
    }
}
