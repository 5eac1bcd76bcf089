//! Look presets: a TOML file naming a style and (γ, β, ζ) per region, for mix and
//! match (paper §4, Table 1: "face/eye style from one example, lip style from
//! another, each with its own parameters"). Schema (README "Presets"):
//!
//! ```toml
//! style = "evening.style.exr"   # every region's style unless the region names one
//! amount = 1.0                  # γ, β, ζ for every region unless the region sets them
//! texture = 1.0
//! cover = 0.0
//!
//! [skin]
//! style = "natural.style.exr"
//! amount = 0.8
//!
//! [eyes]
//! texture = 0.9
//!
//! [lips]
//! style = "red.style.exr"
//! cover = 0.4
//! ```
//!
//! Relative style paths are relative to the preset file's folder. Unknown keys and
//! out-of-range values are errors naming the file, line and column.

use crate::error::{Error, Result};
use crate::masks::Region;
use crate::transfer::MAX_TEXTURE;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// One region's entries in a preset.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RegionPreset {
    pub style: Option<PathBuf>,
    pub amount: Option<f32>,
    pub texture: Option<f32>,
    pub cover: Option<f32>,
}

/// A parsed, validated preset with style paths resolved.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Preset {
    /// Top-level entries (apply to every region).
    pub all: RegionPreset,
    pub skin: RegionPreset,
    pub eyes: RegionPreset,
    pub lips: RegionPreset,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRegion {
    style: Option<Spanned<String>>,
    amount: Option<Spanned<f64>>,
    texture: Option<Spanned<f64>>,
    cover: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPreset {
    /// Schema version; only 1 exists.
    version: Option<Spanned<i64>>,
    style: Option<Spanned<String>>,
    amount: Option<Spanned<f64>>,
    texture: Option<Spanned<f64>>,
    cover: Option<Spanned<f64>>,
    #[serde(default)]
    skin: RawRegion,
    #[serde(default)]
    eyes: RawRegion,
    #[serde(default)]
    lips: RawRegion,
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

impl Preset {
    /// Reads and validates a preset file.
    pub fn read(path: &Path) -> Result<Preset> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Preset::parse(&text, path)
    }

    /// Parses preset text; `path` names the file in errors and anchors relative paths.
    pub fn parse(text: &str, path: &Path) -> Result<Preset> {
        let at = |offset: usize, message: &str| {
            let (line, col) = line_col(text, offset);
            Error::decoding(path, format!("line {line}, column {col}: {message}"))
        };
        let raw: RawPreset = toml::from_str(text).map_err(|e| {
            let message = e.message().trim().to_string();
            match e.span() {
                Some(span) => at(span.start, &message),
                None => Error::decoding(path, message),
            }
        })?;
        if let Some(v) = &raw.version {
            if *v.get_ref() != 1 {
                return Err(at(
                    v.span().start,
                    &format!("preset version {} is not known; this build reads 1", v.get_ref()),
                ));
            }
        }
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let region = |name: &str,
                      style: &Option<Spanned<String>>,
                      amount: &Option<Spanned<f64>>,
                      texture: &Option<Spanned<f64>>,
                      cover: &Option<Spanned<f64>>|
         -> Result<RegionPreset> {
            let value = |v: &Option<Spanned<f64>>, what: &str, hi: f64| -> Result<Option<f32>> {
                let Some(v) = v else { return Ok(None) };
                let x = *v.get_ref();
                // Ranges of DESIGN.md "Mapping and appearance" (γ, ζ ∈ [0, 1]; β ∈ [0, 4]).
                if !(x.is_finite() && (0.0..=hi).contains(&x)) {
                    return Err(at(
                        v.span().start,
                        &format!("{name} {what} is {x}; it must be in [0, {hi}]"),
                    ));
                }
                Ok(Some(x as f32))
            };
            let style = match style {
                Some(s) if s.get_ref().trim().is_empty() => {
                    return Err(at(s.span().start, &format!("{name} style is an empty path")))
                }
                Some(s) => {
                    let p = PathBuf::from(s.get_ref());
                    Some(if p.is_relative() { dir.join(p) } else { p })
                }
                None => None,
            };
            Ok(RegionPreset {
                style,
                amount: value(amount, "amount (γ)", 1.0)?,
                texture: value(texture, "texture (β)", MAX_TEXTURE as f64)?,
                cover: value(cover, "cover (ζ)", 1.0)?,
            })
        };
        let sub = |name: &str, r: &RawRegion| region(name, &r.style, &r.amount, &r.texture, &r.cover);
        Ok(Preset {
            all: region("top-level", &raw.style, &raw.amount, &raw.texture, &raw.cover)?,
            skin: sub("skin", &raw.skin)?,
            eyes: sub("eyes", &raw.eyes)?,
            lips: sub("lips", &raw.lips)?,
        })
    }

    /// A region's own entries.
    pub fn region(&self, region: Region) -> &RegionPreset {
        match region {
            Region::Skin => &self.skin,
            Region::Eyes => &self.eyes,
            Region::Lips => &self.lips,
        }
    }

    /// A region's style: its own, else the top-level one.
    pub fn style_for(&self, region: Region) -> Option<&Path> {
        self.region(region).style.as_deref().or(self.all.style.as_deref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_example() {
        let text = "style = \"evening.style.exr\"\namount = 1.0\n\n[skin]\nstyle = \"natural.style.exr\"\namount = 0.8\n\n[lips]\nstyle = \"/abs/red.style.exr\"\ncover = 0.4\n";
        let p = Preset::parse(text, Path::new("/looks/a.toml")).unwrap();
        assert_eq!(p.style_for(Region::Skin), Some(Path::new("/looks/natural.style.exr")));
        assert_eq!(p.style_for(Region::Eyes), Some(Path::new("/looks/evening.style.exr")));
        assert_eq!(p.style_for(Region::Lips), Some(Path::new("/abs/red.style.exr")));
        assert_eq!(p.skin.amount, Some(0.8));
        assert_eq!(p.all.amount, Some(1.0));
        assert_eq!(p.lips.cover, Some(0.4));
    }

    fn err(text: &str) -> String {
        Preset::parse(text, Path::new("look.toml")).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = err("style = \"a.style.exr\"\n\n[lips]\ncover = 1.5\n");
        assert!(e.starts_with("look.toml: line 4, column 9:") && e.contains("lips cover"), "{e}");
        let e = err("style = \"a\"\n[eyes]\nshine = 2\n");
        assert!(e.contains("look.toml: line 3") && e.contains("shine"), "{e}");
        let e = err("amount = 0.5\n[skin\n");
        assert!(e.contains("look.toml: line 2"), "{e}");
        let e = err("\n\ntexture = \"high\"\n");
        assert!(e.contains("look.toml: line 3"), "{e}");
        let e = err("version = 2\n");
        assert!(e.contains("line 1") && e.contains("version 2"), "{e}");
    }
}
