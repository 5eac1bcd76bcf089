//! Styles: an example pair (A, A*) reduced to canonical space (DESIGN.md "Styles").
//!
//! Extracting warps A and A* from their own meshes onto the canonical extended face
//! ([`crate::mesh::canonical_extended`], scaled to a square of `resolution` pixels), and
//! stores what the transfer needs per pixel together with inspection layers, as ONE
//! multi-layer EXR (`*.style.exr`) any EXR tool reads:
//!
//! | channels | what |
//! |---|---|
//! | `before.R/G/B`, `after.R/G/B` | A and A* in canonical space, working space (the inputs of C, S and the cover paint) |
//! | `map.R/G/B` | the cosmetic map C in canonical space (inspection; default ε and range) |
//! | `mask.face/skin/eyes/lips/brows/excluded` | the region masks of the canonical face |
//!
//! Header attributes: `cosmetic/format` = `cosmetic-style 1` (the version; a newer one
//! is refused with a clear message, a file without it is a foreign EXR),
//! `cosmetic/resolution`, `cosmetic/workingSpace`, `cosmetic/canonicalPoints` (JSON,
//! the extended mesh in style pixels), `cosmetic/sourceBefore`, `cosmetic/sourceAfter`,
//! and the EXR `chromaticities` of the working space.
//!
//! Applying warps the stored A and A* from canonical space into B's frame (canonical
//! points → B's extended mesh; both warps are affine on the same triangles, so A →
//! canonical → B is the same piecewise-affine map as A → B up to the resampling at the
//! style resolution, DESIGN.md "Warp") and runs the very steps
//! [`crate::pipeline::transfer`] runs after its warp ([`TargetFrame`], [`Example`]).
//! We keep A and A* (rather than C alone) because C, ε (the median of a), the
//! illumination ratio S and the cover paint a*·S are all computed in B's frame by
//! the transfer; storing their inputs makes `style apply` agree with `transfer`.

use crate::colour::{converted, Chromaticities, ColourSpace};
use crate::error::{Error, Result};
use crate::face_box::FaceBox;
use crate::image::{Image, Plane};
use crate::landmarks::Landmarks;
use crate::limits::Limits;
use crate::masks::{region_masks, Region, RegionMasks};
use crate::mesh::{canonical_extended, FaceMesh, N_EXTENDED};
use crate::pipeline::{check_pixels, Detailed, Example, Face, Params, TargetFrame};
use crate::timings;
use crate::transfer::{cosmetic_map, MapParams};
use crate::warp::{Interpolation, Warp};
use exr::meta::attribute::{AttributeValue, Text};
use exr::prelude::{self as x, ReadChannels, ReadLayers, WritableImage};
use glam::Vec2;
use std::borrow::Cow;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// The format name written in `cosmetic/format`.
pub const FORMAT: &str = "cosmetic-style";
/// The newest style version this build reads and the one it writes.
pub const VERSION: u32 = 1;
/// Default canonical resolution (DESIGN.md "Styles": "canonical resolution").
pub const DEFAULT_RESOLUTION: usize = 1024;
/// Accepted canonical resolutions.
pub const RESOLUTION_RANGE: std::ops::RangeInclusive<usize> = 64..=8192;
/// Empty border around the canonical face's ring, as a fraction of the resolution
/// (DESIGN.md "Warp": bicubic taps at the ring must stay inside the frame).
const MARGIN: f32 = 0.02;

const MASK_NAMES: [&str; 6] = ["face", "skin", "eyes", "lips", "brows", "excluded"];

/// How a style is extracted.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtractOptions {
    /// Side of the square canonical frame, pixels.
    pub resolution: usize,
    /// Linear space the stored pixels are in.
    pub working_space: ColourSpace,
    /// Resampling of A and A* into canonical space.
    pub interpolation: Interpolation,
    /// ε and range of the stored (inspection) cosmetic map.
    pub map: MapParams,
    /// Pre-processing of A and A* before they are stored (as `transfer` does).
    pub prep: crate::prepare::PrepParams,
}

impl Default for ExtractOptions {
    fn default() -> Self {
        ExtractOptions {
            resolution: DEFAULT_RESOLUTION,
            working_space: ColourSpace::LinRec709,
            interpolation: Interpolation::default(),
            map: MapParams::default(),
            prep: crate::prepare::PrepParams::default(),
        }
    }
}

/// An example pair in canonical space.
#[derive(Clone, Debug)]
pub struct Style {
    pub resolution: usize,
    /// The canonical extended mesh in style pixels (the warp's source points).
    pub points: Vec<Vec2>,
    /// A and A* warped into canonical space, in `working_space`.
    pub before: Image,
    pub after: Image,
    /// C in canonical space (inspection).
    pub map: Image,
    /// Region masks of the canonical face.
    pub masks: RegionMasks,
    pub working_space: ColourSpace,
    /// Where A and A* came from (file names, for provenance).
    pub source_before: String,
    pub source_after: String,
}

/// The canonical extended points in a `resolution`² frame: the unit-frame face, its
/// ring's bounding box fitted inside the square with a small margin, centred.
pub fn canonical_points(resolution: usize) -> Vec<Vec2> {
    let c = canonical_extended();
    let lo = c.iter().fold(Vec2::splat(f32::MAX), |a, b| a.min(*b));
    let hi = c.iter().fold(Vec2::splat(f32::MIN), |a, b| a.max(*b));
    let r = resolution as f32;
    let extent = (hi - lo).max_element();
    let scale = r * (1.0 - 2.0 * MARGIN) / extent;
    let offset = Vec2::splat(r / 2.0) - (lo + hi) / 2.0 * scale;
    c.iter().map(|p| *p * scale + offset).collect()
}

fn check_resolution(resolution: usize) -> Result<()> {
    if !RESOLUTION_RANGE.contains(&resolution) {
        return Err(Error::parameter(format!(
            "style resolution {resolution} must be in [{}, {}] pixels (default {DEFAULT_RESOLUTION})",
            RESOLUTION_RANGE.start(),
            RESOLUTION_RANGE.end()
        )));
    }
    Ok(())
}

impl Style {
    /// Reduces A, A* to canonical space. `sources` names them (provenance).
    pub fn extract(
        before: &Face,
        after: &Face,
        options: &ExtractOptions,
        sources: [&str; 2],
    ) -> Result<Style> {
        check_resolution(options.resolution)?;
        options.map.validate()?;
        let ws = options.working_space;
        if !ws.is_linear() || ws == ColourSpace::Raw {
            return Err(Error::parameter(format!(
                "working space {ws} is not a linear colour space: use lin_rec709, acescg or aces2065-1"
            )));
        }
        if before.image.dimensions() != after.image.dimensions() {
            return Err(Error::pixels(
                sources[1],
                format!(
                    "is {}x{} but the before image {} is {}x{}: A and A* must be the same photo size",
                    after.image.width(),
                    after.image.height(),
                    sources[0],
                    before.image.width(),
                    before.image.height()
                ),
            ));
        }
        check_pixels(&before.image, sources[0])?;
        check_pixels(&after.image, sources[1])?;
        let mesh_a = FaceMesh::new(&before.landmarks, Path::new("before landmarks (A)"))?;
        let mesh_as = FaceMesh::new(&after.landmarks, Path::new("after landmarks (A*)"))?;
        let r = options.resolution;
        let points = canonical_points(r);
        let a = converted(&before.image, ws);
        let a_star = converted(&after.image, ws);
        // The same pre-processing as `transfer` (exposure matching, highlights, ...).
        options.prep.validate()?;
        let pair = crate::prepare::prepare_pair(
            &a,
            &before.landmarks,
            &a_star,
            &after.landmarks,
            &options.prep,
            &crate::prepare::Trimaps::default(),
        )?;
        // DESIGN.md "Warp": A → canonical, piecewise affine over the fixed triangulation.
        let warp_a = Warp::new(&points, &mesh_a.points, r, r);
        let warp_as = Warp::new(&points, &mesh_as.points, r, r);
        let before_c = warp_a.apply(&pair.before.image, options.interpolation);
        let mut after_c = warp_as.apply(&pair.after.image, options.interpolation);
        let lm = Landmarks::new(points[..68].to_vec()).expect("68 finite points");
        // DESIGN.md "Soft region masks", feathered by the canonical face's own IOD.
        let masks = region_masks(&points, &warp_a.coverage(), lm.iod());
        // DESIGN.md "Cosmetic map": C = (a* + ε)/(a + ε), for inspection only.
        let mut map = cosmetic_map(&before_c, &after_c, &masks.face, &options.map);
        // DESIGN.md "Specular masking": inside A/A*'s highlights (and A's features) the map is filled
        // smoothly; stored as the A* that gives the filled map, a* = (a + ε)·C − ε.
        if let Some(holes) = pair.holes(&warp_a, &warp_as) {
            if holes.data().iter().any(|v| *v > 0.01) {
                map = crate::specular::membrane_fill(&map, &holes);
                let eps = options.map.epsilon
                    * crate::transfer::median_luminance(&before_c, &masks.face).unwrap_or(0.0).max(1e-12);
                for (i, px) in after_c.pixels_mut().iter_mut().enumerate() {
                    if holes.data()[i] > 0.0 && masks.face.data()[i] > 0.0 {
                        let (a, c) = (before_c.pixels()[i], map.pixels()[i]);
                        *px = std::array::from_fn(|k| (a[k] + eps) * c[k] - eps);
                    }
                }
            }
        }
        Ok(Style {
            resolution: r,
            points,
            before: before_c,
            after: after_c,
            map,
            masks,
            working_space: ws,
            source_before: sources[0].to_string(),
            source_after: sources[1].to_string(),
        })
    }

    /// B* wearing this style (paper §3; the same steps as [`crate::pipeline::transfer`]).
    pub fn apply(&self, target: &Face, params: &Params) -> Result<Detailed> {
        apply_mixed(&RegionStyles::single(self), target, params)
    }

    /// A and A* in `space` (styles are stored in their extraction working space),
    /// borrowed when they are there already.
    fn examples_in(&self, space: ColourSpace) -> (Cow<'_, Image>, Cow<'_, Image>) {
        if space == self.working_space {
            (Cow::Borrowed(&self.before), Cow::Borrowed(&self.after))
        } else {
            (Cow::Owned(converted(&self.before, space)), Cow::Owned(converted(&self.after, space)))
        }
    }

    /// Writes the style atomically as one multi-layer EXR (32-bit float, ZIP).
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::io::write_atomic(path, |tmp| self.write_exr(tmp))
    }

    fn write_exr(&self, path: &Path) -> Result<()> {
        let r = self.resolution;
        let mut channels: Vec<x::AnyChannel<x::FlatSamples>> = Vec::new();
        for (layer, img) in [("before", &self.before), ("after", &self.after), ("map", &self.map)] {
            for (c, name) in ["R", "G", "B"].iter().enumerate() {
                let data = img.pixels().iter().map(|p| p[c]).collect();
                channels
                    .push(x::AnyChannel::new(format!("{layer}.{name}").as_str(), x::FlatSamples::F32(data)));
            }
        }
        for (name, plane) in MASK_NAMES.iter().zip(self.mask_planes()) {
            channels.push(x::AnyChannel::new(
                format!("mask.{name}").as_str(),
                x::FlatSamples::F32(plane.data().to_vec()),
            ));
        }
        let mut attrs = x::LayerAttributes::default();
        let text = |s: &str| {
            // EXR text is 8-bit: keep ASCII, mark anything else.
            let ascii: String = s.chars().map(|c| if c.is_ascii() { c } else { '?' }).collect();
            AttributeValue::Text(Text::new_or_panic(ascii))
        };
        let mut put = |k: &str, v: AttributeValue| {
            attrs.other.insert(Text::new_or_panic(k), v);
        };
        put("cosmetic/format", text(&format!("{FORMAT} {VERSION}")));
        put("cosmetic/resolution", AttributeValue::I32(r as i32));
        put("cosmetic/workingSpace", text(self.working_space.name()));
        put("cosmetic/sourceBefore", text(&self.source_before));
        put("cosmetic/sourceAfter", text(&self.source_after));
        let pts: Vec<[f32; 2]> = self.points.iter().map(|p| [p.x, p.y]).collect();
        put("cosmetic/canonicalPoints", text(&serde_json::to_string(&pts).expect("json")));
        attrs.software_name = Some(Text::new_or_panic(format!("cosmetic {}", env!("CARGO_PKG_VERSION"))));
        let encoding = x::Encoding {
            compression: x::Compression::ZIP16,
            blocks: x::Blocks::ScanLines,
            line_order: x::LineOrder::Increasing,
        };
        let layer = x::Layer::new((r, r), attrs, encoding, x::AnyChannels::sort(channels.into()));
        let mut image = x::Image::from_layer(layer);
        image.attributes.chromaticities = self.working_space.chromaticities().map(|c: Chromaticities| {
            let v = |p: [f64; 2]| x::Vec2(p[0] as f32, p[1] as f32);
            x::attribute::Chromaticities {
                red: v(c.red),
                green: v(c.green),
                blue: v(c.blue),
                white: v(c.white),
            }
        });
        let mut buf = std::io::Cursor::new(Vec::new());
        image.write().to_buffered(&mut buf).map_err(|e| match e {
            x::Error::Io(io) => Error::io(path, io),
            other => Error::encoding(path, other.to_string()),
        })?;
        // Attributes in name order: the same style, the same bytes.
        crate::io::exr_file::write_sorted(path, buf.into_inner())
    }

    fn mask_planes(&self) -> [&Plane; 6] {
        let m = &self.masks;
        [&m.face, &m.skin, &m.eyes, &m.lips, &m.brows, &m.excluded]
    }

    /// Reads a `*.style.exr`; a foreign EXR, a newer version or missing layers are
    /// errors naming the file and what to do.
    pub fn read(path: &Path) -> Result<Style> {
        Style::read_limited(path, &Limits::default())
    }

    /// [`Style::read`] held to `limits` (the CLI's `--max-pixels`, `--max-memory`).
    pub fn read_limited(path: &Path, limits: &Limits) -> Result<Style> {
        crate::timings::stage("read style", || {
            let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
            Style::read_from(std::io::BufReader::new(file), path, limits)
        })
    }

    /// [`Style::read`] from any seekable byte source (the fuzz target feeds bytes);
    /// `path` names the source in errors.
    pub fn read_from(mut source: impl Read + Seek, path: &Path, limits: &Limits) -> Result<Style> {
        let meta = x::MetaData::read_from_buffered(&mut source, false).map_err(|e| decode_error(path, e))?;
        let header =
            meta.headers.iter().find(|h| h.own_attributes.other.contains_key(&Text::from("cosmetic/format")));
        let Some(header) = header else {
            return Err(Error::unsupported(
                path,
                "is an EXR but not a cosmetic style (no cosmetic/format attribute): make one with \
                 `cosmetic style extract`",
            ));
        };
        let text_attr = |k: &str| match header.own_attributes.other.get(&Text::from(k)) {
            Some(AttributeValue::Text(t)) => Some(t.to_string()),
            _ => None,
        };
        let format = text_attr("cosmetic/format").unwrap_or_default();
        let version =
            format.strip_prefix(FORMAT).and_then(|v| v.trim().parse::<u32>().ok()).ok_or_else(|| {
                Error::unsupported(
                    path,
                    format!("cosmetic/format is '{format}', not '{FORMAT} N': not a cosmetic style file"),
                )
            })?;
        if version > VERSION {
            return Err(Error::unsupported(
                path,
                format!(
                    "is a {FORMAT} {version} file, written by a newer cosmetic; this build ({}) reads \
                     {FORMAT} {VERSION}: upgrade cosmetic, or re-extract the style with this version",
                    env!("CARGO_PKG_VERSION")
                ),
            ));
        }
        if version == 0 {
            return Err(Error::unsupported(path, format!("{FORMAT} version 0 does not exist")));
        }
        let damaged = |what: String| {
            Error::decoding(
                path,
                format!("{what}: the style file is damaged; re-extract it with `cosmetic style extract`"),
            )
        };
        let resolution = match header.own_attributes.other.get(&Text::from("cosmetic/resolution")) {
            Some(AttributeValue::I32(r)) if *r > 0 => *r as usize,
            _ => return Err(damaged("no cosmetic/resolution attribute".into())),
        };
        if header.layer_size.width() != resolution || header.layer_size.height() != resolution {
            return Err(damaged(format!(
                "pixels are {}x{} but cosmetic/resolution says {resolution}",
                header.layer_size.width(),
                header.layer_size.height()
            )));
        }
        check_resolution(resolution).map_err(|e| damaged(e.to_string()))?;
        // Every part as the crate holds it, then the layers made from it.
        let mut file_bytes = 0u64;
        for h in &meta.headers {
            let n = limits.check_pixels(path, h.layer_size.width(), h.layer_size.height())? as u64;
            let per: u64 = h.channels.list.iter().map(|c| c.sample_type.bytes_per_sample() as u64).sum();
            file_bytes = file_bytes.saturating_add(n.saturating_mul(per));
        }
        // Made from it: before, after, map (RGB f32) and six mask planes.
        let made = (resolution * resolution) as u64 * (3 * 12 + 6 * 4);
        limits.check_memory(path, "reading this style", file_bytes.saturating_add(made))?;
        for c in &header.channels.list {
            if c.sampling.x() != 1 || c.sampling.y() != 1 {
                return Err(damaged(format!("channel {} is subsampled", c.name)));
            }
        }
        let working_space = text_attr("cosmetic/workingSpace")
            .ok_or_else(|| damaged("no cosmetic/workingSpace attribute".into()))
            .and_then(|s| ColourSpace::from_name(&s).map_err(|e| damaged(e.to_string())))?;
        let points: Vec<[f32; 2]> = text_attr("cosmetic/canonicalPoints")
            .and_then(|s| serde_json::from_str(&s).ok())
            .ok_or_else(|| damaged("no readable cosmetic/canonicalPoints attribute".into()))?;
        if points.len() != N_EXTENDED || points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(damaged(format!(
                "cosmetic/canonicalPoints holds {} points, the mesh has {N_EXTENDED}",
                points.len()
            )));
        }
        let points: Vec<Vec2> = points.iter().map(|p| Vec2::new(p[0], p[1])).collect();
        source.seek(SeekFrom::Start(0)).map_err(|e| Error::io(path, e))?;
        let image = x::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .from_buffered(source)
            .map_err(|e| decode_error(path, e))?;
        let layer = image
            .layer_data
            .iter()
            .find(|l| l.attributes.other.contains_key(&Text::from("cosmetic/format")))
            .ok_or_else(|| damaged("the style part is missing".into()))?;
        let channel = |name: &str| -> Result<Vec<f32>> {
            layer
                .channel_data
                .list
                .iter()
                .find(|c| c.name == *name)
                .map(|c| c.sample_data.values_as_f32().collect::<Vec<f32>>())
                .ok_or_else(|| damaged(format!("channel {name} is missing")))
                .and_then(|v| {
                    if v.len() == resolution * resolution {
                        Ok(v)
                    } else {
                        Err(damaged(format!("channel {name} holds {} samples, not {resolution}²", v.len())))
                    }
                })
        };
        let rgb = |layer: &str| -> Result<Image> {
            let [r, g, b] = ["R", "G", "B"].map(|c| channel(&format!("{layer}.{c}")));
            let (r, g, b) = (r?, g?, b?);
            let px = (0..resolution * resolution).map(|i| [r[i], g[i], b[i]]).collect();
            Image::from_rgb(resolution, resolution, px, working_space)
        };
        let plane = |name: &str| -> Result<Plane> {
            Ok(Plane::from_vec(resolution, resolution, channel(&format!("mask.{name}"))?).expect("size"))
        };
        let (before, after, map) = (rgb("before")?, rgb("after")?, rgb("map")?);
        for (img, name) in [(&before, "before"), (&after, "after")] {
            if let Some((x, y, _)) = img.find_nonfinite() {
                return Err(damaged(format!("{name} has a NaN/Inf value at ({x}, {y})")));
            }
        }
        let masks = RegionMasks {
            face: plane("face")?,
            skin: plane("skin")?,
            eyes: plane("eyes")?,
            lips: plane("lips")?,
            brows: plane("brows")?,
            excluded: plane("excluded")?,
        };
        Ok(Style {
            resolution,
            points,
            before,
            after,
            map,
            masks,
            working_space,
            source_before: text_attr("cosmetic/sourceBefore").unwrap_or_default(),
            source_after: text_attr("cosmetic/sourceAfter").unwrap_or_default(),
        })
    }
}

fn decode_error(path: &Path, e: x::Error) -> Error {
    match e {
        x::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => Error::decoding(
            path,
            "truncated EXR file (ends before its pixel data); re-copy it or re-extract the style",
        ),
        x::Error::Io(io) => Error::io(path, io),
        x::Error::NotSupported(m) => Error::unsupported(path, format!("EXR feature not supported: {m}")),
        // The crate's word for a file that ends early (bad-input table: truncated EXR).
        x::Error::Invalid(m) if m.contains("missing bytes") => Error::decoding(
            path,
            "truncated EXR file (ends before its pixel data); re-copy it or re-extract the style",
        ),
        x::Error::Invalid(m) => Error::decoding(path, format!("damaged or not an EXR file: {m}")),
        x::Error::Aborted => Error::decoding(path, "reading was aborted"),
    }
}

/// The style of each region (mix and match, paper §4); the same style may serve
/// several regions.
#[derive(Clone, Copy, Debug)]
pub struct RegionStyles<'a> {
    pub skin: &'a Style,
    pub eyes: &'a Style,
    pub lips: &'a Style,
}

impl<'a> RegionStyles<'a> {
    /// One style for every region.
    pub fn single(style: &'a Style) -> Self {
        RegionStyles { skin: style, eyes: style, lips: style }
    }

    pub fn get(&self, region: Region) -> &'a Style {
        match region {
            Region::Skin => self.skin,
            Region::Eyes => self.eyes,
            Region::Lips => self.lips,
        }
    }
}

/// B* with each region's make-up from its own style (paper §4, Table 1), each region
/// with its own (γ, β, ζ) from `params`. With one style for all regions this is exactly
/// [`Style::apply`].
pub fn apply_mixed(styles: &RegionStyles, target: &Face, params: &Params) -> Result<Detailed> {
    let frame = TargetFrame::new(target, params)?;
    apply_mixed_in(&frame, styles, params)
}

/// [`apply_mixed`] on the face's box of the plate ([`FaceBox`]: the extended mesh plus
/// the filters' reach), pasted back into the plate: the same B* (to rounding, near the
/// box's border) at the cost of the box, not of the plate. `style apply` and `batch`
/// use it; a face filling the frame is exactly [`apply_mixed`]. The plate is taken by
/// value: B* is pasted into its buffer.
pub fn apply_mixed_boxed(styles: &RegionStyles, target: Face, params: &Params) -> Result<Image> {
    let face_box = FaceBox::around(&target, params)?;
    if face_box.is_whole(target.image.dimensions()) {
        return Ok(apply_mixed(styles, &target, params)?.image);
    }
    let part = timings::stage("face box: crop", || face_box.crop(&target))?;
    let out = apply_mixed(styles, &part, params)?.image;
    Ok(timings::stage("face box: paste", || face_box.paste(target.image, &out)))
}

/// [`apply_mixed`] on a target already prepared by [`TargetFrame::new`] with the same
/// `params`: B's checks, masks and pre-processing depend on B alone, so a contact
/// sheet prepares B once for all its styles (same result as [`apply_mixed`]).
pub fn apply_mixed_in(frame: &TargetFrame, styles: &RegionStyles, params: &Params) -> Result<Detailed> {
    let (w, h) = frame.b.dimensions();
    // Distinct styles, in region order (skin, eyes, lips), with the regions they serve.
    let mut distinct: Vec<(&Style, Vec<usize>)> = Vec::new();
    for (k, region) in Region::ALL.iter().enumerate() {
        let s = styles.get(*region);
        match distinct.iter_mut().find(|(d, _)| std::ptr::eq(*d, s)) {
            Some((_, regions)) => regions.push(k),
            None => distinct.push((s, vec![k])),
        }
    }
    let examples: Vec<Example> = distinct
        .iter()
        .map(|(style, _)| {
            // DESIGN.md "Warp": canonical → B over the same triangulation.
            let (a_w, as_w) = timings::stage("warp style A, A*", || {
                let warp = Warp::new(&frame.mesh.points, &style.points, w, h);
                let (a, a_star) = style.examples_in(params.working_space);
                (warp.apply(&a, params.interpolation), warp.apply(&a_star, params.interpolation))
            });
            Example::in_target(frame, a_w, as_w, params)
        })
        .collect();
    if examples.len() == 1 {
        return frame.finish(examples.into_iter().next().expect("one example"), params);
    }
    let weights = frame.masks.weights();
    let per_style: Vec<Plane> = distinct
        .iter()
        .map(|(_, regions)| {
            let mut p = Plane::zeros(w, h);
            for &r in regions {
                for (o, v) in p.data_mut().iter_mut().zip(weights[r].data()) {
                    *o += v;
                }
            }
            p
        })
        .collect();
    let pairs: Vec<(&Example, &Plane)> = examples.iter().zip(&per_style).collect();
    let mixed = Example::blend(&pairs);
    frame.finish(mixed, params)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_points_fit_the_frame() {
        for r in [64, 256, 1024] {
            let p = canonical_points(r);
            assert_eq!(p.len(), N_EXTENDED);
            let m = MARGIN * r as f32 - 1e-3;
            assert!(p.iter().all(|q| q.x >= m && q.y >= m && q.x <= r as f32 - m && q.y <= r as f32 - m));
        }
    }
}
