//! The effect's parameters, described from one table ([`PARAMS`]) so that the stable
//! id, label, hint, range and display range of each live in one place (nih-plug's
//! `#[id = ...]`, openfx-misc's `kParamX`/`Label`/`Hint` with separate `setRange` and
//! `setDisplayRange`, because hosts clamp to the range and size sliders to the
//! display range).
//!
//! Ids are part of saved host scripts and must never change; labels may.

use std::ffi::CStr;

/// How a parameter is typed and bounded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A plain double: `range` is hard (hosts clamp), `display` sizes the slider.
    Double { default: f64, range: (f64, f64), display: (f64, f64) },
    /// A checkbox.
    Bool { default: bool },
    /// A file path (string), with `####` / `%04d` frame substitution where it says so.
    Path { must_exist: bool },
}

/// One row of the table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDesc {
    pub id: &'static CStr,
    pub label: &'static CStr,
    pub hint: &'static CStr,
    pub kind: Kind,
}

const fn amount(id: &'static CStr, label: &'static CStr, hint: &'static CStr) -> ParamDesc {
    ParamDesc { id, label, hint, kind: Kind::Double { default: 1.0, range: (0.0, 1.0), display: (0.0, 1.0) } }
}
const fn texture(id: &'static CStr, label: &'static CStr, hint: &'static CStr) -> ParamDesc {
    ParamDesc { id, label, hint, kind: Kind::Double { default: 1.0, range: (0.0, 2.0), display: (0.0, 1.5) } }
}
const fn cover(id: &'static CStr, label: &'static CStr, hint: &'static CStr, default: f64) -> ParamDesc {
    ParamDesc { id, label, hint, kind: Kind::Double { default, range: (0.0, 1.0), display: (0.0, 1.0) } }
}
const fn path(id: &'static CStr, label: &'static CStr, hint: &'static CStr) -> ParamDesc {
    ParamDesc { id, label, hint, kind: Kind::Path { must_exist: true } }
}

/// Every parameter, in UI order.
pub const PARAMS: &[ParamDesc] = &[
    amount(c"skinAmount", c"Skin Amount", c"How much of the example's foundation and blush reaches the skin (paper gamma): 0 leaves the plate, 1 is the full example."),
    amount(c"eyesAmount", c"Eyes Amount", c"How much of the example's eye shadow and liner reaches the eye region (gamma)."),
    amount(c"lipsAmount", c"Lips Amount", c"How much of the example's lipstick reaches the lips (gamma)."),
    texture(c"skinTexture", c"Skin Texture", c"Whose skin texture shows (paper beta): 1 keeps the plate's, 0 takes the example's, above 1 exaggerates the plate's."),
    texture(c"eyesTexture", c"Eyes Texture", c"Whose texture shows around the eyes (beta): 1 keeps the plate's, 0 takes the example's."),
    texture(c"lipsTexture", c"Lips Texture", c"Whose lip texture shows (beta): 1 keeps the plate's, 0 takes the example's."),
    cover(c"skinCover", c"Skin Cover", c"Opacity of the make-up on the skin (zeta): 0 tints the plate's skin, 1 paints the example's colour over it like oil paint.", 0.0),
    cover(c"eyesCover", c"Eyes Cover", c"Opacity of the eye make-up (zeta): 0 tints, 1 paints the example's colour.", 0.0),
    cover(c"lipsCover", c"Lips Cover", c"Opacity of the lipstick (zeta): 0 tints the plate's lips, 1 paints the example's lip colour.", 0.3),
    ParamDesc {
        id: c"specularSensitivity",
        label: c"Specular Sensitivity",
        hint: c"How readily bright, near-neutral highlights are treated as specular and kept out of the cosmetic map: 0 never, higher catches more.",
        kind: Kind::Double { default: 0.5, range: (0.0, 4.0), display: (0.0, 2.0) },
    },
    ParamDesc {
        id: c"keepFeatures",
        label: c"Keep Features",
        hint: c"How much of the plate's own moles, freckles and blemishes are put back after the transfer: 1 keeps all, 0 removes them.",
        kind: Kind::Double { default: 1.0, range: (0.0, 1.0), display: (0.0, 1.0) },
    },
    path(c"sourceLandmarks", c"Source Landmarks", c"68-point landmark file (.pts or .json, 0-based pixels, origin top-left) of the Source face; #### or %04d is replaced by the frame number."),
    path(c"beforeLandmarks", c"Before Landmarks", c"68-point landmark file of the Before face (the example without make-up); #### or %04d is replaced by the frame number."),
    path(c"afterLandmarks", c"After Landmarks", c"68-point landmark file of the After face (the example with make-up); #### or %04d is replaced by the frame number."),
    path(c"styleFile", c"Style File", c"A saved style (.style.exr) to apply instead of the Before/After clips (filter context)."),
    ParamDesc {
        id: c"preAligned",
        label: c"Pre-aligned",
        hint: c"Before and After are already in the Source's geometry (same framing, pixel for pixel): no landmark files are needed.",
        kind: Kind::Bool { default: false },
    },
];

/// Index of a parameter in [`PARAMS`] by id (a compile-time-checked lookup is
/// overkill: the unit tests check every id the code uses exists).
pub fn find(id: &str) -> Option<&'static ParamDesc> {
    PARAMS.iter().find(|p| p.id.to_bytes() == id.as_bytes())
}

/// Per-region amounts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region {
    pub amount: f32,
    pub texture: f32,
    pub cover: f32,
}

/// Parameter values at one time, validated (clamped to the table's ranges, NaN
/// replaced by the default) once here at the edge.
#[derive(Clone, Debug, PartialEq)]
pub struct Values {
    pub skin: Region,
    pub eyes: Region,
    pub lips: Region,
    pub specular_sensitivity: f32,
    pub keep_features: f32,
    pub source_landmarks: String,
    pub before_landmarks: String,
    pub after_landmarks: String,
    pub style_file: String,
    pub pre_aligned: bool,
}

impl Values {
    /// True when the effect does nothing (every amount is 0): the output is Source.
    pub fn is_identity(&self) -> bool {
        self.skin.amount == 0.0 && self.eyes.amount == 0.0 && self.lips.amount == 0.0
    }

    /// Builds values from a lookup of raw doubles / bools / strings by id.
    pub fn from_lookup(
        double: impl Fn(&'static ParamDesc) -> Option<f64>,
        boolean: impl Fn(&'static ParamDesc) -> Option<bool>,
        string: impl Fn(&'static ParamDesc) -> Option<String>,
    ) -> Values {
        let d = |id: &str| -> f32 {
            let p = find(id).expect("id in PARAMS");
            let Kind::Double { default, range, .. } = p.kind else { unreachable!("{id} is a double") };
            let v = double(p).filter(|v| v.is_finite()).unwrap_or(default);
            v.clamp(range.0, range.1) as f32
        };
        let s = |id: &str| string(find(id).expect("id in PARAMS")).unwrap_or_default().trim().to_string();
        let region = |r: &str| Region {
            amount: d(&format!("{r}Amount")),
            texture: d(&format!("{r}Texture")),
            cover: d(&format!("{r}Cover")),
        };
        let pre = find("preAligned").expect("id in PARAMS");
        let Kind::Bool { default } = pre.kind else { unreachable!() };
        Values {
            skin: region("skin"),
            eyes: region("eyes"),
            lips: region("lips"),
            specular_sensitivity: d("specularSensitivity"),
            keep_features: d("keepFeatures"),
            source_landmarks: s("sourceLandmarks"),
            before_landmarks: s("beforeLandmarks"),
            after_landmarks: s("afterLandmarks"),
            style_file: s("styleFile"),
            pre_aligned: boolean(pre).unwrap_or(default),
        }
    }

    /// The table's defaults.
    pub fn defaults() -> Values {
        Values::from_lookup(|_| None, |_| None, |_| None)
    }
}

/// Replaces a frame-number pattern in `template`: a run of `#` (zero-padded to the
/// run's length, `####` → `1004`), or printf-style `%d` / `%0Nd`. Only the first
/// pattern is replaced; a template without one is returned as it is.
pub fn frame_path(template: &str, frame: i64) -> String {
    if let Some(start) = template.find('#') {
        let len = template[start..].chars().take_while(|&c| c == '#').count();
        let num = pad(frame, len);
        return format!("{}{}{}", &template[..start], num, &template[start + len..]);
    }
    let bytes = template.as_bytes();
    let mut i = 0;
    while let Some(off) = template[i..].find('%') {
        let start = i + off;
        let mut j = start + 1;
        let digits_start = j;
        while j < bytes.len() && bytes[j].is_ascii_digit() {
            j += 1;
        }
        if j < bytes.len() && bytes[j] == b'd' {
            let width: usize = template[digits_start..j].parse().unwrap_or(0);
            return format!("{}{}{}", &template[..start], pad(frame, width), &template[j + 1..]);
        }
        i = start + 1;
    }
    template.to_string()
}

fn pad(frame: i64, width: usize) -> String {
    // At most 18 digits of padding, as src/sequence.rs: `%099999999999d` would allocate
    // that many characters (fuzz: tests/regression/ofx_params/huge_padding.bin), and
    // `-frame` overflows at i64::MIN (frame_i64_min.bin).
    let width = width.min(18);
    if frame < 0 {
        format!("-{:0width$}", frame.unsigned_abs(), width = width.saturating_sub(1))
    } else {
        format!("{frame:0width$}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_and_ranges_sane() {
        for (i, p) in PARAMS.iter().enumerate() {
            assert!(PARAMS[i + 1..].iter().all(|q| q.id != p.id), "duplicate id {:?}", p.id);
            assert!(!p.label.is_empty() && !p.hint.is_empty());
            if let Kind::Double { default, range, display } = p.kind {
                assert!(range.0 <= display.0 && display.1 <= range.1, "{:?}", p.id);
                assert!(range.0 <= default && default <= range.1, "{:?}", p.id);
            }
        }
    }

    #[test]
    fn texture_has_separate_display_range() {
        let p = find("skinTexture").unwrap();
        assert_eq!(p.kind, Kind::Double { default: 1.0, range: (0.0, 2.0), display: (0.0, 1.5) });
    }

    #[test]
    fn values_clamp_and_replace_nan() {
        let v = Values::from_lookup(
            |p| match p.id.to_str().unwrap() {
                "skinAmount" => Some(3.0),
                "eyesAmount" => Some(f64::NAN),
                _ => None,
            },
            |_| Some(true),
            |_| Some("  a.pts ".into()),
        );
        assert_eq!(v.skin.amount, 1.0);
        assert_eq!(v.eyes.amount, 1.0);
        assert!(v.pre_aligned);
        assert_eq!(v.source_landmarks, "a.pts");
        assert!(!Values::defaults().is_identity());
    }

    #[test]
    fn frame_substitution() {
        assert_eq!(frame_path("/s/face.####.pts", 1004), "/s/face.1004.pts");
        assert_eq!(frame_path("/s/face.##.pts", 7), "/s/face.07.pts");
        assert_eq!(frame_path("/s/face.%04d.json", 12), "/s/face.0012.json");
        assert_eq!(frame_path("/s/face.%d.json", 12), "/s/face.12.json");
        assert_eq!(frame_path("/s/100%.pts", 12), "/s/100%.pts");
        assert_eq!(frame_path("/s/face.pts", 12), "/s/face.pts");
        assert_eq!(frame_path("f.####.pts", -3), "f.-003.pts");
    }
}
