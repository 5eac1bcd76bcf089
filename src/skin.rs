//! Inherent skin features (DESIGN.md "Pre-processing" 4): melanin and hemoglobin
//! by independent component analysis in optical density (Tsumura et al., SIGGRAPH
//! 2003, "Image-based skin color and texture analysis/synthesis by extracting
//! hemoglobin and melanin information in the skin"), their high-frequency parts
//! (moles, freckles, blemishes), and removing / re-applying those features.
//!
//! # Model (Tsumura 2003, §3)
//! In optical density `od = −ln(rgb)` (linear light), skin is a sum
//! `od = m·σ_m + h·σ_h + p·1 + e`: melanin and hemoglobin densities along two
//! fixed pigment directions, plus shading `p` along `(1,1,1)` (a shading factor
//! multiplies all channels alike, i.e. adds the same density to each), plus a
//! constant. The steps:
//! 1. project `od` onto the plane ⊥ `(1,1,1)/√3`, removing shading (and exposure);
//! 2. whiten the 2-D data (PCA) and run FastICA (Hyvärinen 1999, fixed point with
//!    the logcosh contrast, `g = tanh`, deflation) to get the two pigment
//!    directions in the plane;
//! 3. the projection removed each pigment's `(1,1,1)` part too; it is restored by
//!    regressing the shading coordinate's high-pass on the two pigment high-passes
//!    (valid because shading is independent of pigment, Tsumura's assumption
//!    behind step 1). Without it, removing a mole's melanin would leave a grey spot;
//! 4. every pixel's density is decomposed on `(σ_m, σ_h, 1)` (3×3 inverse);
//! 5. features = component minus its Gaussian low-pass over the skin mask, with σ
//!    given by the caller in pixels (proportional to the face's size).
//!
//! # Sign and order of the components (ICA fixes neither)
//! * **Sign**: both pigments absorb more at short wavelengths than in the red
//!   (melanin's absorption falls monotonically with wavelength; hemoglobin's Soret
//!   and Q bands lie in the blue–green), so a positive density must raise blue
//!   density above red: we sign each direction so that `σ_B − σ_R > 0`.
//! * **Order**: hemoglobin's Q-band peaks (542/577 nm) put its green density above
//!   its blue one, while melanin's monotone curve puts blue above green; so the
//!   direction with the larger `σ_G − σ_B` is hemoglobin. That difference does not
//!   change when a multiple of `(1,1,1)` is added, so the rule works on the
//!   projected directions of step 2 as well. (The `ica.py` peer orders by `σ_G`
//!   alone; on its data both rules agree.)
//!
//! Exposure: scaling the image adds `−ln k` along `(1,1,1)`, which only moves the
//! shading coordinate, so directions, densities and features are unchanged, and
//! removing or applying features commutes with exposure.

use crate::error::{Error, Result};
use crate::filter::masked_gaussian_plane;
use crate::image::{Image, Plane};
use glam::{DMat3, DVec3};

/// Upper bound on the pixels used for ICA (a deterministic stride above it).
const MAX_ICA_SAMPLES: usize = 1 << 16;

/// Pigment directions in optical-density space (unit vectors, R G B).
#[derive(Clone, Debug, PartialEq)]
pub struct SkinDirections {
    /// Melanin, with its `(1,1,1)` part restored (step 3).
    pub melanin: [f32; 3],
    /// Hemoglobin, with its `(1,1,1)` part restored (step 3).
    pub hemoglobin: [f32; 3],
    /// Melanin as found by ICA in the plane ⊥ (1,1,1) (unit; comparable with `ica.py`).
    pub melanin_plane: [f32; 3],
    /// Hemoglobin as found by ICA in the plane ⊥ (1,1,1).
    pub hemoglobin_plane: [f32; 3],
    /// FastICA iterations of the first component.
    pub iterations: usize,
}

/// Pigment planes of an image and their high-frequency parts.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinComponents {
    /// Melanin density per pixel (along `directions.melanin`).
    pub melanin: Plane,
    /// Hemoglobin density per pixel.
    pub hemoglobin: Plane,
    /// Shading coordinate along (1,1,1)/√3 (includes exposure).
    pub shading: Plane,
    /// Melanin minus its low-pass, inside the skin mask (0 outside).
    pub melanin_detail: Plane,
    /// Hemoglobin minus its low-pass, inside the skin mask.
    pub hemoglobin_detail: Plane,
    pub directions: SkinDirections,
}

/// Options of [`skin_components_with`].
#[derive(Clone, Debug, PartialEq)]
pub struct SkinOptions {
    /// FastICA iteration limit.
    pub max_iterations: usize,
    /// FastICA convergence: `1 − |w·w_old|` below this.
    pub tolerance: f64,
}

impl Default for SkinOptions {
    fn default() -> Self {
        SkinOptions { max_iterations: 500, tolerance: 1e-10 }
    }
}

/// 1/√3 (the shading axis (1,1,1)/√3 has this in every channel).
const FRAC_1_SQRT_3: f64 = 0.577_350_269_189_625_8;
const S: DVec3 = DVec3::new(FRAC_1_SQRT_3, FRAC_1_SQRT_3, FRAC_1_SQRT_3);

/// Orthonormal basis of the plane ⊥ (1,1,1).
fn plane_basis() -> (DVec3, DVec3) {
    (DVec3::new(1.0, -1.0, 0.0) / 2f64.sqrt(), DVec3::new(1.0, 1.0, -2.0) / 6f64.sqrt())
}

/// Skin components with default options (module docs). `skin_mask > 0.5` selects
/// the ICA samples; `scale_px` is the σ of the feature low-pass in pixels (e.g.
/// 0.05 × the inter-ocular distance).
pub fn skin_components(img: &Image, skin_mask: &Plane, scale_px: f32) -> Result<SkinComponents> {
    skin_components_with(img, skin_mask, scale_px, &SkinOptions::default())
}

/// `od = −ln(max(v, floor))` per channel (Tsumura 2003, §3).
fn density(p: [f32; 3], floor: f32) -> DVec3 {
    DVec3::new(-(p[0].max(floor) as f64).ln(), -(p[1].max(floor) as f64).ln(), -(p[2].max(floor) as f64).ln())
}

/// [`skin_components`] with explicit options.
pub fn skin_components_with(
    img: &Image,
    skin_mask: &Plane,
    scale_px: f32,
    opts: &SkinOptions,
) -> Result<SkinComponents> {
    let (w, h) = img.dimensions();
    if (skin_mask.width(), skin_mask.height()) != (w, h) {
        return Err(Error::parameter("skin mask size does not match the image"));
    }
    if !(scale_px.is_finite() && scale_px > 0.0) {
        return Err(Error::parameter("skin feature scale must be finite and > 0 pixels"));
    }
    let finite = |p: &[f32; 3]| p.iter().all(|v| v.is_finite());
    let skin: Vec<usize> =
        (0..w * h).filter(|&i| skin_mask.data()[i] > 0.5 && finite(&img.pixels()[i])).collect();
    if skin.len() < 64 {
        return Err(Error::parameter(format!("only {} skin pixels: too few for ICA", skin.len())));
    }
    // Relative floor: 1e-3 of the mean skin value (keeps exposure invariance).
    let mean_v =
        skin.iter().map(|&i| img.pixels()[i].iter().map(|v| *v as f64).sum::<f64>() / 3.0).sum::<f64>()
            / skin.len() as f64;
    if mean_v.is_nan() || mean_v <= 0.0 {
        return Err(Error::parameter("skin pixels are not positive"));
    }
    let floor = (1e-3 * mean_v) as f32;
    let samples: Vec<usize> = {
        let ok: Vec<usize> =
            skin.iter().copied().filter(|&i| img.pixels()[i].iter().all(|v| *v > floor)).collect();
        let stride = ok.len().div_ceil(MAX_ICA_SAMPLES).max(1);
        ok.into_iter().step_by(stride).collect()
    };
    if samples.len() < 64 {
        return Err(Error::parameter("too few unclipped skin pixels for ICA"));
    }
    let (u1, u2) = plane_basis();
    // Step 1: 2-D coordinates in the plane ⊥ (1,1,1) (Tsumura 2003, shading removal).
    let ys: Vec<[f64; 2]> = samples
        .iter()
        .map(|&i| {
            let od = density(img.pixels()[i], floor);
            [od.dot(u1), od.dot(u2)]
        })
        .collect();
    let (plane_m, plane_h, iterations) = fastica_plane(&ys, opts)?;
    let to3 = |a: [f64; 2]| (u1 * a[0] + u2 * a[1]).normalize();
    let (mut am, mut ah) = (to3(plane_m), to3(plane_h));
    // Sign: σ_B − σ_R > 0 for both pigments (module docs).
    if am.z - am.x < 0.0 {
        am = -am;
    }
    if ah.z - ah.x < 0.0 {
        ah = -ah;
    }
    // Order: hemoglobin has the larger σ_G − σ_B (module docs).
    if am.y - am.z > ah.y - ah.z {
        std::mem::swap(&mut am, &mut ah);
    }
    let (pm, ph) = (am, ah);
    // Step 4 on the plane directions, then step 3 (restore the (1,1,1) parts).
    let decompose = |m: DMat3| -> (Plane, Plane, Plane) {
        let inv = m.inverse();
        let mut c = [Plane::zeros(w, h), Plane::zeros(w, h), Plane::zeros(w, h)];
        for (i, p) in img.pixels().iter().enumerate() {
            let v = if finite(p) { inv * density(*p, floor) } else { DVec3::ZERO };
            c[0].data_mut()[i] = v.x as f32;
            c[1].data_mut()[i] = v.y as f32;
            c[2].data_mut()[i] = v.z as f32;
        }
        let [a, b, s] = c;
        (a, b, s)
    };
    let mask_w = Plane::from_vec(
        w,
        h,
        skin_mask
            .data()
            .iter()
            .zip(img.pixels())
            .map(|(m, p)| if finite(p) { m.clamp(0.0, 1.0) } else { 0.0 })
            .collect(),
    )
    .expect("size");
    let highpass = |p: &Plane| -> Plane {
        let (lo, _) = masked_gaussian_plane(p, &mask_w, scale_px);
        Plane::from_vec(
            w,
            h,
            p.data().iter().zip(lo.data()).zip(mask_w.data()).map(|((v, l), m)| (v - l) * m).collect(),
        )
        .expect("size")
    };
    let (m0, h0, s0) = decompose(DMat3::from_cols(pm, ph, S));
    let (mh, hh, sh) = (highpass(&m0), highpass(&h0), highpass(&s0));
    // Step 3: least squares p_hf ≈ t_m m_hf + t_h h_hf over the skin samples.
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    for &i in &samples {
        let (m, hb, s) = (mh.data()[i] as f64, hh.data()[i] as f64, sh.data()[i] as f64);
        a11 += m * m;
        a12 += m * hb;
        a22 += hb * hb;
        b1 += m * s;
        b2 += hb * s;
    }
    let det = a11 * a22 - a12 * a12;
    let (tm, th) = if det > 1e-12 * (a11 * a22).max(1e-300) {
        ((b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det)
    } else {
        (0.0, 0.0)
    };
    // Full directions σ = σ_plane + t·(1,1,1)/√3, unit length.
    let fm = (pm + S * tm).normalize();
    let fh = (ph + S * th).normalize();
    let (melanin, hemoglobin, shading) = decompose(DMat3::from_cols(fm, fh, S));
    let melanin_detail = highpass(&melanin);
    let hemoglobin_detail = highpass(&hemoglobin);
    let f32v = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
    Ok(SkinComponents {
        melanin,
        hemoglobin,
        shading,
        melanin_detail,
        hemoglobin_detail,
        directions: SkinDirections {
            melanin: f32v(fm),
            hemoglobin: f32v(fh),
            melanin_plane: f32v(pm),
            hemoglobin_plane: f32v(ph),
            iterations,
        },
    })
}

/// FastICA on 2-D data: returns the two mixing directions (plane coordinates) and
/// the iterations of the first. PCA whitening, then the one-unit fixed point
/// `w⁺ = E[z g(wᵀz)] − E[g'(wᵀz)] w`, `g = tanh` (Hyvärinen 1999, eq. 20, logcosh
/// contrast); in 2-D the deflated second unit is the perpendicular of the first.
fn fastica_plane(ys: &[[f64; 2]], opts: &SkinOptions) -> Result<([f64; 2], [f64; 2], usize)> {
    let n = ys.len() as f64;
    let mean = ys.iter().fold([0.0, 0.0], |a, y| [a[0] + y[0] / n, a[1] + y[1] / n]);
    let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
    for y in ys {
        let (a, b) = (y[0] - mean[0], y[1] - mean[1]);
        cxx += a * a / n;
        cxy += a * b / n;
        cyy += b * b / n;
    }
    // Eigen-decomposition of the 2×2 covariance (closed form).
    let tr = cxx + cyy;
    let disc = ((cxx - cyy).powi(2) / 4.0 + cxy * cxy).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, tr / 2.0 - disc);
    if l2.is_nan() || l2 <= 1e-14 * l1.max(1e-300) {
        return Err(Error::parameter("skin densities span less than two directions: ICA is undefined"));
    }
    let e1 = if cxy.abs() > 1e-300 {
        let v = [l1 - cyy, cxy];
        let l = (v[0] * v[0] + v[1] * v[1]).sqrt();
        [v[0] / l, v[1] / l]
    } else if cxx >= cyy {
        [1.0, 0.0]
    } else {
        [0.0, 1.0]
    };
    let e2 = [-e1[1], e1[0]];
    // Whitening z = Λ^{-1/2} Eᵀ (y − μ) (Hyvärinen & Oja 2000, §5.2).
    let (s1, s2) = (l1.sqrt(), l2.sqrt());
    let zs: Vec<[f64; 2]> = ys
        .iter()
        .map(|y| {
            let (a, b) = (y[0] - mean[0], y[1] - mean[1]);
            [(a * e1[0] + b * e1[1]) / s1, (a * e2[0] + b * e2[1]) / s2]
        })
        .collect();
    // Deterministic start away from the axes.
    let mut wv = [0.8f64, 0.6];
    let mut iterations = opts.max_iterations;
    for it in 0..opts.max_iterations {
        let (mut a, mut b, mut gp) = (0.0, 0.0, 0.0);
        for z in &zs {
            let u = wv[0] * z[0] + wv[1] * z[1];
            let t = u.tanh();
            a += z[0] * t;
            b += z[1] * t;
            // g'(u) = 1 − tanh²(u).
            gp += 1.0 - t * t;
        }
        // w⁺ = E[z g(wᵀz)] − E[g'(wᵀz)] w (Hyvärinen 1999, eq. 20).
        let nw = [a / n - gp / n * wv[0], b / n - gp / n * wv[1]];
        let l = (nw[0] * nw[0] + nw[1] * nw[1]).sqrt();
        if l.is_nan() || l <= 0.0 {
            break;
        }
        let nw = [nw[0] / l, nw[1] / l];
        let conv = 1.0 - (nw[0] * wv[0] + nw[1] * wv[1]).abs();
        wv = nw;
        if conv < opts.tolerance {
            iterations = it + 1;
            break;
        }
    }
    let w2 = [-wv[1], wv[0]];
    // Mixing A = E Λ^{1/2} Wᵀ: column i = E Λ^{1/2} w_i (directions in plane coordinates).
    let col =
        |wi: [f64; 2]| [e1[0] * s1 * wi[0] + e2[0] * s2 * wi[1], e1[1] * s1 * wi[0] + e2[1] * s2 * wi[1]];
    Ok((col(wv), col(w2), iterations))
}

/// The density change `Δod = md·σ_m + hd·σ_h` of the features at pixel `i`.
fn feature_density(c: &SkinComponents, i: usize) -> [f32; 3] {
    let (m, hb) = (c.melanin_detail.data()[i], c.hemoglobin_detail.data()[i]);
    let (dm, dh) = (c.directions.melanin, c.directions.hemoglobin);
    [m * dm[0] + hb * dh[0], m * dm[1] + hb * dh[1], m * dm[2] + hb * dh[2]]
}

/// Removes `amount` (0..1) of the features: `rgb · exp(amount·Δod)` (density
/// subtracted in optical density, Tsumura 2003 §4). `comps` must come from this
/// image (same geometry).
///
/// # Panics
/// When `comps` has another size than `img`.
pub fn remove_features(img: &Image, comps: &SkinComponents, amount: f32) -> Image {
    scale_by_density(img, comps, amount)
}

/// Applies features of `comps` (from another image of the same geometry, e.g. B's
/// own before transfer) with `strength`: `rgb · exp(−strength·Δod)` (density added).
///
/// # Panics
/// When `comps` has another size than `img`.
pub fn apply_features(img: &Image, comps: &SkinComponents, strength: f32) -> Image {
    scale_by_density(img, comps, -strength)
}

fn scale_by_density(img: &Image, comps: &SkinComponents, k: f32) -> Image {
    assert_eq!(
        (comps.melanin_detail.width(), comps.melanin_detail.height()),
        img.dimensions(),
        "skin components must have the image's size"
    );
    let mut out = img.clone();
    for (i, p) in out.pixels_mut().iter_mut().enumerate() {
        let d = feature_density(comps, i);
        for c in 0..3 {
            // rgb' = rgb · exp(k·Δod): exp(−od) with od' = od − k·Δod (Tsumura 2003, §4).
            p[c] *= (k * d[c]).exp();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;
    use crate::filter::gaussian_plane;

    fn uniform(x: usize, y: usize, s: u32) -> f64 {
        let mut v = (x as u32).wrapping_mul(0x9e37_79b9)
            ^ (y as u32).wrapping_mul(0x85eb_ca6b)
            ^ s.wrapping_mul(0x27d4_eb2f);
        v ^= v >> 16;
        v = v.wrapping_mul(0x7feb_352d);
        v ^= v >> 15;
        v = v.wrapping_mul(0x846c_a68b);
        v ^= v >> 16;
        (v as f64 + 0.5) / (u32::MAX as f64 + 1.0)
    }

    fn unit(v: [f64; 3]) -> DVec3 {
        DVec3::from_array(v).normalize()
    }

    /// The `ica.py` peer's synthetic skin (shared/peers/gen_data.py): melanin
    /// ~ Γ(2, 0.15) per pixel, hemoglobin ~ Exp(0.2) blurred σ 2 px, smooth shading
    /// up to 0.1 along (1,1,1), base density (0.1, 0.3, 0.4); optional dark mole of
    /// peak melanin density `mole` (σ 3 px) at (64, 64).
    fn synthetic(n: usize, mole: f64, shade_seed: u32) -> (Image, DVec3, DVec3) {
        let mel = unit([0.45, 0.58, 0.68]);
        let hem = unit([0.20, 0.78, 0.59]);
        // Γ(2, θ) = sum of two Exp(θ).
        let cm = |x, y| -0.15 * (uniform(x, y, 1).ln() + uniform(x, y, 2).ln());
        let ch = gaussian_plane(&Plane::from_fn(n, n, |x, y| (-0.2 * uniform(x, y, 3).ln()) as f32), 2.0);
        let img = Image::from_fn(n, n, ColourSpace::LinRec709, |x, y| {
            let shade = 0.05
                + 0.05
                    * ((x as f64 / n as f64 * 3.0 + shade_seed as f64).sin()
                        * (y as f64 / n as f64 * 2.0).cos());
            let (dx, dy) = (x as f64 - 64.0, y as f64 - 64.0);
            let m = cm(x, y) + mole * (-(dx * dx + dy * dy) / 18.0).exp();
            let od = mel * m + hem * ch.get(x, y) as f64 + DVec3::splat(shade) + DVec3::new(0.1, 0.3, 0.4);
            [(-od.x).exp() as f32, (-od.y).exp() as f32, (-od.z).exp() as f32]
        });
        (img, mel, hem)
    }

    fn angle_deg(a: DVec3, b: DVec3) -> f64 {
        a.normalize().dot(b.normalize()).abs().min(1.0).acos().to_degrees()
    }

    fn proj(v: DVec3) -> DVec3 {
        v - S * v.dot(S)
    }

    #[test]
    fn recovers_pigment_directions() {
        let n = 128;
        let (img, mel, hem) = synthetic(n, 0.0, 0);
        let c = skin_components(&img, &Plane::filled(n, n, 1.0), 12.0).unwrap();
        let d = &c.directions;
        let v = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        let (pm, ph) =
            (angle_deg(v(d.melanin_plane), proj(mel)), angle_deg(v(d.hemoglobin_plane), proj(hem)));
        let (fm, fh) = (angle_deg(v(d.melanin), mel), angle_deg(v(d.hemoglobin), hem));
        eprintln!(
            "ICA {} it; in-plane error mel {pm:.2}° hem {ph:.2}°; full error mel {fm:.2}° hem {fh:.2}°; dirs {:?} {:?}",
            d.iterations, d.melanin, d.hemoglobin
        );
        assert!(pm < 2.0 && ph < 3.0, "in-plane {pm} {ph}");
        assert!(fm < 3.0 && fh < 4.0, "full {fm} {fh}");
        // Sign rule: blue density above red.
        assert!(d.melanin[2] > d.melanin[0] && d.hemoglobin[2] > d.hemoglobin[0]);
    }

    #[test]
    fn exposure_invariant() {
        let n = 96;
        let (img, _, _) = synthetic(n, 1.0, 0);
        let mask = Plane::filled(n, n, 1.0);
        let a = skin_components(&img, &mask, 12.0).unwrap();
        let b = skin_components(&img.scaled(3.0), &mask, 12.0).unwrap();
        for c in 0..3 {
            assert!((a.directions.melanin[c] - b.directions.melanin[c]).abs() < 1e-4);
        }
        let maxd = a
            .melanin_detail
            .data()
            .iter()
            .zip(b.melanin_detail.data())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(maxd < 1e-3, "{maxd}");
    }

    #[test]
    fn removes_a_mole_and_reapplies_it() {
        let n = 128;
        let mask = Plane::filled(n, n, 1.0);
        let (with, mel, _) = synthetic(n, 1.0, 0);
        let (without, _, _) = synthetic(n, 0.0, 0);
        let cw = skin_components(&with, &mask, 20.0).unwrap();
        let co = skin_components(&without, &mask, 20.0).unwrap();
        let rw = remove_features(&with, &cw, 1.0);
        let ro = remove_features(&without, &co, 1.0);
        // Residual of the mole after removal, in density units, over a 13×13 window,
        // against the mole's own peak density change along melanin (≈ 1.0·|mel| ≈ 1).
        let (mut resid, mut before) = (0.0f32, 0.0f32);
        for y in 58..=70 {
            for x in 58..=70 {
                for c in 0..3 {
                    resid = resid.max((rw.get(x, y)[c] / ro.get(x, y)[c]).ln().abs());
                    before = before.max((with.get(x, y)[c] / without.get(x, y)[c]).ln().abs());
                }
            }
        }
        eprintln!("mole: peak density change {before:.3}, after removal {resid:.4}");
        assert!(resid < 0.05 * before, "residual {resid} of {before}");
        // Re-applying the same features restores the image.
        let back = apply_features(&rw, &cw, 1.0);
        for (p, q) in back.pixels().iter().zip(with.pixels()) {
            for c in 0..3 {
                assert!((p[c] / q[c] - 1.0).abs() < 1e-4);
            }
        }
        // Features carried onto another image of the same geometry (differently lit):
        // the mole appears there with the density it had (minus the low-pass leak).
        let (other, _, _) = synthetic(n, 0.0, 5);
        let co2 = skin_components(&other, &mask, 20.0).unwrap();
        let target = remove_features(&other, &co2, 1.0);
        let carried = apply_features(&target, &cw, 1.0);
        let got = -(carried.get(64, 64)[2] / target.get(64, 64)[2]).ln();
        let want = -(with.get(64, 64)[2] / rw.get(64, 64)[2]).ln();
        assert!((got - want).abs() < 1e-3, "carried {got} vs source {want}");
        // The mole's part of the removed density (the per-pixel melanin noise is the
        // same in both images) is the true peak along melanin, less the low-pass leak.
        let mole_part = want + (without.get(64, 64)[2] / ro.get(64, 64)[2]).ln();
        eprintln!("mole blue density removed {mole_part:.3} (true peak {:.3})", mel.z);
        assert!((mole_part as f64 - mel.z).abs() < 0.05 * mel.z, "{mole_part}");
    }

    #[test]
    fn errors_on_bad_input() {
        let (img, _, _) = synthetic(32, 0.0, 0);
        assert!(skin_components(&img, &Plane::zeros(32, 32), 5.0).is_err());
        assert!(skin_components(&img, &Plane::filled(16, 16, 1.0), 5.0).is_err());
        assert!(skin_components(&img, &Plane::filled(32, 32, 1.0), 0.0).is_err());
        // Grey (one direction only): ICA undefined, an error and not a panic.
        let grey =
            Image::from_fn(32, 32, ColourSpace::LinRec709, |x, y| [0.1 + 0.01 * ((x + y) % 7) as f32; 3]);
        assert!(skin_components(&grey, &Plane::filled(32, 32, 1.0), 5.0).is_err());
    }
}
