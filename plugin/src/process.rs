//! The one place where the effect calls the core: [`process`] takes the images and
//! landmarks the render action gathered (unpremultiplied, scene-linear, in the
//! Source's pixel grid) and returns B*.
//!
//! Everything host-shaped (clips, premultiplication, masks, render windows, render
//! scale) is done before and after this function, in [`crate::pixels`] and
//! [`crate::effect`], so the core's pipeline API is met only in this file.

use crate::params::{Region, Values};
use cosmetic::landmarks::Landmarks;
use cosmetic::pipeline::{transfer, transfer_aligned, Params};
use cosmetic::transfer::RegionParams;
use cosmetic::{Image, Result};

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
}

/// What one render hands to the core.
#[derive(Clone, Debug)]
pub struct Inputs {
    /// B: unpremultiplied RGB (alpha attached when the clip has one).
    pub source: Image,
    pub example: Example,
    pub params: Values,
}

/// The core's parameters for the effect's values (`specularSensitivity` 0 turns the
/// specular masking off).
pub fn core_params(v: &Values) -> Params {
    let r = |g: &Region| RegionParams { amount: g.amount, texture: g.texture, cover: g.cover };
    let prep = cosmetic::prepare::PrepParams {
        specular: (v.specular_sensitivity > 0.0).then_some(v.specular_sensitivity),
        keep_features: v.keep_features,
        ..Default::default()
    };
    Params { skin: r(&v.skin), eyes: r(&v.eyes), lips: r(&v.lips), prep, ..Default::default() }
}

/// Computes B* (same size as `inputs.source`, unpremultiplied RGB) with the core's
/// pipeline: [`transfer_aligned`] for pre-aligned examples, [`transfer`] (warp A and
/// A* into B's frame by their landmarks) otherwise.
pub fn process(inputs: &Inputs) -> Result<Image> {
    let params = core_params(&inputs.params);
    match &inputs.example {
        Example::Aligned { before, after, source_landmarks } => {
            transfer_aligned(before, after, &inputs.source, source_landmarks.as_ref(), &params)
        }
        Example::Warped { before, after, source_landmarks } => {
            let target = Face { image: inputs.source.clone(), landmarks: source_landmarks.clone() };
            transfer(before, after, &target, &params)
        }
    }
}
