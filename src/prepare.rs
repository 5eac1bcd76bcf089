//! Pre-processing of the three faces before mapping (paper §3.1; DESIGN.md
//! "Pre-processing"): exposure/white-balance matching of A* to A, brows and lashes
//! matted out (Bayesian matting) and the holes repaired with real texture, inherent
//! skin features removed (ICA in optical density), and highlights split off (specular
//! masking, the paper's own stated weakness). Each stage runs in the image's own
//! frame, before the warp; B's own hair, features and highlights are kept and put
//! back by [`finish_target`].
//!
//! Order for every face: hair (on the original pixels, where matting sees the real
//! edges) → hole repair → specular split (on the repaired image) → features (on the
//! diffuse part, where the Lambertian density model holds).

use crate::error::{Error, Result};
use crate::exposure::{apply_gain, gain_estimate};
use crate::image::{Image, Plane};
use crate::inpaint::inpaint;
use crate::landmarks::Landmarks;
use crate::masks::{region_masks, RegionMasks};
use crate::matting::{auto_trimap, bayesian_matte, HairRegion, Matte, MattingOptions};
use crate::mesh::FaceMesh;
use crate::skin::{apply_features, remove_features, skin_components, SkinComponents};
use crate::specular::{specular_mask, SpecularSplit};
use crate::warp::Warp;
use std::path::Path;

/// Feature low-pass σ in inter-ocular distances (measured in `skin.rs`: removes moles
/// of radius ≈ 0.06·IOD and keeps the nose's shading).
pub const FEATURE_SCALE_IOD: f32 = 0.08;
/// α above which a pixel counts as hair to repair.
const HAIR_HOLE_ALPHA: f32 = 0.05;
/// Seed of the hole repair (fixed: outputs are a pure function of the inputs).
const INPAINT_SEED: u64 = 0x636f_736d_6574_6963;

/// What the pre-processing does.
#[derive(Clone, Debug, PartialEq)]
pub struct PrepParams {
    /// Specular masking with this sensitivity (1 = default thresholds); `None`: off.
    pub specular: Option<f32>,
    /// Brows and lashes matted out of A, A*, B and B's composited back.
    pub hair: bool,
    /// Inherent skin features removed from A and A* before mapping.
    pub remove_features: bool,
    /// Strength with which B's own features are re-applied (1 keeps all of B's).
    pub keep_features: f32,
    /// A* brought to A's exposure and white balance before mapping.
    pub match_exposure: bool,
}

impl Default for PrepParams {
    fn default() -> Self {
        PrepParams {
            specular: Some(0.5),
            hair: false,
            remove_features: false,
            keep_features: 1.0,
            match_exposure: true,
        }
    }
}

impl PrepParams {
    /// Everything off: the paper's pipeline without pre-processing.
    pub fn off() -> Self {
        PrepParams {
            specular: None,
            hair: false,
            remove_features: false,
            keep_features: 1.0,
            match_exposure: false,
        }
    }

    pub fn validate(&self) -> Result<()> {
        if let Some(s) = self.specular {
            if !(s.is_finite() && s > 0.0 && s <= 10.0) {
                return Err(Error::parameter(format!("specular sensitivity {s} must be in (0, 10]")));
            }
        }
        if !(self.keep_features.is_finite() && (0.0..=2.0).contains(&self.keep_features)) {
            return Err(Error::parameter(format!("keep-features {} must be in [0, 2]", self.keep_features)));
        }
        Ok(())
    }
}

/// User-supplied trimaps (0 background, 1 hair, 0.5 unknown) in each image's frame.
#[derive(Clone, Debug, Default)]
pub struct Trimaps {
    pub before: Option<Plane>,
    pub after: Option<Plane>,
    pub target: Option<Plane>,
}

/// A face after pre-processing, with what was taken out.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The image the mapping uses: de-haired, diffuse, de-featured.
    pub image: Image,
    /// Region masks in this image's frame (when a stage needed them).
    pub masks: Option<RegionMasks>,
    /// Brows and lashes (α and hair colour F), when matted.
    pub hair: Option<Matte>,
    /// Diffuse/specular split, when specular masking ran.
    pub specular: Option<SpecularSplit>,
    /// Melanin/hemoglobin components, when features were analysed.
    pub features: Option<SkinComponents>,
}

fn masks_of(img: &Image, lm: &Landmarks, label: &str) -> Result<RegionMasks> {
    let mesh = FaceMesh::new(lm, Path::new(label))?;
    let (w, h) = img.dimensions();
    let coverage = Warp::new(&mesh.points, &mesh.points, w, h).coverage();
    Ok(region_masks(&mesh.points, &coverage, lm.iod()))
}

fn check_trimap(t: &Plane, img: &Image, label: &str) -> Result<()> {
    if (t.width(), t.height()) != img.dimensions() {
        return Err(Error::pixels(
            label,
            format!(
                "trimap is {}x{} but its image is {}x{}: a trimap must match its image",
                t.width(),
                t.height(),
                img.width(),
                img.height()
            ),
        ));
    }
    Ok(())
}

/// Matting and hole repair (paper §3.1 "Eyes", "Hole Repair").
fn dehair(
    img: &Image,
    lm: &Landmarks,
    masks: &RegionMasks,
    trimap: Option<&Plane>,
    label: &str,
) -> Result<(Image, Matte)> {
    let (w, h) = img.dimensions();
    let auto;
    let trimap = match trimap {
        Some(t) => {
            check_trimap(t, img, label)?;
            t
        }
        None => {
            auto = auto_trimap(lm, w, h, HairRegion::Both);
            &auto
        }
    };
    let matte = bayesian_matte(img, trimap, &MattingOptions::default())
        .map_err(|e| Error::pixels(label, format!("brow/lash matting failed: {e}")))?;
    let hole = Plane::from_vec(
        w,
        h,
        matte.alpha.data().iter().map(|a| if *a > HAIR_HOLE_ALPHA { 1.0 } else { 0.0 }).collect(),
    )
    .expect("size");
    // Patches come from the face's skin around the holes.
    let source = Plane::from_vec(
        w,
        h,
        masks
            .face
            .data()
            .iter()
            .zip(hole.data())
            .map(|(f, hl)| if *f > 0.5 && *hl < 0.5 { 1.0 } else { 0.0 })
            .collect(),
    )
    .expect("size");
    Ok((inpaint(img, &hole, Some(&source), INPAINT_SEED), matte))
}

/// Pre-processes one face. `label` names it in errors.
pub fn prepare(
    img: &Image,
    lm: &Landmarks,
    params: &PrepParams,
    trimap: Option<&Plane>,
    remove: bool,
    label: &str,
) -> Result<Prepared> {
    prepare_with_masks(img, lm, params, trimap, remove, label, None)
}

/// [`prepare`] reusing region masks the caller already has for this image.
pub fn prepare_with_masks(
    img: &Image,
    lm: &Landmarks,
    params: &PrepParams,
    trimap: Option<&Plane>,
    remove: bool,
    label: &str,
    masks: Option<RegionMasks>,
) -> Result<Prepared> {
    let analyse = remove || params.keep_features != 1.0;
    if !(params.hair || params.specular.is_some() || analyse) {
        return Ok(Prepared { image: img.clone(), masks, hair: None, specular: None, features: None });
    }
    let masks = match masks {
        Some(m) => m,
        None => masks_of(img, lm, label)?,
    };
    let (mut image, hair) = if params.hair {
        let (i, m) = dehair(img, lm, &masks, trimap, label)?;
        (i, Some(m))
    } else {
        (img.clone(), None)
    };
    // Highlights on skin and lids; lips keep their gloss as part of the look.
    let specular = params.specular.map(|s| {
        let region = Plane::from_vec(
            img.width(),
            img.height(),
            masks.face.data().iter().zip(masks.lips.data()).map(|(f, l)| f * (1.0 - l)).collect(),
        )
        .expect("size");
        specular_mask(&image, &region, s)
    });
    if let Some(sp) = &specular {
        image = sp.diffuse.clone();
    }
    let features = if analyse {
        let comps = skin_components(&image, &masks.skin, FEATURE_SCALE_IOD * lm.iod())
            .map_err(|e| Error::pixels(label, format!("skin feature analysis failed: {e}")))?;
        image = remove_features(&image, &comps, 1.0);
        Some(comps)
    } else {
        None
    };
    Ok(Prepared { image, masks: Some(masks), hair, specular, features })
}

/// The example pair after pre-processing, and the exposure gain that was removed.
pub struct PreparedPair {
    pub before: Prepared,
    pub after: Prepared,
    /// `a* ≈ gain · a` on what make-up does not touch, before matching (1 when off).
    pub gain: [f32; 3],
}

/// Pre-processes A and A* (features removed so they never transfer).
pub fn prepare_pair(
    a: &Image,
    la: &Landmarks,
    a_star: &Image,
    las: &Landmarks,
    params: &PrepParams,
    trimaps: &Trimaps,
) -> Result<PreparedPair> {
    let mut gain = [1.0; 3];
    let mut a_star_m = a_star.clone();
    let masks_a = masks_of(a, la, "before landmarks (A)")?;
    // A* is usually the same photo geometry as A: its masks are A's when its landmarks are.
    let masks_as = if la == las { Some(masks_a.clone()) } else { None };
    if params.match_exposure && a.dimensions() == a_star.dimensions() {
        // Untouched by make-up: everything outside A's face mesh (DESIGN.md, issue 3.4).
        let masks = &masks_a;
        let untouched = Plane::from_vec(
            a.width(),
            a.height(),
            masks.face.data().iter().map(|f| (*f <= 0.0) as u8 as f32).collect(),
        )
        .expect("size");
        if let Ok(est) = gain_estimate(a, a_star, &untouched) {
            gain = est.gain;
            a_star_m = apply_gain(a_star, gain.map(|g| 1.0 / g));
        }
    }
    let before = prepare_with_masks(
        a,
        la,
        params,
        trimaps.before.as_ref(),
        params.remove_features,
        "before image (A)",
        Some(masks_a),
    )?;
    let after = prepare_with_masks(
        &a_star_m,
        las,
        params,
        trimaps.after.as_ref(),
        params.remove_features,
        "after image (A*)",
        masks_as,
    )?;
    Ok(PreparedPair { before, after, gain })
}

/// Pre-processes B: hair and highlights are taken out to be put back. B's features
/// stay in place at `keep_features` = 1 (keeping all of B's is then exact, also under
/// cover); otherwise they are taken out and re-applied with that strength.
pub fn prepare_target(
    b: &Image,
    lb: &Landmarks,
    params: &PrepParams,
    trimap: Option<&Plane>,
    masks: Option<RegionMasks>,
) -> Result<Prepared> {
    prepare_with_masks(b, lb, params, trimap, false, "target image (B)", masks)
}

/// Puts B's own features (with `keep_features`), highlights and hair back onto the
/// transferred image (paper §3.4: `α F + (1 − α) b*`).
pub fn finish_target(result: &Image, target: &Prepared, params: &PrepParams) -> Image {
    let mut out = match &target.features {
        Some(c) => apply_features(result, c, params.keep_features),
        None => result.clone(),
    };
    if let Some(sp) = &target.specular {
        for (p, s) in out.pixels_mut().iter_mut().zip(sp.specular.pixels()) {
            for k in 0..3 {
                p[k] += s[k];
            }
        }
    }
    if let Some(m) = &target.hair {
        for (i, p) in out.pixels_mut().iter_mut().enumerate() {
            let a = m.alpha.data()[i];
            if a > 0.0 {
                let f = m.foreground.pixels()[i];
                // Paper §3.4: B's brows and lashes composited back, α F + (1 − α) b*.
                *p = std::array::from_fn(|k| a * f[k] + (1.0 - a) * p[k]);
            }
        }
    }
    out
}
