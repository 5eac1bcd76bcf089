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
use crate::feature_layer::FeatureLayer;
use crate::image::{Image, Plane};
use crate::inpaint::inpaint;
use crate::landmarks::Landmarks;
use crate::masks::{region_masks, RegionMasks};
use crate::matting::{auto_trimap, HairRegion, Matte, MattingMethod};
use crate::mesh::FaceMesh;
use crate::skin::{skin_components, SkinComponents};
use crate::specular::{specular_mask, SpecularSplit};
use crate::warp::Warp;
use std::borrow::Cow;
use std::path::Path;

/// Feature low-pass σ in inter-ocular distances (measured in `skin.rs`: removes moles
/// of radius ≈ 0.06·IOD and keeps the nose's shading).
pub const FEATURE_SCALE_IOD: f32 = 0.08;
/// Spot radius (in inter-ocular distances) the feature locator is tuned to
/// ([`feature_holes`]); the synthetic cases' moles have radius ≈ 0.06·IOD.
pub const FEATURE_HOLE_IOD: f32 = 0.06;
/// Specular mask value above which a pixel counts as a highlight (the pipeline's
/// threshold for reports and for the mask-vs-truth IoU).
pub const SPECULAR_REPORT_THRESHOLD: f32 = 0.5;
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
    /// How the brows and lashes are matted (closed-form by default, src/matting).
    pub matting: MattingMethod,
    /// A's inherent skin features kept out of the cosmetic map (located in A, the map
    /// filled over them, so they never transfer).
    pub remove_features: bool,
    /// Strength with which B's own features (its moles, freckles, blemishes: located
    /// like A's, [`feature_holes`]) are re-applied (1 keeps all of B's); the rest of B's
    /// skin texture is always B's.
    pub keep_features: f32,
    /// A* brought to A's exposure and white balance before mapping.
    pub match_exposure: bool,
}

impl Default for PrepParams {
    fn default() -> Self {
        PrepParams {
            specular: Some(0.5),
            hair: false,
            matting: MattingMethod::default(),
            // On: keeps A's moles out of the map (c03/c06 leak halved, README); exposure
            // exact (densities over the skin's median, spreads floored in density units).
            remove_features: true,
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
            matting: MattingMethod::default(),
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

/// One pixel under the brows and lashes (α > 0), for the composite of paper §3.4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HairPixel {
    /// Row-major pixel index.
    pub index: usize,
    /// The de-haired (repaired) value: what the later stages started from;
    /// [`finish_target`] reads the transfer's change against it.
    pub repaired: [f32; 3],
    /// `I − α F`, the light that is not the hair's (the skin seen through it,
    /// `(1 − α) B` in the compositing equation).
    pub skin: [f32; 3],
}

/// The pixels with α > 0 of a matted face ([`HairPixel`]), in index order: a few
/// percent of the image, where two full images were kept before.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HairComposite {
    pub pixels: Vec<HairPixel>,
}

impl HairComposite {
    /// From the image, its matte and its repaired (de-haired) copy.
    fn new(img: &Image, matte: &Matte, repaired: &Image) -> Self {
        let pixels = matte
            .alpha
            .data()
            .iter()
            .enumerate()
            .filter(|(_, a)| **a > 0.0)
            .map(|(index, &a)| {
                let (i, f) = (img.pixels()[index], matte.foreground.pixels()[index]);
                // Compositing equation I = α F + (1 − α) B: the skin's part is I − α F.
                HairPixel {
                    index,
                    repaired: repaired.pixels()[index],
                    skin: std::array::from_fn(|k| i[k] - a * f[k]),
                }
            })
            .collect();
        HairComposite { pixels }
    }

    /// About how many bytes this holds.
    pub fn approx_bytes(&self) -> usize {
        self.pixels.len() * std::mem::size_of::<HairPixel>()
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
    /// What [`finish_target`] needs to composite the hair back, on the pixels with
    /// α > 0 only, when matted.
    pub hair_composite: Option<HairComposite>,
    /// Diffuse/specular split, when specular masking ran.
    pub specular: Option<SpecularSplit>,
    /// Melanin/hemoglobin components, when features were analysed.
    pub features: Option<SkinComponents>,
    /// The located features taken out of the image ([`Features::Remove`], B), to be put
    /// back with `keep_features` (src/feature_layer.rs).
    pub feature_layer: Option<FeatureLayer>,
    /// Where this face's own features are (soft, in [0, 1]), when located
    /// ([`Features::Locate`]): the cosmetic map is filled there.
    pub feature_holes: Option<Plane>,
    /// What a stage could not do on this face and how it fell back (for the user).
    pub notes: Vec<String>,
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
    if let Some(problem) = crate::matting::trimap_problem(t) {
        return Err(Error::pixels(label, format!("trimap {problem}")));
    }
    Ok(())
}

/// Where the hole repair replaces the skin under the hair: α > [`HAIR_HOLE_ALPHA`] (1),
/// elsewhere 0.
fn hair_hole(m: &Matte) -> Plane {
    let a = &m.alpha;
    Plane::from_vec(
        a.width(),
        a.height(),
        a.data().iter().map(|v| if *v > HAIR_HOLE_ALPHA { 1.0 } else { 0.0 }).collect(),
    )
    .expect("size")
}

/// Matting and hole repair (paper §3.1 "Eyes", "Hole Repair").
fn dehair(
    img: &Image,
    lm: &Landmarks,
    masks: &RegionMasks,
    trimap: Option<&Plane>,
    method: MattingMethod,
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
    let matte = crate::timings::stage("hair matting", || crate::matting::matte(img, trimap, method))
        .map_err(|e| Error::pixels(label, format!("brow/lash matting failed: {e}")))?;
    let hole = hair_hole(&matte);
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
    let repaired = crate::timings::stage("hole repair", || inpaint(img, &hole, Some(&source), INPAINT_SEED));
    Ok((repaired, matte))
}

/// What the skin-feature stage does to one face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Features {
    /// No analysis.
    Skip,
    /// Analysed and located, the image left as it is (A: its features become holes
    /// of the cosmetic map, [`PreparedPair::holes`]).
    Locate,
    /// Analysed, located and the located features taken out of the image (B, to be
    /// re-applied with a strength); the rest of its pigment texture stays.
    Remove,
}

/// Pre-processes one face. `label` names it in errors.
pub fn prepare(
    img: &Image,
    lm: &Landmarks,
    params: &PrepParams,
    trimap: Option<&Plane>,
    features: Features,
    label: &str,
) -> Result<Prepared> {
    prepare_with_masks(img, lm, params, trimap, features, label, None)
}

/// [`prepare`] reusing region masks the caller already has for this image.
pub fn prepare_with_masks(
    img: &Image,
    lm: &Landmarks,
    params: &PrepParams,
    trimap: Option<&Plane>,
    mode: Features,
    label: &str,
    masks: Option<RegionMasks>,
) -> Result<Prepared> {
    let analyse = mode != Features::Skip;
    if !(params.hair || params.specular.is_some() || analyse) {
        return Ok(Prepared {
            image: img.clone(),
            masks,
            hair: None,
            hair_composite: None,
            specular: None,
            features: None,
            feature_layer: None,
            feature_holes: None,
            notes: Vec::new(),
        });
    }
    let masks = match masks {
        Some(m) => m,
        None => masks_of(img, lm, label)?,
    };
    // Each stage makes a new image; until one does, `img` is read in place.
    let (hair, hair_composite, mut image) = if params.hair {
        let (repaired, m) = dehair(img, lm, &masks, trimap, params.matting, label)?;
        let composite = HairComposite::new(img, &m, &repaired);
        (Some(m), Some(composite), Cow::Owned(repaired))
    } else {
        (None, None, Cow::Borrowed(img))
    };
    // Highlights on skin and lids; lips keep their gloss as part of the look.
    let specular = params.specular.map(|s| {
        let region = Plane::from_vec(
            img.width(),
            img.height(),
            masks.face.data().iter().zip(masks.lips.data()).map(|(f, l)| f * (1.0 - l)).collect(),
        )
        .expect("size");
        crate::timings::stage("specular split", || specular_mask(&image, &region, s))
    });
    if let Some(sp) = &specular {
        image = Cow::Owned(sp.diffuse.clone());
    }
    let mut notes = Vec::new();
    let mut feature_layer = None;
    let features = if analyse {
        // A skin patch too small or too saturated for ICA is not fatal: the stage is
        // skipped for this face and a note says so (issue 3, "Bad input").
        match crate::timings::stage("skin features (ICA)", || {
            skin_components_in_box(&image, &masks.skin, FEATURE_SCALE_IOD * lm.iod())
        }) {
            Ok(comps) => {
                if let crate::skin::DirectionSource::Reference { ica_misfit_deg } = comps.directions.source {
                    notes.push(format!(
                        "{label}: ICA's skin directions lie {ica_misfit_deg:.0}° from melanin and hemoglobin \
                         (more than {:.0}°): the reference pigment directions are used",
                        crate::skin::MAX_MISFIT_DEG
                    ));
                }
                if mode == Features::Remove {
                    // Only the located features (moles, freckles: the spots found as in
                    // A, paper §3.1) are taken out, by filling their spots, and put back
                    // with `keep_features`; the rest of B's skin texture stays untouched.
                    let spots = feature_holes_in_box(
                        &comps,
                        SpotUse::TargetFeatures { skin: &masks.skin },
                        FEATURE_HOLE_IOD * lm.iod(),
                    );
                    let (clean, layer) = FeatureLayer::extract(&image, &spots);
                    image = Cow::Owned(clean);
                    feature_layer = Some(layer);
                }
                Some(comps)
            }
            Err(e) => {
                notes.push(format!("{label}: skin features not analysed ({e}); feature stage skipped"));
                None
            }
        }
    } else {
        None
    };
    if let Some(sp) = &specular {
        let n = sp.mask.data().iter().filter(|m| **m > SPECULAR_REPORT_THRESHOLD).count();
        if n == 0 {
            notes.push(format!("{label}: no highlights found (specular mask empty)"));
        }
    }
    let feature_holes = match (&features, mode) {
        (Some(c), Features::Locate) => {
            Some(feature_holes_in_box(c, SpotUse::MapHoles, FEATURE_HOLE_IOD * lm.iod()))
        }
        _ => None,
    };
    Ok(Prepared {
        image: image.into_owned(),
        masks: Some(masks),
        hair,
        hair_composite,
        specular,
        features,
        feature_layer,
        feature_holes,
        notes,
    })
}

/// Bounding box `(x0, y0, w, h)` of `mask ≠ 0`, grown by `margin` and clipped.
pub(crate) fn support_box(mask: &Plane, margin: usize) -> Option<(usize, usize, usize, usize)> {
    let (w, h) = (mask.width(), mask.height());
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for y in 0..h {
        for x in 0..w {
            if mask.data()[y * w + x] != 0.0 {
                x0 = x0.min(x);
                y0 = y0.min(y);
                x1 = x1.max(x);
                y1 = y1.max(y);
            }
        }
    }
    if x0 == usize::MAX {
        return None;
    }
    let (x0, y0) = (x0.saturating_sub(margin), y0.saturating_sub(margin));
    let (x1, y1) = ((x1 + margin).min(w - 1), (y1 + margin).min(h - 1));
    Some((x0, y0, x1 + 1 - x0, y1 + 1 - y0))
}

pub(crate) fn crop_plane(p: &Plane, (x0, y0, w, h): (usize, usize, usize, usize)) -> Plane {
    Plane::from_fn(w, h, |x, y| p.get(x0 + x, y0 + y))
}

/// `p` placed at `(x0, y0)` in a `full_w`×`full_h` plane of zeros.
fn uncrop_plane(p: &Plane, (x0, y0): (usize, usize), (full_w, full_h): (usize, usize)) -> Plane {
    let mut out = Plane::zeros(full_w, full_h);
    for y in 0..p.height() {
        for x in 0..p.width() {
            out.set(x0 + x, y0 + y, p.get(x, y));
        }
    }
    out
}

/// [`skin_components`] computed on the skin's bounding box only (zeros outside it).
/// The same result as on the whole frame: every filter in it is a normalised
/// convolution weighted by the skin mask, which is 0 outside the box, and the ICA
/// samples are the skin pixels in the same order.
fn skin_components_in_box(img: &Image, skin: &Plane, scale_px: f32) -> crate::error::Result<SkinComponents> {
    let Some(b) = support_box(skin, 1) else {
        return skin_components(img, skin, scale_px);
    };
    let (x0, y0, w, h) = b;
    let crop = Image::from_fn(w, h, img.space, |x, y| img.get(x0 + x, y0 + y));
    let c = skin_components(&crop, &crop_plane(skin, b), scale_px)?;
    let full = img.dimensions();
    let up = |p: &Plane| uncrop_plane(p, (x0, y0), full);
    Ok(SkinComponents {
        melanin: up(&c.melanin),
        hemoglobin: up(&c.hemoglobin),
        shading: up(&c.shading),
        melanin_detail: up(&c.melanin_detail),
        hemoglobin_detail: up(&c.hemoglobin_detail),
        shading_detail: up(&c.shading_detail),
        feature_gate: up(&c.feature_gate),
        directions: c.directions,
    })
}

/// [`feature_holes`] on the bounding box of the skin (where the melanin detail is
/// non-zero) grown by the dilation radius: the same result (to the box filters' running-sum
/// rounding), less work.
fn feature_holes_in_box(c: &SkinComponents, use_: SpotUse<'_>, radius: f32) -> Plane {
    let md = &c.melanin_detail;
    let margin = (0.5 * radius).max(0.0).round() as usize + 1;
    let Some(b) = support_box(md, margin) else {
        return Plane::zeros(md.width(), md.height());
    };
    let skin_box;
    let use_box = match use_ {
        SpotUse::MapHoles => SpotUse::MapHoles,
        SpotUse::TargetFeatures { skin } => {
            skin_box = crop_plane(skin, b);
            SpotUse::TargetFeatures { skin: &skin_box }
        }
    };
    uncrop_plane(&feature_holes(&crop_plane(md, b), use_box, radius), (b.0, b.1), (md.width(), md.height()))
}

/// Where a face has moles and freckles (soft, in [0, 1]), from its melanin detail
/// (`SkinComponents::melanin_detail`, 0 off the skin): compact dark spots of melanin. The band-pass `G(0.25·r) − G(r)` of the melanin high-pass (a
/// difference of Gaussians tuned to spots of radius ≈ r/2 … r; broad shading and
/// pigment gradients cancel in it) is scored against its robust spread over the
/// skin (1.4826·MAD, Hampel 1974; floored at [`crate::skin::MIN_DETAIL_OD`], so a
/// skin without pigment texture has no spots rather than spots of rounding noise, and
/// the mask is exposure invariant: densities do not change with exposure),
/// `smoothstep(z0, z1)` of that score ([`SpotUse::score_gate`]; for B's features only
/// the compact cores well inside the skin are kept, [`compact_spots`]), then grown by
/// a grey dilation (square max filter) of `r/2` pixels to cover the spots' rims.
/// `radius` is r in pixels.
pub fn feature_holes(melanin_detail: &Plane, use_: SpotUse<'_>, radius: f32) -> Plane {
    use crate::filter::masked_gaussian_plane;
    let md = melanin_detail;
    // The detail is 0 off the skin: normalised convolution over the skin, so the skin's
    // border is not a step the band-pass would answer.
    let skin = Plane::from_vec(
        md.width(),
        md.height(),
        md.data().iter().map(|m| (*m != 0.0) as u8 as f32).collect(),
    )
    .expect("size");
    let (fine, _) = masked_gaussian_plane(md, &skin, 0.25 * radius);
    let (coarse, _) = masked_gaussian_plane(md, &skin, radius);
    let band: Vec<f32> =
        fine.data().iter().zip(coarse.data()).zip(skin.data()).map(|((f, c), s)| (f - c) * s).collect();
    let mut on_skin: Vec<f32> =
        band.iter().zip(md.data()).filter(|(_, m)| **m != 0.0).map(|(b, _)| b.abs()).collect();
    let spread = if on_skin.is_empty() {
        f32::INFINITY
    } else {
        let k = on_skin.len() / 2;
        let (_, m, _) = on_skin.select_nth_unstable_by(k, f32::total_cmp);
        // Floored in density units, which exposure does not change (skin.rs "Exposure").
        (1.4826 * *m).max(crate::skin::MIN_DETAIL_OD)
    };
    let (z0, z1) = use_.score_gate();
    let g = Plane::from_vec(
        md.width(),
        md.height(),
        band.iter()
            .map(|b| {
                // smoothstep(z0, z1) of the score (README, "Pre-processing": measured gates).
                let t = ((b / spread - z0) / (z1 - z0)).clamp(0.0, 1.0);
                // Hermite smoothstep 3t² − 2t³.
                t * t * (3.0 - 2.0 * t)
            })
            .collect(),
    )
    .expect("size");
    let g = match use_ {
        SpotUse::TargetFeatures { skin } => compact_spots(&g, skin, radius),
        SpotUse::MapHoles => g,
    };
    crate::filter::square_extremum(&g, (0.5 * radius).max(0.0).round() as usize, 0.0, f32::max)
}

/// What located spots are for; it sets how much evidence a spot needs.
#[derive(Clone, Copy, Debug)]
pub enum SpotUse<'a> {
    /// Holes of the cosmetic map (A's features): a false spot only fills the map
    /// smoothly there, a missed mole transfers, so every candidate counts
    /// (score gate 3–4; README: 4–6 left c03's leak at 1.71).
    MapHoles,
    /// Features taken out of B and put back with `keep_features`: a false spot would
    /// take out a piece of B's own skin (its shading at the jaw, the lips' border,
    /// painted make-up) where the ground truth keeps it, a missed mole stays at full
    /// strength. So the gate is lower (2.5–3: at 3–4, two of c03's six moles scored
    /// 3.1–3.2 and stayed) and only compact cores well inside `skin` (the soft skin
    /// mask, in B's frame) count ([`compact_spots`]).
    TargetFeatures { skin: &'a Plane },
}

impl SpotUse<'_> {
    /// The robust z-scores between which the spot weight rises from 0 to 1.
    fn score_gate(&self) -> (f32, f32) {
        match self {
            SpotUse::MapHoles => (3.0, 4.0),
            SpotUse::TargetFeatures { .. } => (2.5, 3.0),
        }
    }
}

/// Longest side of a located spot's core, in spot radii: a mole's core is at most its
/// diameter; two touching moles make one core of up to about twice that.
const SPOT_MAX_EXTENT: f32 = 4.0;
/// Largest ratio of a spot core's principal axes (moments of its pixels): moles and
/// freckles are round, the band-pass's answer along an edge (the jaw's shading, the
/// lips' and lids' borders) is long and thin.
const SPOT_MAX_ELONGATION: f32 = 2.5;

/// Keeps the compact spots of a located-feature score `g` (connected cores, 8-connected,
/// of `g > 0`): a core is kept when it lies at least `radius / 2` inside the skin
/// (`allowed` ≥ 0.5), is no
/// longer than [`SPOT_MAX_EXTENT`] radii and no more elongated than
/// [`SPOT_MAX_ELONGATION`]; the rest is set to 0. A mole is a compact dark spot
/// (paper §3.1, "inherent skin features"); what the band-pass also answers — the skin's
/// border, where the masked low-pass meets shadow, hair, lips and lids, and edges of
/// painted make-up — is neither inside nor compact.
fn compact_spots(g: &Plane, allowed: &Plane, radius: f32) -> Plane {
    let (w, h) = (g.width(), g.height());
    let inset = (0.5 * radius).ceil().max(1.0) as usize;
    // Distance test to the skin's border: the area eroded by `inset`.
    let eroded = crate::filter::square_extremum(allowed, inset, 1.0, f32::min);
    let inside = |x: usize, y: usize| {
        eroded.get(x, y) >= 0.5 && y >= inset && y + inset < h && x >= inset && x + inset < w
    };
    let mut out = g.clone();
    let mut seen = vec![false; w * h];
    let mut stack = Vec::new();
    let mut core = Vec::new();
    for start in 0..w * h {
        if seen[start] || g.data()[start] <= 0.0 {
            continue;
        }
        // Flood fill of one core.
        core.clear();
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            core.push(i);
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                    continue;
                }
                let j = ny as usize * w + nx as usize;
                if !seen[j] && g.data()[j] > 0.0 {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        let keep = {
            let n = core.len() as f64;
            let (mut sx, mut sy) = (0.0f64, 0.0f64);
            let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
            for &i in &core {
                let (x, y) = (i % w, i / w);
                sx += x as f64;
                sy += y as f64;
                x0 = x0.min(x);
                y0 = y0.min(y);
                x1 = x1.max(x);
                y1 = y1.max(y);
            }
            let (mx, my) = (sx / n, sy / n);
            let (mut cxx, mut cyy, mut cxy) = (0.0f64, 0.0f64, 0.0f64);
            for &i in &core {
                let (dx, dy) = ((i % w) as f64 - mx, (i / w) as f64 - my);
                cxx += dx * dx;
                cyy += dy * dy;
                cxy += dx * dy;
            }
            // Principal variances of the core's pixels (eigenvalues of the 2×2 moments),
            // each with a pixel's own variance 1/12 so that a one-pixel line has a width.
            let (a, b, c) = (cxx / n + 1.0 / 12.0, cyy / n + 1.0 / 12.0, cxy / n);
            let (mean, d) = (0.5 * (a + b), (0.25 * (a - b) * (a - b) + c * c).sqrt());
            let elongation = ((mean + d) / (mean - d).max(1e-12)).sqrt();
            let extent = (x1 - x0 + 1).max(y1 - y0 + 1) as f32;
            extent <= SPOT_MAX_EXTENT * radius
                && elongation <= SPOT_MAX_ELONGATION as f64
                && core.iter().all(|&i| inside(i % w, i / w))
        };
        if !keep {
            for &i in &core {
                out.data_mut()[i] = 0.0;
            }
        }
    }
    out
}

/// The example pair after pre-processing, and the exposure gain that was removed.
pub struct PreparedPair {
    pub before: Prepared,
    pub after: Prepared,
    /// `a* ≈ gain · a` on what make-up does not touch, before matching (1 when off).
    pub gain: [f32; 3],
}

impl PreparedPair {
    /// Where the cosmetic map is filled from its surroundings instead of taken from the
    /// ratio, in B's frame: A's and A*'s highlights (DESIGN.md "Pre-processing" 1), A's
    /// own skin features (so they never transfer, "Pre-processing" 4) and, when matted,
    /// A's and A*'s brows and lashes ("Pre-processing" 2).
    pub fn holes(&self, warp_a: &Warp, warp_as: &Warp) -> Option<Plane> {
        let mut holes: Option<Plane> = None;
        let mut add = |p: Plane| {
            holes = Some(match holes.take() {
                Some(h) => crate::pipeline::max_plane(&h, &p),
                None => p,
            })
        };
        if let Some(s) = &self.before.specular {
            add(warp_a.apply_plane(&s.mask));
        }
        if let Some(s) = &self.after.specular {
            add(warp_as.apply_plane(&s.mask));
        }
        if let Some(f) = &self.before.feature_holes {
            add(warp_a.apply_plane(f));
        }
        // Under the hair, A and A* hold skin that each hole repair synthesised on its
        // own: their ratio there is the quotient of two unrelated textures, not make-up.
        for (p, warp) in [(&self.before, warp_a), (&self.after, warp_as)] {
            if let Some(m) = &p.hair {
                add(warp.apply_plane(&hair_hole(m)));
            }
        }
        holes
    }
}

/// Pre-processes A and A*: highlights split off, A's features located (the map is
/// filled there so they never transfer).
pub fn prepare_pair(
    a: &Image,
    la: &Landmarks,
    a_star: &Image,
    las: &Landmarks,
    params: &PrepParams,
    trimaps: &Trimaps,
) -> Result<PreparedPair> {
    let masks_a = masks_of(a, la, "before landmarks (A)")?;
    // A* is usually the same photo geometry as A: its masks are A's when its landmarks are.
    let masks_as = if la == las { Some(masks_a.clone()) } else { None };
    // Untouched by make-up: everything outside A's face mesh (DESIGN.md, issue 3.4).
    let untouched = (params.match_exposure && a.dimensions() == a_star.dimensions()).then(|| {
        Plane::from_vec(
            a.width(),
            a.height(),
            masks_a.face.data().iter().map(|f| (*f <= 0.0) as u8 as f32).collect(),
        )
        .expect("size")
    });
    // A's pre-processing does not need the gain: A on one thread, the exposure match
    // and A*'s pre-processing on the other.
    let (before, after) = crate::timings::join(
        || {
            prepare_with_masks(
                a,
                la,
                params,
                trimaps.before.as_ref(),
                if params.remove_features { Features::Locate } else { Features::Skip },
                "before image (A)",
                Some(masks_a),
            )
        },
        || {
            let est = untouched.as_ref().and_then(|u| gain_estimate(a, a_star, u).ok());
            let gain = est.as_ref().map_or([1.0; 3], |e| e.gain);
            let a_star_m = match est {
                Some(_) => Cow::Owned(apply_gain(a_star, gain.map(|g| 1.0 / g))),
                None => Cow::Borrowed(a_star),
            };
            let after = prepare_with_masks(
                &a_star_m,
                las,
                params,
                trimaps.after.as_ref(),
                Features::Skip,
                "after image (A*)",
                masks_as,
            );
            after.map(|p| (p, gain))
        },
    );
    let (after, gain) = after?;
    Ok(PreparedPair { before: before?, after, gain })
}

/// Pre-processes B: hair and highlights are taken out to be put back. B's features
/// stay in place at `keep_features` = 1 (keeping all of B's is then exact, also under
/// cover); otherwise its located features (moles, freckles: [`feature_holes`], as for
/// A) are taken out and re-applied with that strength, and the rest of its skin
/// texture is left as it is.
pub fn prepare_target(
    b: &Image,
    lb: &Landmarks,
    params: &PrepParams,
    trimap: Option<&Plane>,
    masks: Option<RegionMasks>,
) -> Result<Prepared> {
    let features = if params.keep_features != 1.0 { Features::Remove } else { Features::Skip };
    prepare_with_masks(b, lb, params, trimap, features, "target image (B)", masks)
}

/// Puts B's own features (with `keep_features`), highlights and hair back onto the
/// transferred image (paper §3.4: `α F + (1 − α) b*`).
pub fn finish_target(result: Image, target: &Prepared, params: &PrepParams) -> Image {
    let mut out = match &target.feature_layer {
        Some(layer) => layer.apply(&result, params.keep_features),
        None => result,
    };
    if let Some(sp) = &target.specular {
        for (p, s) in out.pixels_mut().iter_mut().zip(sp.specular.pixels()) {
            for k in 0..3 {
                p[k] += s[k];
            }
        }
    }
    if let (Some(m), Some(composite)) = (&target.hair, &target.hair_composite) {
        let pixels = out.pixels_mut();
        for hp in &composite.pixels {
            let (i, s, r) = (hp.index, hp.skin, hp.repaired);
            let (a, f, p) = (m.alpha.data()[i], m.foreground.pixels()[i], &mut pixels[i]);
            // Paper §3.4: B's brows and lashes composited back, α F + (1 − α) b*. The skin
            // under the hair in b* is B's own, (1 − α) B = I − α F, carried through the
            // transfer's change at the pixel (b* over its repaired input), not the hole
            // repair's synthesised skin, which would show through at 1 − α: a transfer
            // that changes nothing gives I back exactly.
            *p = std::array::from_fn(|k| {
                let change = p[k] / r[k];
                if r[k] > 0.0 && change.is_finite() {
                    a * f[k] + s[k] * change
                } else {
                    // No light to take a ratio of: the change as a difference.
                    a * f[k] + s[k] + (p[k] - r[k])
                }
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;
    use crate::matting::tests::template_landmarks;
    use crate::skin::remove_features;

    fn params(keep: f32) -> PrepParams {
        PrepParams { keep_features: keep, remove_features: true, ..PrepParams::default() }
    }

    #[test]
    fn flat_saturated_skin_falls_back_with_a_note_and_an_empty_highlight_mask() {
        // Every pixel clipped to 1: no density variation, so ICA is undefined, and
        // nothing is brighter than its surroundings, so there are no highlights.
        let lm = template_landmarks(160.0);
        let img = Image::from_fn(160, 160, ColourSpace::LinRec709, |_, _| [1.0; 3]);
        for mode in [Features::Locate, Features::Remove] {
            let p = prepare(&img, &lm, &params(0.5), None, mode, "target image (B)").unwrap();
            assert!(p.features.is_none() && p.feature_holes.is_none());
            assert_eq!(p.image, img, "a skipped stage leaves the image as it is");
            assert!(
                p.notes.iter().any(|n| n.contains("target image (B)") && n.contains("feature stage skipped")),
                "{:?}",
                p.notes
            );
            let sp = p.specular.as_ref().unwrap();
            assert!(sp.mask.data().iter().all(|m| *m == 0.0), "empty mask, not noise");
            assert!(p.notes.iter().any(|n| n.contains("no highlights")), "{:?}", p.notes);
        }
    }

    #[test]
    fn skin_directions_unlike_pigments_fall_back_with_a_note() {
        // The face's skin has independent directions 90° (summed) from melanin and
        // hemoglobin: the feature stage runs on the reference directions and says so.
        let lm = template_landmarks(160.0);
        let (img, _, _) = crate::skin::tests::unlike_pigments(160);
        let p = prepare(&img, &lm, &params(0.5), None, Features::Remove, "target image (B)").unwrap();
        let comps = p.features.as_ref().expect("the stage still runs");
        assert!(matches!(comps.directions.source, crate::skin::DirectionSource::Reference { .. }));
        assert!(
            p.notes
                .iter()
                .any(|n| n.contains("target image (B)") && n.contains("reference pigment directions")),
            "{:?}",
            p.notes
        );
    }

    #[test]
    fn a_too_small_skin_patch_falls_back_with_a_note() {
        // A small face (eyes just over the mesh's 4 px minimum apart) that is black but
        // for one pixel in eight: fewer than 64 usable skin pixels for ICA.
        let lm = template_landmarks(16.0);
        let img = Image::from_fn(16, 16, ColourSpace::LinRec709, |x, y| {
            if (x + y) % 8 == 0 {
                [0.5 + 0.01 * x as f32, 0.3 + 0.01 * y as f32, 0.2]
            } else {
                [0.0; 3]
            }
        });
        let p = prepare(&img, &lm, &params(0.5), None, Features::Remove, "before image (A)").unwrap();
        assert!(p.features.is_none());
        assert!(p.notes.iter().any(|n| n.contains("too few")), "{:?}", p.notes);
    }

    #[test]
    fn user_trimaps_of_the_wrong_size_or_without_unknowns_are_refused() {
        let lm = template_landmarks(64.0);
        let img = Image::from_fn(64, 64, ColourSpace::LinRec709, |_, _| [0.5, 0.3, 0.2]);
        let p = PrepParams { hair: true, ..PrepParams::default() };
        let small = Plane::zeros(32, 32);
        let e = prepare(&img, &lm, &p, Some(&small), Features::Skip, "after image (A*)").unwrap_err();
        assert!(e.to_string().contains("after image (A*)") && e.to_string().contains("must match"), "{e}");
        let hard = Plane::from_fn(64, 64, |x, _| if x < 32 { 0.0 } else { 1.0 });
        let e = prepare(&img, &lm, &p, Some(&hard), Features::Skip, "after image (A*)").unwrap_err();
        assert!(e.to_string().contains("no unknown region"), "{e}");
        let grey = Plane::filled(64, 64, 0.5);
        let e = prepare(&img, &lm, &p, Some(&grey), Features::Skip, "after image (A*)").unwrap_err();
        assert!(e.to_string().contains("known hair"), "{e}");
    }

    #[test]
    fn feature_holes_find_a_mole_and_not_texture_or_broad_pigment() {
        // Skin texture (±0.01), a broad pigment bump (σ 20 px), and a mole of radius 4 px
        // at (20, 20).
        let md = Plane::from_fn(64, 64, |x, y| {
            let d2 = (x as f32 - 20.0).powi(2) + (y as f32 - 20.0).powi(2);
            let texture = 0.01 * (((x * 7 + y * 13) % 17) as f32 / 8.0 - 1.0);
            let b2 = (x as f32 - 44.0).powi(2) + (y as f32 - 44.0).powi(2);
            texture + 0.03 * (-b2 / 800.0).exp() + if d2 <= 16.0 { 0.3 } else { 0.0 }
        });
        let h = feature_holes(&md, SpotUse::MapHoles, 8.0);
        assert!(h.get(20, 20) > 0.99 && h.get(24, 20) > 0.99, "mole and its rim");
        for y in 0..64usize {
            for x in 0..64usize {
                if (x as f32 - 20.0).powi(2) + (y as f32 - 20.0).powi(2) > 400.0 {
                    assert_eq!(h.get(x, y), 0.0, "({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn target_features_are_compact_spots_inside_the_skin() {
        // Skin for x < 58. On it: a mole of radius 4 px at (20, 20); a dark line 2 px
        // wide across the skin at y = 45 (an edge: the lips' border, a crease); a mole
        // at (54, 20), 4 px from the skin's border (where the jaw's shading would be).
        let skin = Plane::from_fn(64, 64, |x, _| (x < 58) as u8 as f32);
        let md = Plane::from_fn(64, 64, |x, y| {
            if x >= 58 {
                return 0.0;
            }
            let texture = 0.01 * (((x * 7 + y * 13) % 17) as f32 / 8.0 - 1.0);
            let disk = |cx: f32, cy: f32| (x as f32 - cx).powi(2) + (y as f32 - cy).powi(2) <= 16.0;
            let line = (44..46).contains(&y) && (4..54).contains(&x);
            texture + if disk(20.0, 20.0) || disk(54.0, 20.0) || line { 0.3 } else { 0.0 }
        });
        let holes = feature_holes(&md, SpotUse::MapHoles, 8.0);
        assert!(holes.get(45, 45) > 0.99 && holes.get(54, 20) > 0.99, "map holes take every candidate");
        let h = feature_holes(&md, SpotUse::TargetFeatures { skin: &skin }, 8.0);
        assert!(h.get(20, 20) > 0.99 && h.get(24, 20) > 0.99, "mole and its rim");
        for y in 0..64usize {
            for x in 0..64usize {
                if (x as f32 - 20.0).powi(2) + (y as f32 - 20.0).powi(2) > 100.0 {
                    assert_eq!(h.get(x, y), 0.0, "({x}, {y}): only the inner mole is a feature");
                }
            }
        }
    }

    /// A face with pigment texture (melanin and hemoglobin, each ±3 % density) under
    /// smooth shading, and a mole of radius 3 px on the left cheek at (36, 67).
    fn mole_face(n: usize) -> Image {
        let hash = |x: usize, y: usize, s: usize| ((x * 73 + y * 151 + s * 29) % 101) as f32 / 50.0 - 1.0;
        Image::from_fn(n, n, ColourSpace::LinRec709, |x, y| {
            let (u, v) = (x as f32 / n as f32, y as f32 / n as f32);
            let shade = 0.7 + 0.3 * (2.0 * u).sin() * (1.5 * v).cos();
            let d2 = (x as f32 - 36.0).powi(2) + (y as f32 - 67.0).powi(2);
            let m = 0.03 * hash(x, y, 1) + if d2 <= 9.0 { 0.6 } else { 0.0 };
            let hb = 0.03 * hash(y, x, 2);
            // Density along melanin (1, 1.52, 2.56)/3.1 and hemoglobin (0.20, 0.78, 0.59).
            let od = [0.32 * m + 0.20 * hb, 0.49 * m + 0.78 * hb, 0.81 * m + 0.59 * hb];
            let base = [0.55, 0.36, 0.27];
            std::array::from_fn(|c| base[c] * shade * (-od[c]).exp())
        })
    }

    #[test]
    fn feature_holes_do_not_change_with_exposure() {
        let n = 128;
        let lm = template_landmarks(n as f32);
        let img = mole_face(n);
        let p = params(1.0);
        let holes = |k: f32| {
            let pr = prepare(&img.scaled(k), &lm, &p, None, Features::Locate, "before image (A)").unwrap();
            assert!(pr.notes.iter().all(|n| !n.contains("feature")), "{:?}", pr.notes);
            pr.feature_holes.expect("located")
        };
        let base = holes(1.0);
        assert!(base.get(36, 67) > 0.99, "the mole is found: {}", base.get(36, 67));
        // Not everything (identical all-ones masks would prove nothing); the lattice
        // texture here is not skin (false positives on real faces: README's table).
        let found = base.data().iter().filter(|v| **v > 0.5).count();
        assert!(found < n * n / 4, "{found} px flagged");
        // Powers of two scale the skin's median exactly: the same bits.
        for k in [0.25, 4.0, 16.0] {
            assert!(holes(k).data() == base.data(), "k = {k}: masks differ");
        }
        // Any other k rounds `v / median` once: the masks agree to rounding.
        for k in [0.3, 3.7] {
            let d = holes(k).data().iter().zip(base.data()).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
            assert!(d < 1e-4, "k = {k}: max |Δ| {d}");
        }
    }

    #[test]
    fn keep_features_takes_out_the_targets_mole_and_leaves_its_texture() {
        // B with pigment texture and a mole: at keep_features < 1 the mole is taken out
        // (to be re-applied with that strength), the texture away from it is untouched.
        // Pigment texture: ripples of melanin and hemoglobin (±3 % density, inside the
        // feature high-pass, but no compact spot), and a mole of radius 3 px at (36, 67).
        let n = 128;
        let lm = template_landmarks(n as f32);
        let img = Image::from_fn(n, n, ColourSpace::LinRec709, |x, y| {
            let (u, v) = (x as f32 / n as f32, y as f32 / n as f32);
            let shade = 0.7 + 0.3 * (2.0 * u).sin() * (1.5 * v).cos();
            let ripple = (x as f32 * std::f32::consts::TAU / 12.0).sin()
                * (y as f32 * std::f32::consts::TAU / 12.0).sin();
            let d2 = (x as f32 - 36.0).powi(2) + (y as f32 - 67.0).powi(2);
            let m = 0.03 * ripple + if d2 <= 9.0 { 0.6 } else { 0.0 };
            // Hemoglobin ripple of period 10 px along the diagonal (±3 %): ICA needs two
            // chromatic directions.
            let hb = 0.03 * ((x + y) as f32 * std::f32::consts::TAU / 10.0).sin();
            let od = [0.32 * m + 0.20 * hb, 0.49 * m + 0.78 * hb, 0.81 * m + 0.59 * hb];
            let base = [0.55, 0.36, 0.27];
            std::array::from_fn(|c| base[c] * shade * (-od[c]).exp())
        });
        let p = PrepParams { specular: None, ..params(0.4) };
        let pr = prepare(&img, &lm, &p, None, Features::Remove, "target image (B)").unwrap();
        assert!(pr.notes.iter().all(|n| !n.contains("feature")), "{:?}", pr.notes);
        let green = |im: &Image, x: usize, y: usize| im.get(x, y)[1];
        // The mole's centre is lifted most of the way to its surroundings (density 0.6·0.49).
        let (before, after, around) = (green(&img, 36, 67), green(&pr.image, 36, 67), green(&img, 42, 67));
        assert!(after > before + 0.5 * (around - before), "mole {before} -> {after} (skin {around})");
        // Skin texture far from the mole mostly keeps its bits (the locator has false
        // positives on this periodic texture); removing the whole pigment high-pass, as
        // keep_features did before, changes nearly every one of those pixels.
        let skin = &pr.masks.as_ref().expect("masks").skin;
        let whole = remove_features(
            &img,
            &skin_components_in_box(&img, skin, FEATURE_SCALE_IOD * lm.iod()).unwrap(),
            1.0,
        );
        let (mut far, mut kept, mut kept_whole) = (0usize, 0usize, 0usize);
        for y in 0..n {
            for x in 0..n {
                if skin.get(x, y) > 0.5 && (x as f32 - 36.0).powi(2) + (y as f32 - 67.0).powi(2) > 400.0 {
                    far += 1;
                    kept += (pr.image.get(x, y) == img.get(x, y)) as usize;
                    kept_whole += (whole.get(x, y) == img.get(x, y)) as usize;
                }
            }
        }
        assert!(far > 500 && 2 * kept >= far, "{kept} of {far} far skin pixels kept");
        assert!(10 * kept_whole < far, "whole-texture removal kept {kept_whole} of {far}");
        // Re-applied at strength 1 the mole comes back.
        let back = finish_target(pr.image.clone(), &pr, &PrepParams { keep_features: 1.0, ..p });
        assert!((green(&back, 36, 67) - before).abs() < 1e-3 * before.max(1e-3) + 1e-4);
    }

    #[test]
    fn shading_only_skin_has_no_pigment_directions_and_no_holes() {
        // Every pixel one colour times a shading factor: chromatic spread at rounding
        // level, so ICA is undefined (a note), not run on rounding noise.
        let n = 96;
        let lm = template_landmarks(n as f32);
        let img = Image::from_fn(n, n, ColourSpace::LinRec709, |x, y| {
            let t = 0.6 + 0.4 * ((x * 7 + y * 13) % 17) as f32 / 17.0;
            [0.45 * t, 0.30 * t, 0.22 * t]
        });
        let pr = prepare(&img, &lm, &params(1.0), None, Features::Locate, "before image (A)").unwrap();
        assert!(pr.feature_holes.is_none());
        assert!(pr.notes.iter().any(|n| n.contains("varies only with shading")), "{:?}", pr.notes);
    }

    #[test]
    fn skin_analysis_in_the_skin_box_equals_the_whole_frame() {
        let lm = template_landmarks(120.0);
        let img = Image::from_fn(120, 120, ColourSpace::LinRec709, |x, y| {
            let t = ((x * 7 + y * 13) % 17) as f32 / 17.0;
            [0.55 + 0.05 * t, 0.35 + 0.04 * ((x + 2 * y) % 5) as f32 / 5.0, 0.25 + 0.02 * t]
        });
        let skin = masks_of(&img, &lm, "test").unwrap().skin;
        let whole = skin_components(&img, &skin, 6.0).unwrap();
        let boxed = skin_components_in_box(&img, &skin, 6.0).unwrap();
        for (a, b) in whole.melanin_detail.data().iter().zip(boxed.melanin_detail.data()) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        for use_ in [SpotUse::MapHoles, SpotUse::TargetFeatures { skin: &skin }] {
            let (hw, hb) =
                (feature_holes(&whole.melanin_detail, use_, 8.0), feature_holes_in_box(&boxed, use_, 8.0));
            for (a, b) in hw.data().iter().zip(hb.data()) {
                // The box blurs' running sums round differently over a shorter row, and the
                // smoothstep gate amplifies that ~20–40×: 4e-3 on a gate in [0, 1].
                assert!((a - b).abs() < 4e-3, "{use_:?}: {a} vs {b}");
            }
        }
    }
}
