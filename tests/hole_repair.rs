//! Hole repair on real skin (issue 3, "Hole repair"): a brow-sized band cut from the
//! forehead of the public-domain faces in `tests/data`, whose skin is the ground truth.
//! The default fill takes its structure from a membrane fill and its texture from the
//! copied patches at the surrounding skin's contrast (`inpaint::Structure::Membrane`); it
//! must beat the patches' own structure on PSNR and keep the texture of the skin around
//! the hole within ±25 %.
//! `cargo run --release --example prep_report` puts these fills beside OpenCV's Telea and
//! scikit-image's biharmonic fill.

mod common;

use common::face;
use cosmetic::filter::gaussian_plane;
use cosmetic::image::{Image, Plane};
use cosmetic::inpaint::{inpaint, inpaint_with, InpaintOptions, Structure};

/// The forehead patch above the brows and a brow-shaped band hole in its middle (0.8 ×
/// 0.14 IOD, arched), as `examples/prep_report.rs` cuts them.
fn forehead_case(stem: &str) -> (Image, Plane) {
    let f = face(stem);
    let (p, iod) = (f.landmarks.points(), f.landmarks.iod());
    let up = (p[27] - p[8]).normalize_or_zero();
    let centre = (p[19] + p[24]) * 0.5 + up * (0.45 * iod);
    let (w, h) = ((1.3 * iod) as usize, (0.7 * iod) as usize);
    let (x0, y0) =
        ((centre.x - w as f32 / 2.0).max(0.0) as usize, (centre.y - h as f32 / 2.0).max(0.0) as usize);
    let patch = Image::from_fn(w, h, f.image.space, |x, y| f.image.get(x0 + x, y0 + y));
    let hole = Plane::from_fn(w, h, |x, y| {
        let u = (x as f32 - w as f32 / 2.0) / (0.4 * iod);
        let v = (y as f32 - h as f32 / 2.0 - 0.15 * iod * u * u) / (0.07 * iod);
        (u.abs() <= 1.0 && v.abs() <= 1.0 - 0.5 * u * u) as u8 as f32
    });
    (patch, hole)
}

fn psnr_in(a: &Image, truth: &Image, hole: &Plane) -> f64 {
    let (mut se, mut n) = (0.0f64, 0usize);
    for ((p, q), m) in a.pixels().iter().zip(truth.pixels()).zip(hole.data()) {
        if *m > 0.5 {
            se += (0..3).map(|c| ((p[c] - q[c]) as f64).powi(2)).sum::<f64>();
            n += 3;
        }
    }
    10.0 * (1.0 / (se / n as f64)).log10()
}

/// Mean squared luminance detail above σ = 1.5 px where `sel` holds.
fn detail(img: &Image, sel: impl Fn(usize, usize) -> bool) -> f64 {
    let l = img.luminance();
    let low = gaussian_plane(&l, 1.5);
    let (mut e, mut n) = (0.0f64, 0usize);
    for y in 0..l.height() {
        for x in 0..l.width() {
            if sel(x, y) {
                e += ((l.get(x, y) - low.get(x, y)) as f64).powi(2);
                n += 1;
            }
        }
    }
    e / n as f64
}

#[test]
fn membrane_structure_beats_the_patches_own_and_keeps_the_skin_texture() {
    for stem in ["obama_official_2012", "obama_congress_2009", "biden_blue_room_2010"] {
        let (truth, hole) = forehead_case(stem);
        let mut cut = truth.clone();
        for (p, m) in cut.pixels_mut().iter_mut().zip(hole.data()) {
            if *m > 0.5 {
                *p = [0.0; 3];
            }
        }
        let exemplar =
            InpaintOptions { seed: 1, structure: Structure::Exemplar, ..InpaintOptions::default() };
        let (split, ex) = (inpaint(&cut, &hole, None, 1), inpaint_with(&cut, &hole, None, &exemplar));
        let (p_split, p_ex) = (psnr_in(&split, &truth, &hole), psnr_in(&ex, &truth, &hole));
        // Texture: the hole against a 10 px ring of skin around it.
        let (w, h) = (hole.width(), hole.height());
        let inside = |x: usize, y: usize| hole.get(x, y) > 0.5;
        let ring = |x: usize, y: usize| {
            !inside(x, y)
                && (y.saturating_sub(10)..(y + 11).min(h))
                    .any(|yy| (x.saturating_sub(10)..(x + 11).min(w)).any(|xx| inside(xx, yy)))
        };
        let around = detail(&truth, ring);
        let (r_split, r_ex) = (detail(&split, inside) / around, detail(&ex, inside) / around);
        let r_truth = detail(&truth, inside) / around;
        eprintln!(
            "{stem}: PSNR membrane structure {p_split:.2} dB, exemplar structure {p_ex:.2} dB; \
             detail / ring: {r_split:.2}, exemplar {r_ex:.2} (truth {r_truth:.2})"
        );
        // Measured (linear light): +0.65 to +1.04 dB, detail ratios 0.84-0.95 (the
        // patches' own structure: 0.59-0.87; issue 3 asks for ±25 % of the surroundings).
        assert!(p_split >= p_ex + 0.5, "{stem}: {p_split:.2} dB vs the patches' structure {p_ex:.2} dB");
        assert!((0.75..1.25).contains(&r_split), "{stem}: detail ratio {r_split:.2} (patches {r_ex:.2})");
    }
}

/// A transfer that changes nothing gives B back under its brows and lashes: the
/// composite `α F + (1 − α) b*` takes the skin under the hair from B's own pixels
/// (`I − α F`), carried through the transfer's change, so the repaired (synthesised)
/// skin does not show through where α < 1.
#[test]
fn an_unchanged_transfer_gives_back_the_hair_and_the_skin_under_it() {
    use cosmetic::prepare::{finish_target, prepare_target, PrepParams};
    let b = face("biden_blue_room_2010");
    let params = PrepParams { hair: true, ..PrepParams::default() };
    let prepared = prepare_target(&b.image, &b.landmarks, &params, None, None).unwrap();
    let out = finish_target(prepared.image.clone(), &prepared, &params);
    let (matte, composite) = (prepared.hair.as_ref().unwrap(), prepared.hair_composite.as_ref().unwrap());
    // The composite keeps every pixel with α > 0, once, in index order.
    let hairy: Vec<usize> = (0..matte.alpha.data().len()).filter(|&i| matte.alpha.data()[i] > 0.0).collect();
    assert_eq!(composite.pixels.iter().map(|p| p.index).collect::<Vec<_>>(), hairy);
    // Mean |difference| to B, relative to B's luminance, where the hair is partly see-through.
    let (mut ours, mut synthesised, mut n) = (0.0f64, 0.0f64, 0usize);
    for hp in &composite.pixels {
        let (i, a) = (hp.index, &matte.alpha.data()[hp.index]);
        if *a > 0.05 && *a < 0.95 {
            let (o, r, t) = (out.pixels()[i], hp.repaired, b.image.pixels()[i]);
            let (f, l) = (matte.foreground.pixels()[i], cosmetic::colour::luminance(t).max(1e-4) as f64);
            let old: [f32; 3] = std::array::from_fn(|k| a * f[k] + (1.0 - a) * r[k]);
            ours += (0..3).map(|k| (o[k] - t[k]).abs() as f64).sum::<f64>() / (3.0 * l);
            synthesised += (0..3).map(|k| (old[k] - t[k]).abs() as f64).sum::<f64>() / (3.0 * l);
            n += 1;
        }
    }
    let (ours, synthesised) = (ours / n as f64, synthesised / n as f64);
    eprintln!("{n} see-through hair pixels: mean |B* − B| / L {ours:.2e}; with the repaired skin under the hair {synthesised:.4}");
    assert!(n > 500, "{n}");
    // B's highlights are split off and added back around the composite, so not exact.
    assert!(ours < 1e-4, "{ours:.6} (repaired skin under the hair: {synthesised:.4})");
}
