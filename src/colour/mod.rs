//! Colour spaces and conversions (DESIGN.md "Pixels and colour").
//!
//! Built-in spaces need no OCIO: `srgb` (IEC 61966-2-1 EOTF, Rec.709 primaries),
//! `lin_rec709`, `acescg` (AP1, S-2014-004), `aces2065-1` (AP0, SMPTE ST 2065-1) and
//! `raw` (data, never converted). Matrices are derived from the published primaries
//! and white points in `f64` with a Bradford chromatic adaptation between D65 and the
//! ACES white, and applied in `f32`. `ocio/configs/cosmetic.ocio` describes exactly
//! these spaces so both paths give the same numbers.

pub mod ciede2000;
mod matrices;
#[cfg(feature = "ocio")]
pub mod ocio;

use std::borrow::Cow;

/// Attribute naming the colour space of an image's pixels: with OCIO the config's space
/// read from or written in; without, the built-in space of an EXR written in a
/// non-linear space (`--output-space srgb`), which an EXR reader would otherwise take
/// for linear light.
pub const SPACE_ATTRIBUTE: &str = "cosmetic/colour_space";

use crate::error::{Error, Result};
use crate::image::Image;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

pub use matrices::{bradford, rgb_to_xyz, Chromaticities};

/// A colour space the pipeline knows without OCIO.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ColourSpace {
    /// sRGB-encoded, Rec.709 primaries, D65.
    Srgb,
    /// Scene-linear Rec.709 primaries, D65 (the default working space).
    LinRec709,
    /// Scene-linear ACES AP1 primaries, ACES white.
    AcesCg,
    /// Scene-linear ACES AP0 primaries, ACES white.
    Aces2065_1,
    /// Data: values are taken as they are and never converted.
    Raw,
}

impl ColourSpace {
    /// Every built-in space, in documentation order.
    pub const ALL: [ColourSpace; 5] = [
        ColourSpace::Srgb,
        ColourSpace::LinRec709,
        ColourSpace::AcesCg,
        ColourSpace::Aces2065_1,
        ColourSpace::Raw,
    ];

    /// The canonical name, as used by the CLI and `cosmetic.ocio`.
    pub fn name(self) -> &'static str {
        match self {
            ColourSpace::Srgb => "srgb",
            ColourSpace::LinRec709 => "lin_rec709",
            ColourSpace::AcesCg => "acescg",
            ColourSpace::Aces2065_1 => "aces2065-1",
            ColourSpace::Raw => "raw",
        }
    }

    /// Parses a name (case-insensitive; a few common aliases accepted).
    pub fn from_name(name: &str) -> Result<Self> {
        let n = name.trim().to_ascii_lowercase();
        Ok(match n.as_str() {
            "srgb" | "srgb_texture" | "srgb - texture" => ColourSpace::Srgb,
            "lin_rec709" | "lin_srgb" | "linear" | "scene_linear" | "linear rec.709 (srgb)" => {
                ColourSpace::LinRec709
            }
            "acescg" | "aces - acescg" => ColourSpace::AcesCg,
            "aces2065-1" | "aces2065_1" | "aces - aces2065-1" => ColourSpace::Aces2065_1,
            "raw" | "data" => ColourSpace::Raw,
            _ => {
                return Err(Error::colour(format!(
                    "unknown colour space '{name}': built-in spaces are srgb, lin_rec709, acescg, aces2065-1, raw \
                     (use --ocio CONFIG for others)"
                )))
            }
        })
    }

    /// Whether values are linear light (ratios and sums are meaningful).
    pub fn is_linear(self) -> bool {
        !matches!(self, ColourSpace::Srgb)
    }

    /// Primaries and white of the space; `None` for `raw`.
    pub fn chromaticities(self) -> Option<Chromaticities> {
        match self {
            ColourSpace::Srgb | ColourSpace::LinRec709 => Some(Chromaticities::REC709),
            ColourSpace::AcesCg => Some(Chromaticities::AP1),
            ColourSpace::Aces2065_1 => Some(Chromaticities::AP0),
            ColourSpace::Raw => None,
        }
    }
}

impl std::fmt::Display for ColourSpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ColourSpace {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        ColourSpace::from_name(s)
    }
}

// The sRGB rules of the built-in path (README "Colour: the sRGB toe and values below 0"):
//
// - Toe: IEC 61966-2-1 to the letter (break 0.04045 encoded / 0.0031308 linear, slope
//   12.92), as colour-science, the `image` crate and every 8-bit sRGB file assume. OCIO
//   2.1's `ExponentWithLinearTransform {gamma: 2.4, offset: 0.055}` (in
//   `ocio/configs/cosmetic.ocio` and in the ACES cg/studio configs) uses the exact
//   tangent instead (break 0.0392857 / 0.0030399, slope 12.9232): the two differ by at
//   most 9.8e-6 encoded (0.0032 × 0.00304 at the toe's top) and 7.6e-7 linear, under
//   1e-5 and far under an 8-bit step (3.9e-3), so the built-in keeps the standard.
//   Tested: tests/studio.rs `srgb_toe_builtin_is_iec_and_config_within_the_slope_difference`.
// - Below 0 (out of gamut, e.g. saturated ACEScg → sRGB): odd extension ("mirror"),
//   f(−x) = −f(x), so a negative keeps its magnitude's curve and round-trips exactly;
//   `cosmetic.ocio` says `style: mirror` so OCIO does the same (tested:
//   `srgb_below_zero_is_mirrored_in_builtin_and_config`). colour-science and the ACES
//   configs instead continue the toe's straight line below 0; the two rules agree for
//   −0.0031308 ≤ x ≤ 0 and differ beyond (reported by tests/peers_colour.rs).

/// sRGB EOTF (IEC 61966-2-1): encoded value to linear, odd-extended below 0.
#[inline]
pub fn srgb_to_linear(v: f32) -> f32 {
    let a = v.abs();
    let l = if a <= 0.04045 { a / 12.92 } else { ((a + 0.055) / 1.055).powf(2.4) };
    l.copysign(v)
}

/// sRGB inverse EOTF (IEC 61966-2-1): linear to encoded value, odd-extended below 0.
#[inline]
pub fn linear_to_srgb(v: f32) -> f32 {
    let a = v.abs();
    let e = if a <= 0.003_130_8 { a * 12.92 } else { 1.055 * a.powf(1.0 / 2.4) - 0.055 };
    e.copysign(v)
}

/// Rec.709 / sRGB luminance weights (ITU-R BT.709).
#[inline]
pub fn luminance(p: [f32; 3]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

/// The 3×3 matrix from linear `from` primaries to linear `to` primaries (Bradford
/// adaptation between whites); identity when either is `raw` or both share primaries.
pub fn linear_matrix(from: ColourSpace, to: ColourSpace) -> DMat3 {
    match (from.chromaticities(), to.chromaticities()) {
        (Some(a), Some(b)) if a != b => {
            let m_from = rgb_to_xyz(&a);
            let m_to = rgb_to_xyz(&b);
            let cat = bradford(a.white_xyz(), b.white_xyz());
            m_to.inverse() * cat * m_from
        }
        _ => DMat3::IDENTITY,
    }
}

/// A precomputed conversion between two built-in spaces.
#[derive(Clone, Copy, Debug)]
pub struct Conversion {
    decode: bool,
    encode: bool,
    matrix: [[f32; 3]; 3],
    identity_matrix: bool,
}

impl Conversion {
    pub fn new(from: ColourSpace, to: ColourSpace) -> Self {
        let raw = from == ColourSpace::Raw || to == ColourSpace::Raw;
        let m = linear_matrix(from, to);
        let rows = [m.row(0), m.row(1), m.row(2)];
        let matrix = rows.map(|r: DVec3| [r.x as f32, r.y as f32, r.z as f32]);
        Conversion {
            decode: !raw && from == ColourSpace::Srgb,
            encode: !raw && to == ColourSpace::Srgb,
            matrix,
            identity_matrix: m == DMat3::IDENTITY,
        }
    }

    /// Whether the conversion changes nothing.
    pub fn is_identity(&self) -> bool {
        !self.decode && !self.encode && self.identity_matrix
    }

    /// Converts one pixel.
    #[inline]
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let mut v = p;
        if self.decode {
            v = v.map(srgb_to_linear);
        }
        if !self.identity_matrix {
            let m = &self.matrix;
            v = [
                m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
                m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
                m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
            ];
        }
        if self.encode {
            v = v.map(linear_to_srgb);
        }
        v
    }

    /// Converts a buffer in place, in parallel.
    pub fn apply_slice(&self, pixels: &mut [[f32; 3]]) {
        if self.is_identity() {
            return;
        }
        pixels.par_chunks_mut(4096).for_each(|chunk| {
            for p in chunk {
                *p = self.apply(*p);
            }
        });
    }
}

/// Converts `image` in place to `to` and tags it so.
pub fn convert(image: &mut Image, to: ColourSpace) {
    Conversion::new(image.space, to).apply_slice(image.pixels_mut());
    image.space = to;
}

/// Returns `image` converted to `to`.
pub fn converted(image: &Image, to: ColourSpace) -> Image {
    let mut out = image.clone();
    convert(&mut out, to);
    out
}

/// `image` in `to`: borrowed when it is there already (no copy of a plate-sized buffer),
/// a converted copy otherwise.
pub fn in_space(image: &Image, to: ColourSpace) -> Cow<'_, Image> {
    if image.space == to {
        Cow::Borrowed(image)
    } else {
        Cow::Owned(converted(image, to))
    }
}

/// `image` converted to `to` in place (its buffer reused).
pub fn into_space(mut image: Image, to: ColourSpace) -> Image {
    convert(&mut image, to);
    image
}
