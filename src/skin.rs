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
//!    directions in the plane (from several starts; "Choosing among ICA's fixed
//!    points" below says which is kept);
//! 3. the projection removed each pigment's `(1,1,1)` part too; it is restored by
//!    regressing the shading coordinate's high-pass on the two pigment high-passes
//!    (valid because shading is independent of pigment, Tsumura's assumption
//!    behind step 1). Without it, removing a mole's melanin would leave a grey spot;
//! 4. every pixel's density is decomposed on `(σ_m, σ_h, 1)` (3×3 inverse);
//! 5. features = component minus its Gaussian low-pass over the skin mask, with σ
//!    given by the caller in pixels (proportional to the face's size);
//! 6. where a pigment feature stands out (its high-pass is 2–4 robust σ above the
//!    skin's pigment texture), the shading coordinate's high-pass there is counted
//!    as part of the feature too. This departs from "features = pigment high-pass"
//!    (DESIGN.md): on real faces step 3 leaves part of a mole's (1,1,1) density in
//!    the shading coordinate (the regression sees all of the skin's melanin, whose
//!    elevation differs from a mole's, and is attenuated by noise), so without
//!    step 6 a removed mole stays half visible; away from features the gate is 0
//!    and wrinkles and pores keep their shading.
//!
//! # Order and sign of the components (ICA fixes neither)
//! Each ICA direction is matched to one of two **reference pigment directions**,
//! projected into the same plane, by the assignment of smaller summed line angle (the
//! same rule that measures a pair's misfit, next section), and signed to point the
//! same way as its reference:
//! * melanin: `∝ (λ_R/λ)^3.46` at the band centres R 610, G 540, B 465 nm, i.e.
//!   `(1, 1.52, 2.56)` (melanin absorption falls monotonically with wavelength,
//!   `μ_a ∝ λ^−3.46`, Jacques 1998 "Skin optics"), unit `(0.32, 0.49, 0.81)`;
//! * hemoglobin: `(0.20, 0.78, 0.59)`: green above blue above red, oxy-hemoglobin's
//!   Q bands (542/577 nm) in green, little absorption beyond 600 nm (Prahl's
//!   tabulation); the same vector as the `ica.py` peer's synthetic truth.
//!
//! The references label the ICA output (the two are ~60° apart in the plane, so
//! labelling is unambiguous for any plausible result) and choose among its fixed
//! points (next section); they never move a fixed point. The peer orders by green
//! density and signs by blue > red; on its data the rules agree.
//!
//! # Choosing among ICA's fixed points
//! On real faces the contrast is flat and FastICA has more than one fixed point: on
//! c03's A (`shared/data/synthetic`) one at 21° of the whitened plane, 24° (summed
//! over the two directions) from the references, and one at 76°, 82° from them; the
//! single fixed start used before reached the first by luck of its basin, and a
//! start at the contrast's global maximum reached the second, and c03's leak went
//! from 1.01 to 2.48 ΔE00. So the fixed point is found from 12 starts over
//! the half circle (on a stride of ≤ 8192 samples), each distinct one is refined on
//! all samples, and the one nearest the references wins.
//!
//! Where even that one is more than [`MAX_MISFIT_DEG`] (60°, 30° per direction on
//! average) from the references, the two independent directions of this skin are
//! not melanin and hemoglobin (e.g. de-haired c03 B: 76°; its moles then came out
//! with negative melanin) and the reference directions are used instead
//! ([`DirectionSource::Reference`]; `prepare` notes it).
//!
//! # Restoring the (1,1,1) part (step 3)
//! The regression is used when it is well conditioned and gives physically
//! possible directions (absorbance is non-negative in every band: all three
//! components ≥ −0.02); otherwise (real faces often break the independence of
//! shading and pigment high-passes: wrinkles, pores, make-up) each plane direction
//! is lifted to its reference's elevation above the plane. [`SkinDirections::lift`]
//! says which was used.
//!
//! Measured on the `ica.py` peer's synthetic patch (256², same file): in-plane
//! errors 0.15° (melanin) and 1.80° (hemoglobin), peer 0.14° / 1.03°; full
//! directions after step 3: 0.03° / 2.35°. On the synthetic real-face cases with
//! moles (`c03`, `c04`, B), removal brought moles from 0.26–0.45 of their
//! surroundings' green to 0.71–1.0 at `scale_px` = 0.08·iod.
//!
//! Exposure: scaling the image adds `−ln k` along `(1,1,1)`, which only moves the
//! shading coordinate, so directions, densities and features are unchanged, and
//! removing or applying features commutes with exposure. In floating point the
//! densities are taken of `v / median` (the skin's median of the channel means): for
//! a power of two k that quotient has the same bits, so every output is bit for bit
//! the same; for any other k the quotient is rounded once (~6e-8). Spreads that
//! normalise a z-score (the feature gate, the spot detector in `prepare.rs`) and the
//! ICA's chromatic spread are floored at [`MIN_DETAIL_OD`] in density units (which
//! exposure does not change): without it, a face whose colour varies only with shading
//! would have its rounding noise scored against itself, and a rescaled copy's different
//! rounding would light other pixels (what broke tests/properties.rs before).

use crate::error::{Error, Result};
use crate::filter::{gaussian_plane, masked_gaussian_plane_over};
use crate::image::{Image, Plane};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// Upper bound on the pixels used for ICA (a deterministic stride above it).
const MAX_ICA_SAMPLES: usize = 1 << 16;
/// Smallest robust spread of a density detail that counts as texture, in optical
/// density (module docs, "Exposure"): 0.1 % of the light, ~10⁴ × f32 rounding. A
/// density difference does not change with exposure, so this absolute floor keeps the
/// z-score gates exposure invariant where a spread of pure rounding noise would not be.
pub const MIN_DETAIL_OD: f32 = 1e-3;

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
    /// How the (1,1,1) parts were restored (module docs, step 3).
    pub lift: Lift,
    /// Where the in-plane directions come from (module docs, "Choosing among ICA's
    /// fixed points").
    pub source: DirectionSource,
}

/// Where [`SkinDirections`]' in-plane directions come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DirectionSource {
    /// FastICA's fixed point nearest the references, `misfit_deg` from them (the sum
    /// of the two directions' angles to their references in the plane ⊥ (1,1,1)).
    Ica { misfit_deg: f32 },
    /// Every fixed point was more than [`MAX_MISFIT_DEG`] from the references (the
    /// nearest `ica_misfit_deg`): the reference directions are used.
    Reference { ica_misfit_deg: f32 },
}

/// Largest [`DirectionSource::Ica`] misfit accepted (degrees, summed over the two
/// directions: 30° each on average).
pub const MAX_MISFIT_DEG: f64 = 60.0;

/// How the pigment directions' (1,1,1) parts were restored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lift {
    /// Regression of the shading high-pass on the pigment high-passes.
    Regression,
    /// The reference directions' elevation above the plane ⊥ (1,1,1).
    Reference,
}

/// Reference melanin OD direction `(λ_R/λ)^3.46` at 610/540/465 nm (Jacques 1998).
const MELANIN_REF: [f64; 3] = [1.0, 1.5245, 2.5577];
/// Reference hemoglobin OD direction (module docs; Prahl's oxy-hemoglobin spectrum).
const HEMOGLOBIN_REF: [f64; 3] = [0.20, 0.78, 0.59];

/// Pigment planes of an image and their high-frequency parts.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinComponents {
    /// Melanin density per pixel (along `directions.melanin`).
    pub melanin: Plane,
    /// Hemoglobin density per pixel.
    pub hemoglobin: Plane,
    /// Shading coordinate along (1,1,1)/√3, of the image over its skin's median.
    pub shading: Plane,
    /// Melanin minus its low-pass, inside the skin mask (0 outside).
    pub melanin_detail: Plane,
    /// Hemoglobin minus its low-pass, inside the skin mask.
    pub hemoglobin_detail: Plane,
    /// Shading-axis high-pass attributed to pigment features (module docs, step 6).
    pub shading_detail: Plane,
    /// Per-pixel weight in [0, 1] of that attribution (0 where no pigment feature).
    pub feature_gate: Plane,
    pub directions: SkinDirections,
}

impl SkinComponents {
    /// These components with their features weighted per pixel by `weight` (in [0, 1]):
    /// the melanin and hemoglobin details and the shading attribution are scaled, the
    /// densities and directions kept. With the located spots of
    /// [`crate::prepare::feature_holes`] as weight, removing or re-applying features acts
    /// on moles, freckles and blemishes only (paper §3.1, "inherent skin features"), not
    /// on the skin's whole pigment texture.
    ///
    /// # Panics
    /// When `weight` has another size than the components.
    pub fn features_within(&self, weight: &Plane) -> SkinComponents {
        let scaled = |p: &Plane| {
            assert_eq!((p.width(), p.height()), (weight.width(), weight.height()), "weight size");
            let data = p.data().iter().zip(weight.data()).map(|(v, w)| v * w.clamp(0.0, 1.0)).collect();
            Plane::from_vec(p.width(), p.height(), data).expect("size")
        };
        SkinComponents {
            melanin_detail: scaled(&self.melanin_detail),
            hemoglobin_detail: scaled(&self.hemoglobin_detail),
            feature_gate: scaled(&self.feature_gate),
            ..self.clone()
        }
    }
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

/// Projection onto the plane ⊥ (1,1,1) (Tsumura 2003, shading removal).
fn proj_plane(v: DVec3) -> DVec3 {
    v - S * v.dot(S)
}

/// Orthonormal basis of the plane ⊥ (1,1,1).
fn plane_basis() -> (DVec3, DVec3) {
    (DVec3::new(1.0, -1.0, 0.0) / 2f64.sqrt(), DVec3::new(1.0, 1.0, -2.0) / 6f64.sqrt())
}

/// Skin components with default options (module docs). `skin_mask > 0.5` selects
/// the ICA samples; `scale_px` is the σ of the feature low-pass in pixels. On the
/// synthetic cases 0.08 × the inter-ocular distance removed moles of radius
/// ≈ 0.06·iod and kept the nose's shading; 0.15·iod also flattened the nose.
pub fn skin_components(img: &Image, skin_mask: &Plane, scale_px: f32) -> Result<SkinComponents> {
    skin_components_with(img, skin_mask, scale_px, &SkinOptions::default())
}

/// `od = −ln(max(v / reference, floor))` per channel (Tsumura 2003, §3; relative to
/// `reference` so that exposure is exact, module docs).
fn density_over(p: [f32; 3], reference: f64, floor: f64) -> DVec3 {
    let d = |v: f32| -((v as f64 / reference).max(floor)).ln();
    DVec3::new(d(p[0]), d(p[1]), d(p[2]))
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
    // Densities are taken of the image over its skin's median (module docs, "Exposure"):
    // a median is one of the values, so scaling by a power of two k scales it by k
    // exactly, and `v / median` has the same bits; any k only moves the shading
    // coordinate by a constant the detail high-passes cancel.
    let median = {
        // Of the positive pixels: black ones (clipped shadows) have no density.
        let mut v: Vec<f32> =
            skin.iter().map(|&i| img.pixels()[i].iter().sum::<f32>() / 3.0).filter(|v| *v > 0.0).collect();
        if v.is_empty() {
            return Err(Error::parameter("skin pixels are not positive"));
        }
        let k = v.len() / 2;
        *v.select_nth_unstable_by(k, f32::total_cmp).1
    };
    if median.is_nan() || median <= 0.0 {
        return Err(Error::parameter("skin pixels are not positive"));
    }
    let reference = median as f64;
    // Relative floor: 1e-3 of the median skin value.
    let floor = 1e-3;
    let density = |p: [f32; 3]| density_over(p, reference, floor);
    let samples: Vec<usize> = {
        let ok: Vec<usize> = skin
            .iter()
            .copied()
            .filter(|&i| img.pixels()[i].iter().all(|v| *v as f64 / reference > floor))
            .collect();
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
            let od = density(img.pixels()[i]);
            [od.dot(u1), od.dot(u2)]
        })
        .collect();
    let (rm, rh) =
        (DVec3::from_array(MELANIN_REF).normalize(), DVec3::from_array(HEMOGLOBIN_REF).normalize());
    let (rmp, rhp) = (proj_plane(rm).normalize(), proj_plane(rh).normalize());
    let in_plane = |v: DVec3| [v.dot(u1), v.dot(u2)];
    let refs = [in_plane(rmp), in_plane(rhp)];
    let ica = fastica_plane(&ys, refs, opts)?;
    let iterations = ica.iterations;
    let to3 = |a: [f64; 2]| (u1 * a[0] + u2 * a[1]).normalize();
    // A pair this far from every pigment direction is not melanin and hemoglobin
    // (module docs, "Choosing among ICA's fixed points"): the references stand in.
    let (mut am, mut ah, source) = if ica.misfit_deg <= MAX_MISFIT_DEG {
        // Order: the assignment that measured the misfit (module docs).
        let (m, h) = match ica.assignment {
            Assignment::Straight => (ica.first, ica.second),
            Assignment::Swapped => (ica.second, ica.first),
        };
        (to3(m), to3(h), DirectionSource::Ica { misfit_deg: ica.misfit_deg as f32 })
    } else {
        (rmp, rhp, DirectionSource::Reference { ica_misfit_deg: ica.misfit_deg as f32 })
    };
    // Sign: the same way as the reference.
    if am.dot(rmp) < 0.0 {
        am = -am;
    }
    if ah.dot(rhp) < 0.0 {
        ah = -ah;
    }
    let (pm, ph) = (am, ah);
    // Step 4 on the plane directions, then step 3 (restore the (1,1,1) parts).
    let decompose = |m: DMat3| -> (Plane, Plane, Plane) {
        let inv = m.inverse();
        let (mut a, mut b, mut s) = (Plane::zeros(w, h), Plane::zeros(w, h), Plane::zeros(w, h));
        // Per pixel, independent: in parallel.
        a.data_mut()
            .par_iter_mut()
            .zip(b.data_mut().par_iter_mut())
            .zip(s.data_mut().par_iter_mut())
            .zip(img.pixels().par_iter())
            .for_each(|(((a, b), s), p)| {
                let v = if finite(p) { inv * density(*p) } else { DVec3::ZERO };
                (*a, *b, *s) = (v.x as f32, v.y as f32, v.z as f32);
            });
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
    // blur(w) of the normalised convolutions, made once for the six high-passes.
    let den = gaussian_plane(&mask_w, scale_px);
    let highpass = |p: &Plane| -> Plane {
        let lo = masked_gaussian_plane_over(p, &mask_w, &den, scale_px);
        Plane::from_vec(
            w,
            h,
            p.data()
                .par_iter()
                .zip(lo.data().par_iter())
                .zip(mask_w.data().par_iter())
                .map(|((v, l), m)| (v - l) * m)
                .collect(),
        )
        .expect("size")
    };
    let (m0, h0, s0) = decompose(DMat3::from_cols(pm, ph, S));
    let (mh, hh, sh) = (highpass(&m0), highpass(&h0), highpass(&s0));
    // Step 3: p_hf ≈ t_m m_hf + t_h h_hf over the skin samples, weighted by each
    // sample's squared pigment high-pass (module docs: strong, sparse pigment events
    // dominate, which limits the attenuation that noise in m_hf, h_hf causes).
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    for &i in &samples {
        let (m, hb, s) = (mh.data()[i] as f64, hh.data()[i] as f64, sh.data()[i] as f64);
        let wgt = m * m + hb * hb;
        a11 += wgt * m * m;
        a12 += wgt * m * hb;
        a22 += wgt * hb * hb;
        b1 += wgt * m * s;
        b2 += wgt * hb * s;
    }
    let det = a11 * a22 - a12 * a12;
    let (tm, th) = if det > 1e-12 * (a11 * a22).max(1e-300) {
        ((b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det)
    } else {
        (0.0, 0.0)
    };
    // Full directions σ = σ_plane + t·(1,1,1)/√3, unit length.
    let (mut fm, mut fh) = ((pm + S * tm).normalize(), (ph + S * th).normalize());
    let physical = |v: DVec3| v.is_finite() && v.min_element() >= -0.02;
    let lift = if det > 1e-12 * (a11 * a22).max(1e-300) && physical(fm) && physical(fh) {
        Lift::Regression
    } else {
        // The reference's elevation: σ = σ_plane + S·(r·S)/|r_plane| (unit σ_plane).
        let elevate = |p: DVec3, r: DVec3| (p + S * (r.dot(S) / proj_plane(r).length())).normalize();
        fm = elevate(pm, rm);
        fh = elevate(ph, rh);
        Lift::Reference
    };
    let (melanin, hemoglobin, shading) = decompose(DMat3::from_cols(fm, fh, S));
    let melanin_detail = highpass(&melanin);
    let hemoglobin_detail = highpass(&hemoglobin);
    // Step 6: the gate g = smoothstep(2, 4; ‖(m_hf, h_hf)‖ / σ̂), σ̂ = 1.4826·MAD of
    // that norm's components over the skin (Hampel 1974): 1 on features well above
    // the pigment texture, 0 on plain skin, so wrinkles and pores keep their shading.
    let sigma_hat = {
        let mut v: Vec<f32> = samples
            .iter()
            .flat_map(|&i| [melanin_detail.data()[i].abs(), hemoglobin_detail.data()[i].abs()])
            .collect();
        let k = v.len() / 2;
        let (_, m, _) = v.select_nth_unstable_by(k, f32::total_cmp);
        (1.4826 * *m).max(MIN_DETAIL_OD)
    };
    let feature_gate = Plane::from_vec(
        w,
        h,
        melanin_detail
            .data()
            .iter()
            .zip(hemoglobin_detail.data())
            .map(|(m, hb)| {
                let z = (m * m + hb * hb).sqrt() / sigma_hat;
                let t = ((z - 2.0) / 2.0).clamp(0.0, 1.0);
                t * t * (3.0 - 2.0 * t)
            })
            .collect(),
    )
    .expect("size");
    let shading_detail = highpass(&shading);
    let f32v = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
    Ok(SkinComponents {
        melanin,
        hemoglobin,
        shading,
        melanin_detail,
        hemoglobin_detail,
        shading_detail,
        feature_gate,
        directions: SkinDirections {
            melanin: f32v(fm),
            hemoglobin: f32v(fh),
            melanin_plane: f32v(pm),
            hemoglobin_plane: f32v(ph),
            iterations,
            lift,
            source,
        },
    })
}

/// FastICA on 2-D data: PCA whitening, then the one-unit fixed point
/// `w⁺ = E[z g(wᵀz)] − E[g'(wᵀz)] w`, `g = tanh` (Hyvärinen 1999, eq. 20, logcosh
/// contrast) from several starts; in 2-D the deflated second unit is the
/// perpendicular of the first. Of the fixed points found, the one whose pair lies
/// nearest `refs` (plane coordinates) is returned.
fn fastica_plane(ys: &[[f64; 2]], refs: [[f64; 2]; 2], opts: &SkinOptions) -> Result<PlaneIca> {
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
    // A chromatic spread at rounding level has no pigment directions to find, and
    // rounding (e.g. of an exposure change) would move them anywhere (module docs,
    // "Exposure"): below MIN_DETAIL_OD in the weaker direction, ICA is undefined.
    if l2.sqrt() < MIN_DETAIL_OD as f64 {
        return Err(Error::parameter(format!(
            "skin colour varies only with shading (chromatic spread {:.1e} optical density, below {:.0e}): \
             ICA is undefined",
            l2.sqrt(),
            MIN_DETAIL_OD
        )));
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
    // Mixing A = E Λ^{1/2} Wᵀ: column i = E Λ^{1/2} w_i (directions in plane coordinates).
    let col =
        |wi: [f64; 2]| [e1[0] * s1 * wi[0] + e2[0] * s2 * wi[1], e1[1] * s1 * wi[0] + e2[1] * s2 * wi[1]];
    let perp = |w: [f64; 2]| [-w[1], w[0]];
    // The fixed points reached from starts spread over the half circle, found on a
    // stride of the samples and told apart by angle; each is refined on all samples,
    // and the pair nearest the references is the answer (module docs, "Choosing among
    // ICA's fixed points").
    let stride = zs.len().div_ceil(SEARCH_SAMPLES).max(1);
    let sub: Vec<[f64; 2]> = zs.iter().step_by(stride).copied().collect();
    let search = SkinOptions { tolerance: SEARCH_TOLERANCE, ..opts.clone() };
    let mut found: Vec<[f64; 2]> = Vec::new();
    for k in 0..STARTS {
        let theta = ((k as f64 + 0.5) * 180.0 / STARTS as f64).to_radians();
        let (w, _) = fixed_point(&sub, [theta.cos(), theta.sin()], &search);
        if !found.iter().any(|f| line_angle(*f, w) < SAME_FIXED_POINT_DEG) {
            found.push(w);
        }
    }
    let best = found
        .into_iter()
        .map(|w| {
            let (w, it) = fixed_point(&zs, w, opts);
            let (assigned, misfit) = assignment(col(w), col(perp(w)), refs);
            (w, it, assigned, misfit)
        })
        .min_by(|a, b| a.3.total_cmp(&b.3))
        .expect("STARTS > 0");
    let (wv, iterations, assigned, misfit) = best;
    Ok(PlaneIca {
        first: col(wv),
        second: col(perp(wv)),
        assignment: assigned,
        iterations,
        misfit_deg: misfit,
    })
}

/// What [`fastica_plane`] found: the two mixing directions (plane coordinates), which
/// reference each goes with and the pair's misfit to them ([`assignment`]), and the
/// refinement's iterations.
struct PlaneIca {
    first: [f64; 2],
    second: [f64; 2],
    assignment: Assignment,
    iterations: usize,
    misfit_deg: f64,
}

/// Starts of [`fastica_plane`]'s search over the half circle (every 15°).
const STARTS: usize = 12;

/// Samples of [`fastica_plane`]'s search (a stride over the whitened data).
const SEARCH_SAMPLES: usize = 8192;

/// Convergence of the search's fixed points (they are refined on all samples after).
const SEARCH_TOLERANCE: f64 = 1e-7;

/// Search results closer than this (degrees, in the whitened plane) are one fixed point.
const SAME_FIXED_POINT_DEG: f64 = 2.0;

/// The one-unit FastICA fixed point `w⁺ = E[z g(wᵀz)] − E[g'(wᵀz)] w`, `g = tanh`
/// (Hyvärinen 1999, eq. 20, logcosh contrast) on whitened 2-D samples from `start`:
/// the unit vector and the iterations it took.
fn fixed_point(zs: &[[f64; 2]], start: [f64; 2], opts: &SkinOptions) -> ([f64; 2], usize) {
    let n = zs.len() as f64;
    let mut wv = start;
    for it in 0..opts.max_iterations {
        let (mut a, mut b, mut gp) = (0.0, 0.0, 0.0);
        for z in zs {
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
            return (wv, it);
        }
        let nw = [nw[0] / l, nw[1] / l];
        let conv = 1.0 - (nw[0] * wv[0] + nw[1] * wv[1]).abs();
        wv = nw;
        if conv < opts.tolerance {
            return (wv, it + 1);
        }
    }
    (wv, opts.max_iterations)
}

/// Angle (degrees, 0–90) between two lines of the plane: sign-free.
fn line_angle(a: [f64; 2], b: [f64; 2]) -> f64 {
    let l = (a[0] * a[0] + a[1] * a[1]).sqrt() * (b[0] * b[0] + b[1] * b[1]).sqrt();
    if l.is_nan() || l <= 0.0 {
        return 90.0;
    }
    ((a[0] * b[0] + a[1] * b[1]).abs() / l).min(1.0).acos().to_degrees()
}

/// Which reference each of a pair of directions goes with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Assignment {
    /// The first direction is melanin's (`refs[0]`), the second hemoglobin's.
    Straight,
    /// The first is hemoglobin's, the second melanin's.
    Swapped,
}

/// The assignment of a pair of directions to the two references with the smaller sum
/// of line angles (ICA fixes neither order nor sign), and that sum in degrees.
fn assignment(c1: [f64; 2], c2: [f64; 2], refs: [[f64; 2]; 2]) -> (Assignment, f64) {
    let straight = line_angle(c1, refs[0]) + line_angle(c2, refs[1]);
    let swapped = line_angle(c1, refs[1]) + line_angle(c2, refs[0]);
    if swapped < straight {
        (Assignment::Swapped, swapped)
    } else {
        (Assignment::Straight, straight)
    }
}

/// The density change `Δod = md·σ_m + hd·σ_h` of the features at pixel `i`.
/// `Δod = m_hf·σ_m + h_hf·σ_h + g·p_hf·(1,1,1)/√3` (module docs, steps 5–6).
fn feature_density(c: &SkinComponents, i: usize) -> [f32; 3] {
    let (m, hb) = (c.melanin_detail.data()[i], c.hemoglobin_detail.data()[i]);
    let p = c.feature_gate.data()[i] * c.shading_detail.data()[i] * FRAC_1_SQRT_3 as f32;
    let (dm, dh) = (c.directions.melanin, c.directions.hemoglobin);
    [m * dm[0] + hb * dh[0] + p, m * dm[1] + hb * dh[1] + p, m * dm[2] + hb * dh[2] + p]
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
pub(crate) mod tests {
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
        // Labels follow the references: blue density above red for both.
        assert!(d.melanin[2] > d.melanin[0] && d.hemoglobin[2] > d.hemoglobin[0]);
        assert_eq!(d.lift, Lift::Regression);
        // The peer's pigments are Tsumura-like: ICA's own pair is used.
        assert!(
            matches!(d.source, DirectionSource::Ica { misfit_deg } if misfit_deg < 20.0),
            "{:?}",
            d.source
        );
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
    fn unphysical_regression_falls_back_to_the_reference_elevation() {
        // Shading that darkens opposite to melanin, pixel by pixel, breaks the
        // independence behind step 3: the regression would lift melanin below zero.
        let n = 96;
        let mel = unit([0.45, 0.58, 0.68]);
        let hem = unit([0.20, 0.78, 0.59]);
        let ch = gaussian_plane(&Plane::from_fn(n, n, |x, y| (-0.2 * uniform(x, y, 3).ln()) as f32), 2.0);
        let img = Image::from_fn(n, n, ColourSpace::LinRec709, |x, y| {
            let m = -0.15 * (uniform(x, y, 1).ln() + uniform(x, y, 2).ln());
            let od = mel * m + hem * ch.get(x, y) as f64 - DVec3::splat(1.2 * m) + DVec3::splat(1.0);
            [(-od.x).exp() as f32, (-od.y).exp() as f32, (-od.z).exp() as f32]
        });
        let c = skin_components(&img, &Plane::filled(n, n, 1.0), 8.0).unwrap();
        assert_eq!(c.directions.lift, Lift::Reference);
        assert!(c.directions.melanin.iter().chain(&c.directions.hemoglobin).all(|v| *v > 0.0));
        // In the plane, ICA still finds the pigments.
        let v = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        assert!(angle_deg(v(c.directions.melanin_plane), proj(mel)) < 3.0);
    }

    /// The order of ICA's pair follows the same rule that measures its misfit: the
    /// assignment of smaller summed line angle, whatever the pair's signs.
    #[test]
    fn a_pair_is_ordered_by_the_assignment_that_measures_its_misfit() {
        let dir = |deg: f64| {
            let (s, c) = deg.to_radians().sin_cos();
            [c, s]
        };
        let refs = [dir(0.0), dir(60.0)];
        for (first, second, want, sum) in [
            (dir(10.0), dir(55.0), Assignment::Straight, 15.0),
            (dir(55.0), dir(10.0), Assignment::Swapped, 15.0),
            // Signs are free: 190° is the line of 10°, −125° the line of 55°.
            (dir(-125.0), dir(190.0), Assignment::Swapped, 15.0),
            // Both nearer melanin: the assignment with the smaller sum wins (20° + 50° < 80° + 10°).
            (dir(-20.0), dir(10.0), Assignment::Straight, 70.0),
        ] {
            let (got, misfit) = assignment(first, second, refs);
            assert_eq!(got, want, "{first:?} {second:?}");
            assert!((misfit - sum).abs() < 1e-9, "{misfit} vs {sum}");
        }
    }

    /// Three sparse sources along 0°, 60° and 120° of the plane (more sources than
    /// dimensions): FastICA has three fixed points, and which one a single start
    /// reaches depends on where it starts. The references choose: for every reference
    /// pair the answer is the fixed point nearest it, and turning the references
    /// visits all three.
    #[test]
    fn picks_the_fixed_point_nearest_the_references() {
        let laplace = |u: f64| if u < 0.5 { (2.0 * u).ln() } else { -(2.0 * (1.0 - u)).ln() };
        let sparse =
            |i: usize, s: u32| if uniform(i, 1, s + 10) < 0.05 { laplace(uniform(i, 0, s)) } else { 0.0 };
        let dir = |deg: f64| {
            let (s, c) = deg.to_radians().sin_cos();
            [c, s]
        };
        let d = [dir(0.0), dir(60.0), dir(120.0)];
        let ys: Vec<[f64; 2]> = (0..20_000)
            .map(|i| {
                let a = [sparse(i, 1), sparse(i, 2), 0.8 * sparse(i, 3)];
                [0, 1].map(|k| a[0] * d[0][k] + a[1] * d[1][k] + a[2] * d[2][k])
            })
            .collect();
        let opts = SkinOptions::default();
        let answers: Vec<(PlaneIca, [[f64; 2]; 2])> = (0..36)
            .map(|k| {
                let refs = [dir(5.0 * k as f64), dir(5.0 * k as f64 + 70.0)];
                (fastica_plane(&ys, refs, &opts).unwrap(), refs)
            })
            .collect();
        let mut distinct: Vec<[f64; 2]> = Vec::new();
        for (a, _) in &answers {
            if !distinct.iter().any(|f| line_angle(*f, a.first) < 0.5) {
                distinct.push(a.first);
            }
        }
        assert_eq!(distinct.len(), 3, "fixed points reached: {distinct:?}");
        for (a, refs) in &answers {
            assert_eq!((a.assignment, a.misfit_deg), assignment(a.first, a.second, *refs));
            for (b, _) in &answers {
                let other = assignment(b.first, b.second, *refs).1;
                assert!(
                    a.misfit_deg <= other + 1e-6,
                    "refs {refs:?}: chose misfit {} over {other}",
                    a.misfit_deg
                );
            }
        }
    }

    /// An n×n skin texture whose two independent density directions are nothing like
    /// melanin and hemoglobin: in the plane ⊥ (1,1,1), with the references' lines at φ
    /// and φ ± 60°, lines at φ ± 120° and φ ± 150° (90° summed from the references
    /// under either assignment). Returns the image and the two directions.
    pub(crate) fn unlike_pigments(n: usize) -> (Image, DVec3, DVec3) {
        let (u1, u2) = plane_basis();
        let angle = |v: DVec3| v.dot(u2).atan2(v.dot(u1));
        let (phi, psi) = (angle(unit(MELANIN_REF)), angle(unit(HEMOGLOBIN_REF)));
        let side = (psi - phi).sin().signum();
        let at = |deg: f64| {
            let t = phi + side * deg.to_radians();
            (u1 * t.cos() + u2 * t.sin() + S * 0.8).normalize()
        };
        let (p, q) = (at(120.0), at(150.0));
        let cq = gaussian_plane(&Plane::from_fn(n, n, |x, y| (-0.2 * uniform(x, y, 3).ln()) as f32), 2.0);
        let img = Image::from_fn(n, n, ColourSpace::LinRec709, |x, y| {
            let m = -0.15 * (uniform(x, y, 1).ln() + uniform(x, y, 2).ln());
            let od = p * m + q * cq.get(x, y) as f64 + DVec3::new(0.1, 0.3, 0.4);
            [(-od.x).exp() as f32, (-od.y).exp() as f32, (-od.z).exp() as f32]
        });
        (img, p, q)
    }

    /// Skin whose two independent directions are nothing like melanin and
    /// hemoglobin ([`unlike_pigments`]): ICA's pair is as far, and the reference
    /// directions stand in, with the misfit reported.
    #[test]
    fn directions_unlike_pigments_fall_back_to_the_references() {
        let n = 96;
        let (img, p, q) = unlike_pigments(n);
        let c = skin_components(&img, &Plane::filled(n, n, 1.0), 8.0).unwrap();
        let DirectionSource::Reference { ica_misfit_deg } = c.directions.source else {
            panic!("expected the reference fallback, got {:?}", c.directions.source)
        };
        // ICA's own pair lies near the planted one (8° apart here: the second source
        // is a blurred exponential, weakly non-Gaussian), far from the references.
        let (rm, rh) = (proj(unit(MELANIN_REF)).normalize(), proj(unit(HEMOGLOBIN_REF)).normalize());
        let planted = (angle_deg(proj(p), rm) + angle_deg(proj(q), rh))
            .min(angle_deg(proj(p), rh) + angle_deg(proj(q), rm));
        assert!(
            (ica_misfit_deg as f64 - planted).abs() < 15.0,
            "misfit {ica_misfit_deg} vs planted {planted}"
        );
        assert!(planted > MAX_MISFIT_DEG + 20.0, "planted misfit {planted}");
        let v = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        assert!(angle_deg(v(c.directions.melanin_plane), rm) < 1e-3);
        assert!(angle_deg(v(c.directions.hemoglobin_plane), rh) < 1e-3);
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
