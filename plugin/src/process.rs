//! The one place where the effect calls the core: [`process`] takes the images and
//! landmarks the render action gathered (unpremultiplied, scene-linear, in the
//! Source's pixel grid) and returns B*.
//!
//! Everything host-shaped (clips, premultiplication, masks, render windows, render
//! scale) is done before and after this function, in [`crate::pixels`] and
//! [`crate::effect`], so the core's pipeline API is met only in this file. The
//! parameter-independent part of the transfer is staged once per input and kept in
//! the instance's [`StageCache`]; each render then only finishes it
//! ([`cosmetic::pipeline::Staged`]), which gives the same pixels as a fresh transfer.

use crate::cache::{Digest, Key, StageCache};
use crate::params::{Region, Values};
use cosmetic::landmarks::Landmarks;
use cosmetic::pipeline::{Appearance, Params, Staged};
use cosmetic::poisson::Solver;
use cosmetic::style::Style;
use cosmetic::transfer::RegionParams;
use cosmetic::{Image, Result};
use std::sync::Arc;

pub use cosmetic::pipeline::Face;

/// Where the example (A, A*) comes from.
#[derive(Clone, Debug)]
pub enum Example {
    /// Before/After already in the Source's geometry (same size as the Source);
    /// Source landmarks, when given, drive the region masks (without them the whole
    /// frame counts as skin).
    Aligned { before: Image, after: Image, source_landmarks: Option<Landmarks> },
    /// Before/After with their own landmarks, warped into the Source's frame.
    Warped { before: Face, after: Face, source_landmarks: Landmarks },
    /// A style file (`style extract`) instead of Before/After; `id` is the digest of
    /// the file's identity ([`crate::cache::StyleId::digest`]).
    Styled { style: Arc<Style>, id: u64, source_landmarks: Landmarks },
}

/// What one render hands to the core.
#[derive(Clone, Debug)]
pub struct Inputs {
    /// B: unpremultiplied RGB (alpha attached when the clip has one).
    pub source: Image,
    pub example: Example,
    pub params: Values,
}

/// The core's parameters for the effect's values: the controls the effect exposes,
/// everything else at the CLI's defaults (src/cli/transfer.rs `LookArgs`: multigrid to
/// a relative residual of 1e-5 in at most 100 cycles), so that a render equals
/// `cosmetic transfer` with the same flags. `specularSensitivity` 0 turns the specular
/// masking off.
pub fn core_params(v: &Values) -> Params {
    let r = |g: &Region| RegionParams { amount: g.amount, texture: g.texture, cover: g.cover };
    let prep = cosmetic::prepare::PrepParams {
        specular: (v.specular_sensitivity > 0.0).then_some(v.specular_sensitivity),
        keep_features: v.keep_features,
        ..Default::default()
    };
    let appearance =
        Appearance::Screened { scale: cosmetic::pipeline::DEFAULT_TEXTURE_SCALE, solver: Solver::default() };
    Params { skin: r(&v.skin), eyes: r(&v.eyes), lips: r(&v.lips), prep, appearance, ..Default::default() }
}

/// A digest of everything the staging reads (not the parameters: [`Key`] adds those).
fn digest(inputs: &Inputs) -> u64 {
    let mut d = Digest::default();
    d.image(&inputs.source);
    match &inputs.example {
        Example::Aligned { before, after, source_landmarks } => {
            d.u64(1).image(before).image(after).landmarks(source_landmarks.as_ref())
        }
        Example::Warped { before, after, source_landmarks } => d
            .u64(2)
            .image(&before.image)
            .landmarks(Some(&before.landmarks))
            .image(&after.image)
            .landmarks(Some(&after.landmarks))
            .landmarks(Some(source_landmarks)),
        Example::Styled { id, source_landmarks, .. } => d.u64(3).u64(*id).landmarks(Some(source_landmarks)),
    };
    d.finish()
}

/// Stages the transfer of `inputs` with `params` (the slow, parameter-independent part).
/// The staging remembers its appearance solves, so a texture slider drag re-renders by
/// linearity after its first step (`cosmetic::poisson::SolveMemo`).
pub fn stage(inputs: &Inputs, params: &Params) -> Result<Staged> {
    let target = |lm: &Landmarks| Face { image: inputs.source.clone(), landmarks: lm.clone() };
    let mut staged = match &inputs.example {
        Example::Aligned { before, after, source_landmarks } => {
            Staged::aligned(before, after, &inputs.source, source_landmarks.as_ref(), params)
        }
        Example::Warped { before, after, source_landmarks } => {
            Staged::warped(before, after, &target(source_landmarks), params)
        }
        Example::Styled { style, source_landmarks, .. } => {
            Staged::styled(style, &target(source_landmarks), params)
        }
    }?;
    staged.remember_solves();
    Ok(staged)
}

/// Computes B* (same size as `inputs.source`, unpremultiplied RGB) with the core's
/// pipeline, reusing `cache`'s staging of the same inputs when there is one.
pub fn process(inputs: &Inputs, cache: &StageCache) -> Result<Image> {
    let params = core_params(&inputs.params);
    let key = Key::new(digest(inputs), &params);
    let staged = cache.get_or_stage(key, || stage(inputs, &params))?;
    staged.finish(&params)
}
