//! The one place where the effect calls the core: [`process`] takes the images and
//! landmarks the render action gathered (unpremultiplied, scene-linear, in the
//! Source's pixel grid) and returns B*.
//!
//! Everything host-shaped (clips, premultiplication, masks, render windows, render
//! scale) is done before and after this function, in [`crate::pixels`] and
//! [`crate::effect`], so adapting to the core's pipeline API touches only this file.

use crate::params::Values;
use cosmetic::landmarks::Landmarks;
use cosmetic::{Error, Image, Result};

/// A face image with its 68 landmarks, in that image's own pixel frame.
#[derive(Clone, Debug)]
pub struct Face {
    pub image: Image,
    pub landmarks: Landmarks,
}

/// Where the example (A, A*) comes from.
#[derive(Clone, Debug)]
pub enum Example {
    /// Before/After already in the Source's geometry (same size as the Source);
    /// Source landmarks, when given, drive the region masks.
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

/// Computes B* (same size as `inputs.source`, unpremultiplied RGB).
///
/// **Interim**: the core's `pipeline` module (`transfer`, `transfer_aligned`) is not in
/// this build yet. Until it is, pre-aligned inputs get the paper's Eq. 1 alone —
/// `b* = b · (γ (C − 1) + 1)`, `C = (a* + ε)/(a + ε)` per channel, with the skin amount
/// as γ everywhere (no region masks, texture, cover, specular or feature handling) —
/// and landmark-driven inputs are refused with a message saying so.
pub fn process(inputs: &Inputs) -> Result<Image> {
    match &inputs.example {
        Example::Aligned { before, after, .. } => {
            ratio_transfer(&inputs.source, before, after, inputs.params.skin.amount)
        }
        Example::Warped { .. } => Err(Error::parameter(
            "landmark-driven transfer needs the core pipeline, which this build of CosmeticTransfer \
             does not have yet: tick Pre-aligned and give Before/After in the Source's geometry",
        )),
    }
}

/// Paper Eq. 1 on aligned images (the interim stand-in, see [`process`]).
fn ratio_transfer(b: &Image, a: &Image, a_star: &Image, gamma: f32) -> Result<Image> {
    if a.dimensions() != b.dimensions() || a_star.dimensions() != b.dimensions() {
        return Err(Error::parameter(format!(
            "pre-aligned Before ({}x{}) and After ({}x{}) must match the Source ({}x{})",
            a.width(),
            a.height(),
            a_star.width(),
            a_star.height(),
            b.width(),
            b.height()
        )));
    }
    // ε: a small fraction of the example's mean luminance, so dark pixels cannot blow
    // the ratio up (DESIGN.md "Mapping").
    let n = a.len().max(1) as f64;
    let mean = a.pixels().iter().map(|p| cosmetic::colour::luminance(*p) as f64).sum::<f64>() / n;
    let eps = (0.02 * mean).max(1e-4) as f32;
    let mut out = b.clone();
    for ((o, pa), ps) in out.pixels_mut().iter_mut().zip(a.pixels()).zip(a_star.pixels()) {
        for c in 0..3 {
            let ratio = ((ps[c].max(0.0) + eps) / (pa[c].max(0.0) + eps)).clamp(0.125, 8.0);
            o[c] *= gamma * (ratio - 1.0) + 1.0;
        }
    }
    Ok(out)
}
