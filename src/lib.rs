//! `cosmetic`: example-based cosmetic transfer (Tong, Tang, Brown, Xu, Pacific
//! Graphics 2007) in scene-linear float.
//!
//! From A (before make-up), A* (after) and a target B, the pipeline computes B*
//! wearing A's make-up while B keeps what is B's. Stages mirror the paper
//! (DESIGN.md): [`landmarks`] → [`warp`] (A, A* into B's frame; B is never
//! resampled) → [`masks`] → [`transfer`] (cosmetic map, amount γ, cover ζ) →
//! [`poisson`] (appearance correction, texture β) → [`pipeline`] which ties them.
#![forbid(unsafe_code)]

pub mod colour;
pub mod error;
pub mod exposure;
pub mod filter;
pub mod image;
pub mod inpaint;
pub mod landmarks;
pub mod matting;
pub mod skin;
pub mod specular;

pub use error::{Error, Result};
pub use image::{Image, Plane};
