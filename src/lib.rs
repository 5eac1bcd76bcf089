//! `cosmetic`: example-based cosmetic transfer (Tong, Tang, Brown, Xu, Pacific
//! Graphics 2007) in scene-linear float.
//!
//! From A (before make-up), A* (after) and a target B, the pipeline computes B*
//! wearing A's make-up while B keeps what is B's. Stages mirror the paper
//! (DESIGN.md): [`landmarks`] → [`warp`] (A, A* into B's frame; B is never
//! resampled) → [`masks`] → [`transfer`] (cosmetic map, amount γ, cover ζ) →
//! [`poisson`] (appearance correction, texture β) → [`pipeline`] which ties them.
#![forbid(unsafe_code)]
// Pixel loops index several parallel buffers by the same index; iterator chains
// over four zipped slices read worse than the index.
#![allow(clippy::needless_range_loop)]

pub mod budget;
pub mod cli;
pub mod colour;
pub mod compare;
pub mod dense_mesh;
#[cfg(feature = "detect")]
pub mod detect;
pub mod error;
pub mod exposure;
pub mod face_box;
pub mod feature_layer;
pub mod filter;
pub mod image;
pub mod inpaint;
pub mod io;
pub mod landmarks;
pub mod limits;
pub mod masks;
pub mod matting;
pub mod mesh;
pub mod pipeline;
pub mod poisson;
pub mod prepare;
pub mod preset;
pub mod sequence;
pub mod sheet;
pub mod sheet_index;
mod simd;
pub mod skin;
pub mod specular;
pub mod style;
pub mod synth;
pub mod timings;
pub mod transfer;
pub mod warp;

pub use error::{Error, Result};
pub use image::{Image, Plane};

/// Strategies shared by the modules' property tests.
#[cfg(test)]
pub(crate) mod test_support {
    use proptest::prelude::*;

    /// Uniform f32 in [lo, hi] from an integer (proptest 1.12's f32 range sampler can
    /// trip its own assertion `self.low - result < initial.step`).
    pub fn uniform_f32(lo: f32, hi: f32) -> impl Strategy<Value = f32> {
        (0u32..=1 << 24).prop_map(move |u| lo + (hi - lo) * (u as f32 / (1u32 << 24) as f32))
    }
}
