//! The whole transfer, A + A* + B → B* (paper §3; DESIGN.md "Mapping and appearance").
//!
//! 1. every input converted to the working space (scene-linear);
//! 2. A and A* warped into B's frame over the fixed triangulation (B never resampled);
//! 3. region masks from B's landmarks give per-pixel γ, β, ζ fields;
//! 4. cosmetic map C and the illumination ratio S; amount and cover → b*₁, texture g;
//! 5. appearance correction: the screened Poisson solve (or the paper's Gauss–Seidel);
//! 6. back to B's colour space; every pixel where γ = 0 (outside the mesh, eyeballs,
//!    the mouth's inside, or everywhere when all amounts are 0) is B's original value.

use crate::colour::{converted, in_space, into_space, ColourSpace};
use crate::dense_mesh::{DenseMesh, DenseMeshes};
use crate::error::{Error, Result};
use crate::image::{Image, Plane};
use crate::landmarks::Landmarks;
use crate::limits::Limits;
use crate::masks::{region_masks, RegionMasks};
use crate::mesh::FaceMesh;
use crate::poisson::{solve_correction, solve_screened_rgb, Route, SolveMemo, Solver};
use crate::prepare::{
    finish_target, prepare_pair, prepare_target, PrepParams, Prepared, PreparedPair, Trimaps,
};
use crate::specular::membrane_fill;
use crate::timings;
use crate::transfer::{apply, cosmetic_map, illumination_ratio, Fields, MapParams, RegionParams};
use crate::warp::{Interpolation, Warp};
use rayon::prelude::*;
use std::borrow::Cow;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// An image with the landmarks of the face in it.
#[derive(Clone, Debug)]
pub struct Face {
    pub image: Image,
    pub landmarks: Landmarks,
}

/// How the appearance correction (paper Eq. 2) is solved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Appearance {
    /// `argmin λ‖x − b*₁‖² + ‖∇x − ∇g‖²` with λ = 1 / (scale · IOD)²: detail finer than
    /// `scale` inter-ocular distances comes from g, coarser from b*₁ (DESIGN.md).
    Screened { scale: f32, solver: Solver },
    /// The paper: N Gauss–Seidel sweeps of Δx = Δg from b*₁ (λ = 0).
    PaperGaussSeidel { iterations: usize },
    /// No correction: b*₁ is the result.
    Off,
}

impl Default for Appearance {
    fn default() -> Self {
        Appearance::Screened { scale: DEFAULT_TEXTURE_SCALE, solver: Solver::default() }
    }
}

/// Default detail scale of the appearance correction, in inter-ocular distances.
/// Measured on the synthetic cases with β ≠ 1 (c03, c06: β = 0.75), face ΔE00 after the
/// map's skin low-pass: 0.02 → 1.069 / 1.200, 0.025 → 1.064 / 1.175, 0.03 → 1.068 / 1.163,
/// 0.04 → 1.095 / 1.177, 0.05 → 1.142 / 1.223 (README "Pre-processing"); β swaps the
/// skin's texture at the scale of pores and fine lines, as the paper's few Gauss–Seidel
/// sweeps of Eq. 2 do, not the make-up's own shading.
pub const DEFAULT_TEXTURE_SCALE: f32 = 0.03;

/// Everything that controls a transfer.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    pub skin: RegionParams,
    pub eyes: RegionParams,
    pub lips: RegionParams,
    pub map: MapParams,
    pub appearance: Appearance,
    pub interpolation: Interpolation,
    /// The space all arithmetic happens in (must be linear).
    pub working_space: ColourSpace,
    /// σ of the illumination ratio S, in inter-ocular distances.
    pub illumination_sigma: f32,
    /// Pre-processing: specular masking, hair, skin features, exposure matching.
    pub prep: PrepParams,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            skin: RegionParams::default(),
            eyes: RegionParams::default(),
            lips: RegionParams::default(),
            map: MapParams::default(),
            appearance: Appearance::default(),
            interpolation: Interpolation::default(),
            working_space: ColourSpace::LinRec709,
            illumination_sigma: 0.3,
            prep: PrepParams::default(),
        }
    }
}

impl Params {
    /// Sets amount, texture and cover of every region.
    pub fn all_regions(mut self, r: RegionParams) -> Self {
        self.skin = r;
        self.eyes = r;
        self.lips = r;
        self
    }

    /// The three regions in mask order (skin, eyes, lips).
    pub fn regions(&self) -> [RegionParams; 3] {
        [self.skin, self.eyes, self.lips]
    }

    /// Checks every value once, at the edge.
    pub fn validate(&self) -> Result<()> {
        self.skin.validate("skin")?;
        self.eyes.validate("eyes")?;
        self.lips.validate("lips")?;
        self.map.validate()?;
        self.prep.validate()?;
        if !self.working_space.is_linear() || self.working_space == ColourSpace::Raw {
            return Err(Error::parameter(format!(
                "working space {} is not a linear colour space: use lin_rec709, acescg or aces2065-1",
                self.working_space
            )));
        }
        if !(self.illumination_sigma.is_finite() && self.illumination_sigma > 0.0) {
            return Err(Error::parameter("illumination sigma must be a positive number"));
        }
        match self.appearance {
            Appearance::Screened { scale, .. } if !(scale.is_finite() && scale > 0.0 && scale <= 10.0) => {
                Err(Error::parameter(format!(
                    "texture scale {scale} must be in (0, 10] inter-ocular distances"
                )))
            }
            _ => Ok(()),
        }
    }

    /// Whether the transfer leaves B unchanged (every amount 0).
    pub fn is_identity(&self) -> bool {
        self.regions().iter().all(|r| r.amount == 0.0)
    }
}

/// A result with the intermediate images worth inspecting.
#[derive(Clone, Debug)]
pub struct Detailed {
    /// B*, in B's colour space.
    pub image: Image,
    /// The cosmetic map C in B's frame (working space; 1 outside the face).
    pub map: Image,
    /// Region masks in B's frame.
    pub masks: RegionMasks,
    /// A and A* warped into B's frame (working space).
    pub before_warped: Image,
    pub after_warped: Image,
    /// The per-pixel amount γ.
    pub amount: Plane,
    /// Highlights of A/A* (warped into B's frame, where C was filled) and of B.
    pub specular_examples: Option<Plane>,
    pub specular_target: Option<Plane>,
    /// B's brow/lash α.
    pub hair_alpha: Option<Plane>,
    /// B's located features (moles, freckles) taken out and put back with
    /// `keep_features` (when it is not 1).
    pub features_target: Option<Plane>,
    /// B's melanin and hemoglobin densities.
    pub melanin: Option<Plane>,
    pub hemoglobin: Option<Plane>,
    /// The exposure gain of A* over A that was removed before mapping.
    pub gain: [f32; 3],
    /// What a pre-processing stage could not do and how it fell back (for the user).
    pub notes: Vec<String>,
}

/// B* from A, A* and B with their landmarks.
pub fn transfer(before: &Face, after: &Face, target: &Face, params: &Params) -> Result<Image> {
    transfer_detailed(before, after, target, params).map(|d| d.image)
}

/// Labels used in errors for images that have no file name at this level.
const A_NAME: &str = "before image (A)";
const ASTAR_NAME: &str = "after image (A*)";
const B_NAME: &str = "target image (B)";

/// Refuses a target (`name`) whose working buffers would exceed `limits`, before any
/// of them is allocated (src/limits.rs; the estimate is
/// [`crate::limits::PIPELINE_BYTES_PER_PIXEL`] per pixel of B). The library checks
/// against the default limits; the CLI and the plugin check their own first.
pub fn check_size(target: &Image, name: impl AsRef<Path>, limits: &Limits) -> Result<()> {
    let (w, h) = target.dimensions();
    limits.check_image(name.as_ref(), w, h, crate::limits::PIPELINE_BYTES_PER_PIXEL, "the transfer")
}

pub(crate) fn check_pixels(img: &Image, name: impl AsRef<Path>) -> Result<()> {
    if let Some((x, y, c)) = img.find_nonfinite() {
        return Err(Error::pixels(
            name,
            format!(
                "pixel ({x}, {y}) channel {} is {} (NaN/Inf): repair the file or pass --fix-nonfinite",
                ["R", "G", "B"][c],
                img.get(x, y)[c]
            ),
        ));
    }
    Ok(())
}

/// Like [`transfer`], also returning the cosmetic map, masks and warped examples.
pub fn transfer_detailed(before: &Face, after: &Face, target: &Face, params: &Params) -> Result<Detailed> {
    transfer_with_trimaps(before, after, target, params, &Trimaps::default())
}

/// [`transfer_detailed`] with user trimaps for the brow/lash matting.
pub fn transfer_with_trimaps(
    before: &Face,
    after: &Face,
    target: &Face,
    params: &Params,
    trimaps: &Trimaps,
) -> Result<Detailed> {
    Staged::warped_with_trimaps(before, after, target, params, trimaps)?.finish_detailed(params)
}

/// [`transfer_with_trimaps`] with the warp driven by the dense meshes
/// ([`Staged::warped_with_meshes`]).
pub fn transfer_dense(
    before: &Face,
    after: &Face,
    target: &Face,
    params: &Params,
    trimaps: &Trimaps,
    dense: &DenseMeshes,
) -> Result<Detailed> {
    Staged::warped_with_meshes(before, after, target, params, trimaps, Some(dense))?.finish_detailed(params)
}

/// Per-pixel maximum of two planes of one size.
pub fn max_plane(a: &Plane, b: &Plane) -> Plane {
    let data = a.data().iter().zip(b.data()).map(|(x, y)| x.max(*y)).collect();
    Plane::from_vec(a.width(), a.height(), data).expect("size")
}

/// An example pair (A, A*) checked and pre-processed once (DESIGN.md "Pre-processing"),
/// to stage transfers onto any number of targets ([`Staged::from_prepared`]): a batch of
/// frames with one before/after pair prepares it once, not once per frame.
pub struct PreparedExample {
    pair: PreparedPair,
    mesh_a: FaceMesh,
    mesh_as: FaceMesh,
    before_landmarks: Landmarks,
    after_landmarks: Landmarks,
}

impl PreparedExample {
    /// Checks A and A* (same size, finite pixels, unfolded meshes) and pre-processes them
    /// with `params.prep` (and the before/after trimaps of `trimaps`).
    pub fn new(before: &Face, after: &Face, params: &Params, trimaps: &Trimaps) -> Result<PreparedExample> {
        if before.image.dimensions() != after.image.dimensions() {
            return Err(Error::pixels(
                ASTAR_NAME,
                format!(
                    "is {}x{} but the before image (A) is {}x{}: A and A* must be the same photo size",
                    after.image.width(),
                    after.image.height(),
                    before.image.width(),
                    before.image.height()
                ),
            ));
        }
        check_pixels(&before.image, A_NAME)?;
        check_pixels(&after.image, ASTAR_NAME)?;
        let ws = params.working_space;
        let a = in_space(&before.image, ws);
        let a_star = in_space(&after.image, ws);
        let mesh_a = FaceMesh::new(&before.landmarks, Path::new("before landmarks (A)"))?;
        let mesh_as = FaceMesh::new(&after.landmarks, Path::new("after landmarks (A*)"))?;
        let pair = timings::stage("A, A*: pre-processing", || {
            prepare_pair(&a, &before.landmarks, &a_star, &after.landmarks, &params.prep, trimaps)
        })?;
        Ok(PreparedExample {
            pair,
            mesh_a,
            mesh_as,
            before_landmarks: before.landmarks.clone(),
            after_landmarks: after.landmarks.clone(),
        })
    }

    /// The exposure gain of A* over A removed before mapping (1 when matching is off).
    pub fn gain(&self) -> [f32; 3] {
        self.pair.gain
    }
}

/// B prepared for the downstream steps (DESIGN.md "Warp": B is never resampled): in the
/// working space, with its extended mesh, mesh coverage, region masks and IOD. Shared
/// by [`transfer`] and style application ([`crate::style`]), so both run the same
/// steps after the warp.
#[derive(Clone, Debug)]
pub struct TargetFrame<'a> {
    /// The target as given (its colour space, alpha, attributes are restored at the end).
    pub original: &'a Image,
    /// The target in the working space.
    pub b: Image,
    pub mesh: FaceMesh,
    pub masks: RegionMasks,
    pub iod: f32,
    /// B's pre-processing: `b` is its de-haired, diffuse, de-featured image; hair,
    /// highlights and features are put back by [`TargetFrame::finish`].
    pub prepared: Prepared,
}

impl<'a> TargetFrame<'a> {
    /// Checks B's pixels and landmarks and builds its masks.
    pub fn new(target: &'a Face, params: &Params) -> Result<TargetFrame<'a>> {
        Self::with_trimap(target, params, None)
    }

    /// [`TargetFrame::new`] with a user trimap for B's brows and lashes.
    pub fn with_trimap(target: &'a Face, params: &Params, trimap: Option<&Plane>) -> Result<TargetFrame<'a>> {
        params.validate()?;
        timings::stage("B: checks", || {
            check_pixels(&target.image, B_NAME)?;
            check_size(&target.image, B_NAME, &Limits::default())
        })?;
        let b = in_space(&target.image, params.working_space);
        let (w, h) = b.dimensions();
        let mesh = FaceMesh::new(&target.landmarks, Path::new("target landmarks (B)"))?;
        let iod = target.landmarks.iod();
        let masks = timings::stage("B: region masks", || {
            // Coverage depends on the target mesh only (DESIGN.md "Warp").
            let coverage = Warp::new(&mesh.points, &mesh.points, w, h).coverage();
            region_masks(&mesh.points, &coverage, iod)
        });
        let prepared = timings::stage("B: pre-processing", || {
            prepare_target(&b, &target.landmarks, &params.prep, trimap, Some(masks.clone()))
        })?;
        let b = prepared.image.clone();
        Ok(TargetFrame { original: &target.image, b, mesh, masks, iod, prepared })
    }

    /// Amount, cover, appearance correction and output from one example (mixed or not),
    /// whose images move into the [`Detailed`] result.
    pub fn finish(&self, example: Example, params: &Params) -> Result<Detailed> {
        finish_with(
            &self.b,
            Cow::Owned(example),
            self.masks.clone(),
            self.original,
            self.iod,
            params,
            Some(&self.prepared),
        )
    }
}

/// What the transfer takes from one example pair once warped into B's frame (paper
/// §3.2; DESIGN.md "Cosmetic map", "Cover"): the cosmetic map C, warped A*, the
/// illumination ratio S, and the warped A and A* for inspection.
#[derive(Clone, Debug)]
pub struct Example {
    pub map: Image,
    pub after: Image,
    pub illumination: Plane,
    pub before_warped: Image,
    pub after_warped: Image,
    /// Where C was filled from its surroundings (A/A*'s highlights), for inspection.
    pub specular_holes: Option<Plane>,
}

impl Example {
    /// Fills C inside `holes` (A/A*'s highlights in B's frame) smoothly from its
    /// surroundings (DESIGN.md "Specular masking": not taken from the ratio).
    pub fn with_holes(mut self, holes: Option<Plane>) -> Example {
        if let Some(h) = &holes {
            if h.data().iter().any(|v| *v > 0.01) {
                self.map = timings::stage("map fill in A's holes", || membrane_fill(&self.map, h));
            }
        }
        self.specular_holes = holes;
        self
    }

    /// C and S from warped A, A* (working space, B's frame), which the example keeps.
    pub fn in_target(frame: &TargetFrame, a_w: Image, as_w: Image, params: &Params) -> Example {
        let face = &frame.masks.face;
        let map = timings::stage("cosmetic map", || cosmetic_map(&a_w, &as_w, face, &params.map));
        let illumination = timings::stage("illumination ratio", || {
            illumination_ratio(&frame.b, &a_w, face, params.illumination_sigma * frame.iod)
        });
        Example {
            map,
            after: as_w.clone(),
            illumination,
            before_warped: a_w,
            after_warped: as_w,
            specular_holes: None,
        }
    }

    /// Mix and match (paper §4): per-pixel blend of examples with weights that sum to 1
    /// where any is positive. C and the lit paint a*·S are blended (both enter Eq. 1 and
    /// the corrected Eq. 3 linearly), so a region weighted 1 gets exactly its own
    /// example's C and paint. Outside every weight the first example is used.
    pub fn blend(examples: &[(&Example, &Plane)]) -> Example {
        let first = examples[0].0;
        let n = first.map.len();
        let mut out = Example {
            map: first.map.clone(),
            after: first.after.clone(),
            illumination: Plane::filled(first.map.width(), first.map.height(), 1.0),
            before_warped: first.before_warped.clone(),
            after_warped: first.after_warped.clone(),
            specular_holes: None,
        };
        for i in 0..n {
            let total: f32 = examples.iter().map(|(_, w)| w.data()[i]).sum();
            if total <= 0.0 {
                let s = first.illumination.data()[i];
                out.after.pixels_mut()[i] = first.after.pixels()[i].map(|v| v * s);
                continue;
            }
            let (mut c, mut p, mut a, mut s) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 3], [0.0f32; 3]);
            for (ex, w) in examples {
                let k = w.data()[i] / total;
                if k == 0.0 {
                    continue;
                }
                let sv = ex.illumination.data()[i];
                for ch in 0..3 {
                    c[ch] += k * ex.map.pixels()[i][ch];
                    p[ch] += k * ex.after.pixels()[i][ch] * sv;
                    a[ch] += k * ex.before_warped.pixels()[i][ch];
                    s[ch] += k * ex.after_warped.pixels()[i][ch];
                }
            }
            out.map.pixels_mut()[i] = c;
            out.after.pixels_mut()[i] = p;
            out.before_warped.pixels_mut()[i] = a;
            out.after_warped.pixels_mut()[i] = s;
        }
        out
    }
}

/// B* when A and A* are already in B's geometry (no warp). Region masks come from
/// `target_landmarks` when given; without them the whole frame is skin.
pub fn transfer_aligned(
    before: &Image,
    after: &Image,
    target: &Image,
    target_landmarks: Option<&Landmarks>,
    params: &Params,
) -> Result<Image> {
    Staged::aligned(before, after, target, target_landmarks, params)?.finish(params)
}

/// A transfer with everything that does not depend on the per-region amount, texture
/// and cover (or the appearance solver) done once: pre-processing, warps, region masks,
/// the cosmetic map C and illumination ratio S (paper §3.1–3.2). [`Staged::finish`]
/// then runs only Eq. 1, the corrected Eq. 3 and Eq. 2 (paper §3.3), so an interactive
/// host can re-render a slider change without redoing the rest. [`transfer`] and
/// [`transfer_aligned`] are exactly `stage` then `finish`.
#[derive(Clone, Debug)]
pub struct Staged {
    /// B as given (colour space, alpha, attributes restored at the end).
    original: Image,
    /// B in the working space, pre-processed.
    b: Image,
    masks: RegionMasks,
    /// The masks' per-region weights ([`RegionMasks::weights`]).
    weights: [Plane; 3],
    iod: f32,
    prepared: Option<Prepared>,
    example: Example,
    gain: [f32; 3],
    /// Fall-back notes of A's and A*'s pre-processing ([`Detailed::notes`]).
    notes: Vec<String>,
    /// The parameters the staging depended on ([`staging_params`]).
    staged_with: Params,
    /// Appearance solves kept for re-renders after a texture change
    /// ([`Staged::remember_solves`]); shared by clones.
    memo: Option<std::sync::Arc<SolveMemo>>,
}

/// The part of `params` a [`Staged`] transfer depends on: everything but the per-region
/// amount/texture/cover and the appearance solver (those are applied by
/// [`Staged::finish`]).
pub fn staging_params(params: &Params) -> Params {
    let d = Params::default();
    Params { skin: d.skin, eyes: d.eyes, lips: d.lips, appearance: d.appearance, ..params.clone() }
}

impl Staged {
    /// Stages a landmark-driven transfer ([`transfer`]): A and A* warped into B's frame.
    pub fn warped(before: &Face, after: &Face, target: &Face, params: &Params) -> Result<Staged> {
        Self::warped_with_trimaps(before, after, target, params, &Trimaps::default())
    }

    /// [`Staged::warped`] with user trimaps for the brow/lash matting.
    pub fn warped_with_trimaps(
        before: &Face,
        after: &Face,
        target: &Face,
        params: &Params,
        trimaps: &Trimaps,
    ) -> Result<Staged> {
        Self::warped_with_meshes(before, after, target, params, trimaps, None)
    }

    /// [`Staged::warped_with_trimaps`] with, when `dense` is given, the warp A→B driven
    /// by the faces' dense meshes ([`crate::dense_mesh`]) instead of the 68 landmarks
    /// (which still make the masks and the pre-processing).
    pub fn warped_with_meshes(
        before: &Face,
        after: &Face,
        target: &Face,
        params: &Params,
        trimaps: &Trimaps,
        dense: Option<&DenseMeshes>,
    ) -> Result<Staged> {
        params.validate()?;
        // A/A*'s pre-processing and B's masks and pre-processing are independent: on
        // two threads (each stage is a pure function of its inputs, so the same result).
        let (example, target_frame) = timings::join(
            || PreparedExample::new(before, after, params, trimaps),
            || TargetFrame::with_trimap(target, params, trimaps.target.as_ref()),
        );
        Self::from_prepared(&example?, target_frame?, target, params, dense)
    }

    /// Stages a transfer from an example pair prepared once ([`PreparedExample`]) onto
    /// B's frame (`target` is the face `frame` was made from): the warp, the map and its
    /// holes. A batch prepares the pair once and stages every frame with it.
    pub fn from_prepared(
        example: &PreparedExample,
        target_frame: TargetFrame<'_>,
        target: &Face,
        params: &Params,
        dense: Option<&DenseMeshes>,
    ) -> Result<Staged> {
        let pair = &example.pair;
        let (w, h) = target_frame.b.dimensions();
        // The warp's triangulation and the three point sets it maps between.
        let (tris, points_b, points_a, points_as) = match dense {
            None => (
                crate::mesh::triangles(),
                target_frame.mesh.points.clone(),
                example.mesh_a.points.clone(),
                example.mesh_as.points.clone(),
            ),
            Some(d) => {
                let m = |pts: &[glam::Vec2], lm: &Landmarks, what: &str| {
                    DenseMesh::new(pts, lm, Path::new(what)).map(|m| m.points)
                };
                (
                    crate::dense_mesh::triangles(),
                    m(&d.target, &target.landmarks, "target dense mesh (B)")?,
                    m(&d.before, &example.before_landmarks, "before dense mesh (A)")?,
                    m(&d.after, &example.after_landmarks, "after dense mesh (A*)")?,
                )
            }
        };
        let (warp_a, warp_as, a_w, as_w) = timings::stage("warp A, A*", || {
            let warp_a = Warp::with_triangles(tris, &points_b, &points_a, w, h);
            let warp_as = Warp::with_triangles(tris, &points_b, &points_as, w, h);
            let a_w = warp_a.apply(&pair.before.image, params.interpolation);
            let as_w = warp_as.apply(&pair.after.image, params.interpolation);
            (warp_a, warp_as, a_w, as_w)
        });
        // A's and A*'s highlights and A's features in B's frame: the map is filled there.
        let holes = pair.holes(&warp_a, &warp_as);
        let mapped = Example::in_target(&target_frame, a_w, as_w, params).with_holes(holes);
        let mut staged = Staged::from_frame(target_frame, mapped, params);
        staged.gain = pair.gain;
        staged.notes = pair.before.notes.iter().chain(&pair.after.notes).cloned().collect();
        Ok(staged)
    }

    /// Stages a pre-aligned transfer ([`transfer_aligned`]): no warp, no pre-processing.
    pub fn aligned(
        before: &Image,
        after: &Image,
        target: &Image,
        target_landmarks: Option<&Landmarks>,
        params: &Params,
    ) -> Result<Staged> {
        params.validate()?;
        for (img, name) in [(before, A_NAME), (after, ASTAR_NAME)] {
            if img.dimensions() != target.dimensions() {
                return Err(Error::pixels(
                    name,
                    format!(
                        "is {}x{} but the target is {}x{}: pre-aligned examples must match the target's size",
                        img.width(),
                        img.height(),
                        target.width(),
                        target.height()
                    ),
                ));
            }
            check_pixels(img, name)?;
        }
        check_pixels(target, B_NAME)?;
        check_size(target, B_NAME, &Limits::default())?;
        let ws = params.working_space;
        let (a, a_star, b) = (converted(before, ws), converted(after, ws), converted(target, ws));
        let (w, h) = b.dimensions();
        let (masks, iod) = match target_landmarks {
            Some(lm) => {
                let mesh = FaceMesh::new(lm, Path::new("target landmarks (B)"))?;
                let coverage = Warp::new(&mesh.points, &mesh.points, w, h).coverage();
                (region_masks(&mesh.points, &coverage, lm.iod()), lm.iod())
            }
            None => {
                let ones = Plane::filled(w, h, 1.0);
                let zeros = Plane::zeros(w, h);
                let masks = RegionMasks {
                    face: ones.clone(),
                    skin: ones,
                    eyes: zeros.clone(),
                    lips: zeros.clone(),
                    brows: zeros.clone(),
                    excluded: zeros,
                };
                // Without landmarks, take a face about a third of the frame wide.
                (masks, (w.min(h) as f32) / 6.0)
            }
        };
        let map = cosmetic_map(&a, &a_star, &masks.face, &params.map);
        let illumination = illumination_ratio(&b, &a, &masks.face, params.illumination_sigma * iod);
        let example = Example {
            map,
            after: a_star.clone(),
            illumination,
            before_warped: a,
            after_warped: a_star,
            specular_holes: None,
        };
        Ok(Staged {
            original: target.clone(),
            b,
            weights: masks.weights(),
            masks,
            iod,
            prepared: None,
            example,
            gain: [1.0; 3],
            notes: Vec::new(),
            staged_with: staging_params(params),
            memo: None,
        })
    }

    /// Stages B wearing a style ([`crate::style::Style::apply`]): the canonical A and A*
    /// warped into B's frame over the same triangulation (DESIGN.md "Warp").
    pub fn styled(style: &crate::style::Style, target: &Face, params: &Params) -> Result<Staged> {
        let frame = TargetFrame::new(target, params)?;
        let (w, h) = frame.b.dimensions();
        let warp = Warp::new(&frame.mesh.points, &style.points, w, h);
        let ws = params.working_space;
        let a_w = warp.apply(&in_space(&style.before, ws), params.interpolation);
        let as_w = warp.apply(&in_space(&style.after, ws), params.interpolation);
        let example = Example::in_target(&frame, a_w, as_w, params);
        Ok(Staged::from_frame(frame, example, params))
    }

    /// A staged transfer from B's prepared frame and one example in it.
    pub fn from_frame(frame: TargetFrame, example: Example, params: &Params) -> Staged {
        Staged {
            original: frame.original.clone(),
            b: frame.b,
            weights: frame.masks.weights(),
            masks: frame.masks,
            iod: frame.iod,
            prepared: Some(frame.prepared),
            example,
            gain: [1.0; 3],
            notes: Vec::new(),
            staged_with: staging_params(params),
            memo: None,
        }
    }

    /// Whether `params` differ from the staging ones only in what [`Staged::finish`]
    /// applies (per-region amount, texture, cover; the appearance solver).
    pub fn accepts(&self, params: &Params) -> bool {
        staging_params(params) == self.staged_with
    }

    /// Keeps the appearance solves of later [`Staged::finish`] calls, so that a
    /// texture (β) change re-renders by linearity instead of a new solve
    /// ([`SolveMemo`]; for interactive hosts: it holds up to five images more).
    pub fn remember_solves(&mut self) {
        self.memo = Some(std::sync::Arc::new(SolveMemo::default()));
    }

    /// Solves ahead, into the memo of [`Staged::remember_solves`], the direction of each
    /// region's texture slider at `params`' amount and cover. Eq. 2's target is linear in
    /// each region's (1 − β) ([`apply`]), so a later [`Staged::finish`] that moves one
    /// region's β away from these `params` reuses that region's direction instead of
    /// solving ([`SolveMemo`]; issue 6: the first step of a texture drag). For
    /// interactive hosts, in the background after a render. Regions without make-up are
    /// skipped; `cancel` is read between regions. Returns how many directions it solved
    /// (0 without a memo, or with another appearance mode than the screened solve).
    pub fn learn_texture_directions(&self, params: &Params, cancel: &AtomicBool) -> Result<usize> {
        self.check(params)?;
        let (Some(memo), Appearance::Screened { scale, solver }) = (self.memo.as_deref(), params.appearance)
        else {
            return Ok(0);
        };
        let lambda = screened_lambda(scale, self.iod);
        let (w, h) = self.b.dimensions();
        let mut solved = 0;
        for r in 0..3 {
            if cancel.load(Ordering::Relaxed) {
                break;
            }
            // Region r's slider at β = 0, the others at 1: g − b*₁ is r's direction.
            let mut q = params.clone();
            let mut regions = [&mut q.skin, &mut q.eyes, &mut q.lips];
            if regions[r].amount <= 0.0 {
                continue;
            }
            for (k, region) in regions.iter_mut().enumerate() {
                region.texture = if k == r { 0.0 } else { 1.0 };
            }
            let (fields, t) = fields_and_targets(&self.b, &self.example, &self.weights, &q, true);
            let g = t.texture.as_ref().expect("asked for");
            if memo.learn(&t.colour, g, &unknowns(&fields.amount, w, h), lambda, solver)?
                == Route::NewDirection
            {
                solved += 1;
            }
        }
        Ok(solved)
    }

    /// B* for `params` (Eq. 1, corrected Eq. 3, Eq. 2 and B's features, highlights and
    /// hair put back). Fails when `params` needs a different staging ([`Staged::accepts`]).
    pub fn finish(&self, params: &Params) -> Result<Image> {
        self.check(params)?;
        finish_image(
            &self.b,
            &self.example,
            &self.weights,
            &self.original,
            self.iod,
            params,
            self.prepared.as_ref(),
            self.memo.as_deref(),
        )
        .map(|(image, _)| image)
    }

    /// [`Staged::finish`] with the intermediate images.
    pub fn finish_detailed(&self, params: &Params) -> Result<Detailed> {
        self.check(params)?;
        let mut d = finish_with(
            &self.b,
            Cow::Borrowed(&self.example),
            self.masks.clone(),
            &self.original,
            self.iod,
            params,
            self.prepared.as_ref(),
        )?;
        d.gain = self.gain;
        d.notes.splice(0..0, self.notes.iter().cloned());
        Ok(d)
    }

    /// About how many bytes this holds (for bounding a cache of staged transfers).
    pub fn approx_bytes(&self) -> usize {
        let img =
            |i: &Image| i.len() * std::mem::size_of::<[f32; 3]>() + i.alpha().map_or(0, |a| a.len() * 4);
        let plane = |p: &Plane| p.data().len() * 4;
        let m = &self.masks;
        let e = &self.example;
        let prepared = self.prepared.as_ref().map_or(0, |p| {
            img(&p.image)
                + p.specular.as_ref().map_or(0, |s| {
                    plane(&s.mask) + img(&s.diffuse) + img(&s.specular) + img(&s.local_diffuse)
                })
                + p.features.as_ref().map_or(0, |f| 7 * plane(&f.melanin))
                + p.hair.as_ref().map_or(0, |h| plane(&h.alpha) + img(&h.foreground) + img(&h.background))
                + p.hair_composite.as_ref().map_or(0, |c| c.approx_bytes())
                + p.masks.as_ref().map_or(0, |_| 6 * plane(&m.face))
        });
        img(&self.original)
            + img(&self.b)
            + [&m.face, &m.skin, &m.eyes, &m.lips, &m.brows, &m.excluded]
                .iter()
                .map(|p| plane(p))
                .sum::<usize>()
            + img(&e.map)
            + img(&e.after)
            + plane(&e.illumination)
            + img(&e.before_warped)
            + img(&e.after_warped)
            + e.specular_holes.as_ref().map_or(0, plane)
            + prepared
            + self.memo.as_ref().map_or(0, |m| m.approx_bytes())
    }

    fn check(&self, params: &Params) -> Result<()> {
        params.validate()?;
        if !self.accepts(params) {
            return Err(Error::parameter(
                "these parameters change the pre-processing, warp or map: stage the transfer again",
            ));
        }
        Ok(())
    }
}

/// The downstream steps shared by every entry point, with the intermediate images (an
/// owned example's move into the result, a borrowed one's are copied).
fn finish_with(
    b: &Image,
    example: Cow<'_, Example>,
    masks: RegionMasks,
    original: &Image,
    iod: f32,
    params: &Params,
    prepared: Option<&Prepared>,
) -> Result<Detailed> {
    let (image, amount) = finish_image(b, &example, &masks.weights(), original, iod, params, prepared, None)?;
    let (map, before_warped, after_warped, specular_examples) = match example {
        Cow::Owned(e) => (e.map, e.before_warped, e.after_warped, e.specular_holes),
        Cow::Borrowed(e) => {
            (e.map.clone(), e.before_warped.clone(), e.after_warped.clone(), e.specular_holes.clone())
        }
    };
    Ok(Detailed {
        image,
        map,
        masks,
        before_warped,
        after_warped,
        amount,
        specular_examples,
        specular_target: prepared.and_then(|p| p.specular.as_ref().map(|s| s.mask.clone())),
        hair_alpha: prepared.and_then(|p| p.hair.as_ref().map(|m| m.alpha.clone())),
        features_target: prepared.and_then(|p| p.feature_layer.as_ref().map(|l| l.spots().clone())),
        melanin: prepared.and_then(|p| p.features.as_ref().map(|f| f.melanin.clone())),
        hemoglobin: prepared.and_then(|p| p.features.as_ref().map(|f| f.hemoglobin.clone())),
        gain: [1.0; 3],
        notes: prepared.map(|p| p.notes.clone()).unwrap_or_default(),
    })
}

/// The downstream steps shared by every entry point: fields from the masks, Eq. 1 and
/// the corrected Eq. 3, the appearance correction (Eq. 2), back to B's space. Returns
/// B* and the per-pixel amount γ.
#[allow(clippy::too_many_arguments)] // one argument per field of `Staged` it reads
fn finish_image(
    b: &Image,
    example: &Example,
    weights: &[Plane; 3],
    original: &Image,
    iod: f32,
    params: &Params,
    prepared: Option<&Prepared>,
    memo: Option<&SolveMemo>,
) -> Result<(Image, Plane)> {
    let (w, h) = b.dimensions();
    let fields = timings::stage("region fields", || Fields::blend(weights, &params.regions()));
    let any = fields.amount.data().iter().any(|g| *g > 0.0);
    // With β = 1 wherever there is make-up, g = b*₁ and the solve would return b*₁.
    let texture_swap =
        fields.texture.data().iter().zip(fields.amount.data()).any(|(b, g)| *g > 0.0 && *b != 1.0);
    let solve = any
        && match params.appearance {
            Appearance::Off => false,
            Appearance::Screened { .. } => texture_swap,
            Appearance::PaperGaussSeidel { .. } => true,
        };
    // C low-passed on the skin: A's own skin texture is not make-up (src/transfer.rs).
    let map = match params.map.skin_smoothing {
        s if s > 0.0 && any => Cow::Owned(timings::stage("map smoothing on skin", || {
            crate::transfer::smooth_on_skin(&example.map, &weights[0], s * iod)
        })),
        _ => Cow::Borrowed(&example.map),
    };
    let t = timings::stage("amount and cover (Eq. 1, 3)", || {
        apply(b, &map, &example.after, &example.illumination, &fields, solve)
    });
    let solved = match (&t.texture, params.appearance) {
        (Some(texture), Appearance::Screened { scale, solver }) => {
            Some(timings::stage("appearance solve (Eq. 2)", || {
                let lambda = screened_lambda(scale, iod);
                let unknown = unknowns(&fields.amount, w, h);
                match memo {
                    Some(m) => m.solve(&t.colour, texture, &unknown, lambda, solver).map(|(x, _)| x),
                    None => solve_correction(&t.colour, texture, &unknown, lambda, solver),
                }
            })?)
        }
        (Some(texture), Appearance::PaperGaussSeidel { iterations }) => {
            Some(timings::stage("appearance solve (Gauss-Seidel)", || {
                let unknown = unknowns(&fields.amount, w, h);
                solve_rgb(&t.colour, texture, &unknown, 0.0, Solver::GaussSeidel { iterations })
            })?)
        }
        _ => None,
    };
    let mut result = match solved {
        Some(mut x) => {
            no_new_negatives(&mut x, &t.colour);
            x
        }
        None => t.colour,
    };
    result.space = b.space;
    if let Some(p) = prepared {
        result =
            timings::stage("B's features, highlights, hair back", || finish_target(result, p, &params.prep));
    }
    let mut out = timings::stage("to B's space", || into_space(result, original.space));
    // Every pixel without make-up is B's own value, bit for bit.
    out.pixels_mut()
        .par_iter_mut()
        .zip(fields.amount.data().par_iter())
        .zip(original.pixels().par_iter())
        .for_each(|((px, g), o)| {
            if *g <= 0.0 {
                *px = *o;
            }
        });
    out.set_alpha(original.alpha().map(|a| a.to_vec()))?;
    out.attributes = original.attributes.clone();
    out.windows = original.windows;
    Ok((out, fields.amount))
}

/// Floors the appearance correction's result at `min(0, Eq. 1 result)` per sample: Eq. 2
/// moves texture (gradients), and next to strong edges (lashes, the lip line, hair at the
/// face border) a β far from 1 can overshoot below zero, light that no surface sends. A
/// sample that Eq. 1 left negative (a negative plate value) is floored at that value.
fn no_new_negatives(x: &mut Image, eq1: &Image) {
    x.pixels_mut().par_iter_mut().zip(eq1.pixels().par_iter()).for_each(|(p, e)| {
        for c in 0..3 {
            p[c] = p[c].max(e[c].min(0.0));
        }
    });
}

/// λ of the screened Poisson correction (DESIGN.md "Mapping and appearance") for a detail
/// scale S in inter-ocular distances: λ = 1/(S·IOD)² (README `--texture-scale`).
fn screened_lambda(scale: f32, iod: f32) -> f32 {
    1.0 / (scale * iod).powi(2)
}

/// The per-pixel fields of `params`' regions and Eq. 1 / corrected Eq. 3 with Eq. 2's
/// target when `with_texture` ([`apply`]).
fn fields_and_targets(
    b: &Image,
    example: &Example,
    weights: &[Plane; 3],
    params: &Params,
    with_texture: bool,
) -> (Fields, crate::transfer::Transferred) {
    let fields = Fields::blend(weights, &params.regions());
    let t = apply(b, &example.map, &example.after, &example.illumination, &fields, with_texture);
    (fields, t)
}

/// The appearance correction's unknowns: every pixel with make-up (γ > 0).
fn unknowns(amount: &Plane, w: usize, h: usize) -> Plane {
    Plane::from_vec(w, h, amount.data().par_iter().map(|g| (*g > 0.0) as u8 as f32).collect()).expect("size")
}

/// Solves the three channels of the paper's Gauss–Seidel mode in parallel, from the
/// Eq. 1 image (`colour`, the default start), as in the paper (the screened solves go
/// through [`solve_correction`]).
fn solve_rgb(colour: &Image, texture: &Image, unknown: &Plane, lambda: f32, solver: Solver) -> Result<Image> {
    solve_screened_rgb(colour, texture, unknown, lambda, solver, None).map(|(x, _)| x)
}
