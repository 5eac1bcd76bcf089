//! Every format OpenImageIO reads and writes, through `cosmetic-oiio` (feature `oiio`;
//! the C++ and all `unsafe` stay in that crate, this module speaks its plain types).
//!
//! Reading (STUDIO_INTEGRATION.md §3): R, G, B (+ A) or Y of subimage 0, or of the EXR
//! part / channel layer named by `--layer`; data and display windows into
//! [`Image::windows`]; attributes into [`Image::attributes`] under the names the native
//! `exr` backend uses (`owner`, `comments`, `capDate`, `framesPerSecond`, ...: OIIO
//! renames the standard EXR header attributes on read — `Copyright`,
//! `ImageDescription`, `DateTime` — and back on write, so the table
//! [`NAMES`] maps between the two), so an image read by either backend can be written
//! by either. Colour space as DESIGN.md "Pixels and colour": integer samples `srgb`;
//! float samples `lin_rec709`, or by the `chromaticities` attribute (AP1 `acescg`, AP0
//! `aces2065-1`), exactly as `exr_file` decides.
//!
//! Writing: RGB(A) float or half with the compression by OIIO's name, windows and
//! attributes from the image, provenance added; integer formats are quantised to the
//! `--depth` grid first (clamp to [0, 1], round), as `raster` does. The caller
//! (`super::write_image`) writes a temporary file and renames it.
//!
//! Errors are mapped once, here, to the core's categories (STUDIO_INTEGRATION.md §3.6).

use super::{check_size, WriteOptions};
use crate::colour::{Chromaticities, ColourSpace};
use crate::error::{Error, Result};
use crate::image::{AttrValue, Attributes, Image, Windows};
use crate::limits::Limits;
use cosmetic_oiio as o;
use rayon::prelude::*;
use std::path::Path;

/// Standard EXR header attributes: (the core's name = the OpenEXR spelling, OIIO's
/// name), from OIIO 2.4 `exrinput.cpp` `exr_tag_to_oiio_std` and checked by
/// `tests/studio.rs` against files written by the `exr` crate.
pub const NAMES: [(&str, &str); 10] = [
    ("owner", "Copyright"),
    ("comments", "ImageDescription"),
    ("capDate", "DateTime"),
    ("software", "Software"),
    ("expTime", "ExposureTime"),
    ("aperture", "FNumber"),
    ("worldToCamera", "worldtocamera"),
    ("worldToNDC", "worldtoscreen"),
    ("keyCode", "smpte:KeyCode"),
    ("timeCode", "smpte:TimeCode"),
];

/// Attributes that describe the file's structure or are rewritten from the image's own
/// fields (windows, colour space, `--compression`), so they are not carried.
fn is_structural(name: &str) -> bool {
    name.starts_with("oiio:")
        || matches!(
            name,
            "compression"
                | "chromaticities"
                | "PixelAspectRatio"
                | "screenWindowCenter"
                | "screenWindowWidth"
                | "planarconfig"
                | "openexr:lineOrder"
                | "openexr:chunkCount"
                | "openexr:roundingmode"
                | "openexr:dwaCompressionLevel"
        )
}

/// Whether OpenImageIO is loaded in this process yet (it is loaded on first use).
pub fn loaded() -> bool {
    o::is_loaded()
}

/// "OpenImageIO X.Y.Z" of the build (`--version`), without loading the library.
pub fn library() -> String {
    format!("OpenImageIO {}", o::BUILT_AGAINST)
}

/// `cosmetic_oiio::Error` → the core's categories (STUDIO_INTEGRATION.md §3.6 table).
pub fn map_error(e: o::Error) -> Error {
    match e {
        o::Error::NotFound { path } => {
            Error::io(&path, std::io::Error::new(std::io::ErrorKind::NotFound, "not found (check the path)"))
        }
        o::Error::Open { path, message } => Error::decoding(&path, format!("cannot open: {message}")),
        o::Error::Read { path, message } => Error::decoding(&path, format!("cannot read: {message}")),
        o::Error::Cpp { path, message } => {
            Error::decoding(&path, format!("OpenImageIO failed (C++ exception): {message}"))
        }
        o::Error::Write { path, message } => Error::encoding(&path, format!("cannot write: {message}")),
        o::Error::Unsupported { path, message } => Error::unsupported(&path, message),
        o::Error::LayerNotFound { path, layer, available } => Error::unsupported(
            &path,
            format!("no layer or subimage named '{layer}' (available: {available}); choose one with --layer"),
        ),
        o::Error::InvalidData(m) => Error::parameter(m),
        // OpenImageIO is loaded on first use; a machine without it fails here, not at start.
        o::Error::Unavailable { path, message } => Error::unsupported(&path, message),
        other => Error::parameter(other.to_string()),
    }
}

/// Channel `name` (case-insensitive, as `exr_file` finds them).
fn channel<T: o::Sample>(d: &o::ImageData<T>, name: &str) -> Option<usize> {
    d.channels.iter().position(|c| c.eq_ignore_ascii_case(name))
}

/// The built-in space the samples are in when nothing overrides it (DESIGN.md).
fn default_space<T: o::Sample>(path: &Path, d: &o::ImageData<T>, overridden: bool) -> Result<ColourSpace> {
    // DESIGN.md "Pixels and colour": 8/16-bit files are display-referred sRGB.
    if d.sample_format.is_integer() {
        return Ok(ColourSpace::Srgb);
    }
    // EXR `chromaticities` is float[8]: red, green, blue, white xy (OpenEXR ImfChromaticities).
    let Some(v) = d.attribute("chromaticities").and_then(|a| a.as_floats()).filter(|v| v.len() == 8) else {
        return Ok(ColourSpace::LinRec709);
    };
    let chroma =
        Chromaticities { red: [v[0], v[1]], green: [v[2], v[3]], blue: [v[4], v[5]], white: [v[6], v[7]] };
    for space in [ColourSpace::LinRec709, ColourSpace::AcesCg, ColourSpace::Aces2065_1] {
        // Same tolerance as `exr_file` (the attribute is f32).
        if chroma.approx_eq(&space.chromaticities().expect("linear space"), 2e-4) {
            return Ok(space);
        }
    }
    if overridden {
        return Ok(ColourSpace::LinRec709); // replaced by --input-space right after
    }
    Err(Error::unsupported(
        path,
        format!(
            "chromaticities attribute names primaries that are not built in ({chroma:?}); say what the \
             file is with --input-space, or use --ocio"
        ),
    ))
}

fn core_name(oiio_name: &str) -> &str {
    NAMES.iter().find(|(_, o)| *o == oiio_name).map_or(oiio_name, |(c, _)| c)
}

fn oiio_name(core_name: &str) -> &str {
    NAMES.iter().find(|(c, _)| *c == core_name).map_or(core_name, |(_, o)| o)
}

/// One OIIO attribute as the core's value; `None` for types the core does not carry.
fn attr_from_oiio(v: &o::AttrValue) -> Option<AttrValue> {
    use o::AttrValue as A;
    Some(match v {
        A::String(s) => AttrValue::Text(s.clone()),
        A::Strings { values, .. } => AttrValue::TextList(values.clone()),
        A::Int(i) => AttrValue::Int(i64::from(*i)),
        A::UInt(u) => AttrValue::Int(i64::from(*u)),
        A::Float(f) => AttrValue::Float(f64::from(*f)),
        A::Double(f) => AttrValue::Float(*f),
        // OIIO's `rational2i` (TypeRational) is EXR's Rational (numerator, denominator).
        A::Ints { type_name, values } if type_name.starts_with("rational") && values.len() == 2 => {
            AttrValue::Rational(values[0], u32::try_from(values[1]).ok()?)
        }
        A::Ints { type_name, values } => AttrValue::Ints {
            type_name: type_name.clone(),
            values: values.iter().map(|&v| v.into()).collect(),
        },
        A::UInts { type_name, values } => AttrValue::Ints {
            type_name: type_name.clone(),
            values: values.iter().map(|&v| v.into()).collect(),
        },
        A::Floats { values, .. } => AttrValue::Floats(values.iter().map(|&v| v.into()).collect()),
        A::Doubles { values, .. } => AttrValue::Floats(values.clone()),
        _ => return None,
    })
}

/// The core's value as an OIIO attribute. Float arrays get the OIIO type of their
/// length, as `exr_file` maps them (2 V2f, 3 V3f, 9 M33f, 16 M44f).
fn attr_to_oiio(v: &AttrValue) -> Option<o::AttrValue> {
    use o::AttrValue as A;
    Some(match v {
        AttrValue::Text(t) => A::String(t.clone()),
        AttrValue::TextList(l) => A::Strings { type_name: format!("string[{}]", l.len()), values: l.clone() },
        AttrValue::Int(i) => A::Int(i32::try_from(*i).ok()?),
        AttrValue::Float(f) => A::Float(*f as f32),
        AttrValue::Rational(n, d) => {
            // TypeDesc::fromstring spells TypeRational "rational" (it prints as "rational2i").
            A::Ints { type_name: "rational".into(), values: vec![*n, i32::try_from(*d).ok()?] }
        }
        AttrValue::Floats(f) => {
            let type_name = match f.len() {
                2 => "vector2".to_string(),
                3 => "vector".to_string(),
                9 => "matrix33".to_string(),
                16 => "matrix".to_string(),
                n => format!("float[{n}]"),
            };
            A::Floats { type_name, values: f.iter().map(|&v| v as f32).collect() }
        }
        // SMPTE time code is unsigned in OIIO (TypeTimeCode = uint[2]); so are `uint*` types.
        AttrValue::Ints { type_name, values }
            if (type_name == "timecode" || type_name.starts_with("uint"))
                && values.iter().all(|&v| v >= 0) =>
        {
            let values = values.iter().map(|&v| u32::try_from(v).ok()).collect::<Option<Vec<_>>>()?;
            A::UInts { type_name: type_name.clone(), values }
        }
        AttrValue::Ints { type_name, values } => {
            let values = values.iter().map(|&v| i32::try_from(v).ok()).collect::<Option<Vec<_>>>()?;
            A::Ints { type_name: type_name.clone(), values }
        }
    })
}

/// The carried attributes of an OIIO image, in the core's names.
pub fn attributes_from_oiio(attrs: &[(String, o::AttrValue)]) -> Attributes {
    attrs
        .iter()
        .filter(|(n, _)| !is_structural(n))
        .filter_map(|(n, v)| Some((core_name(n).to_string(), attr_from_oiio(v)?)))
        .collect()
}

/// The two sample types OpenImageIO hands over ([`o::read_image_as_stored`]) and takes
/// ([`o::write_image`]): `f32`, or the file's own half floats. Half rows are converted
/// here, row by row on rayon and fused with the channel reordering, instead of in
/// OpenImageIO's serial conversion pass (issue 4 "Speed": overhead must be copies only).
trait Samples: o::Sample {
    /// `row` as `f32`: itself, or converted into `scratch`.
    fn as_f32<'a>(row: &'a [Self], scratch: &'a mut Vec<f32>) -> &'a [f32];
    /// Fills `out` with the `f32` samples `fill` writes: directly, or through `scratch`.
    fn fill(out: &mut [Self], scratch: &mut Vec<f32>, fill: impl FnOnce(&mut [f32]));
}

impl Samples for f32 {
    fn as_f32<'a>(row: &'a [f32], _: &'a mut Vec<f32>) -> &'a [f32] {
        row
    }
    fn fill(out: &mut [f32], _: &mut Vec<f32>, fill: impl FnOnce(&mut [f32])) {
        fill(out)
    }
}

impl Samples for half::f16 {
    fn as_f32<'a>(row: &'a [half::f16], scratch: &'a mut Vec<f32>) -> &'a [f32] {
        use half::slice::HalfFloatSliceExt;
        scratch.resize(row.len(), 0.0);
        // Exact (every half is an f32); vectorised (F16C when the CPU has it).
        row.convert_to_f32_slice(scratch);
        scratch
    }
    fn fill(out: &mut [half::f16], scratch: &mut Vec<f32>, fill: impl FnOnce(&mut [f32])) {
        use half::slice::HalfFloatSliceExt;
        scratch.resize(out.len(), 0.0);
        fill(scratch);
        // Round to nearest even, as OpenImageIO's (Imath's) float → half and the `exr` crate.
        out.convert_from_f32_slice(scratch);
    }
}

/// RGB (from channels `rgb`) and alpha (from channel `a`) of `n`-channel interleaved
/// samples, `w` pixels a row, converted and reordered in one parallel pass over rows.
fn planes<T: Samples>(
    data: &[T],
    (w, h, n): (usize, usize, usize),
    rgb: [usize; 3],
    a: Option<usize>,
) -> (Vec<[f32; 3]>, Option<Vec<f32>>) {
    // Zeroed allocations (calloc): their pages are first touched by the writes below.
    let mut out = vec![[0.0f32; 3]; w * h];
    let mut alpha = a.map(|_| vec![0.0f32; w * h]);
    let (w1, [r, g, b]) = (w.max(1), rgb);
    let rows = out.par_chunks_mut(w1).zip(data.par_chunks(w1 * n));
    match (alpha.as_mut(), a) {
        (Some(alpha), Some(ai)) => {
            rows.zip(alpha.par_chunks_mut(w1)).for_each_init(Vec::new, |scratch, ((o, src), al)| {
                let src = T::as_f32(src, scratch);
                for ((o, al), px) in o.iter_mut().zip(al).zip(src.chunks_exact(n)) {
                    *o = [px[r], px[g], px[b]];
                    *al = px[ai];
                }
            })
        }
        _ => rows.for_each_init(Vec::new, |scratch, (o, src)| {
            let src = T::as_f32(src, scratch);
            for (o, px) in o.iter_mut().zip(src.chunks_exact(n)) {
                *o = [px[r], px[g], px[b]];
            }
        }),
    }
    (out, alpha)
}

/// Reads `path` (subimage 0, or `layer`) into an [`Image`].
pub fn read(path: &Path, layer: Option<&str>, limits: &Limits, space_given: bool) -> Result<Image> {
    // Headers first (no pixels decoded), so a huge plate fails before any allocation.
    let subs = o::list_subimages(path).map_err(map_error)?;
    for s in &subs {
        // OIIO reads the subimage as float channels, then the image is made from them.
        let bpp = 4 * s.channels.len().max(4) as u64 + crate::limits::IMAGE_BYTES_PER_PIXEL;
        check_size(path, s.data_window.width as usize, s.data_window.height as usize, limits, bpp)?;
    }
    let is_exr = subs.first().is_some_and(|s| s.format_name == "openexr");
    // `--layer` applies to files that have layers or named parts; a plain single-layer
    // file (a still A/A* beside a multi-layer plate B) is read as it is.
    let layered = subs.len() > 1
        || subs.iter().any(|s| s.name.is_some() || s.layers().iter().any(|l| !l.name.is_empty()));
    let layer = layer.filter(|_| layered);
    match o::read_image_as_stored(path, layer).map_err(map_error)? {
        o::StoredImage::Half(d) => to_image(path, d, &subs, is_exr, space_given),
        o::StoredImage::Float(d) => to_image(path, d, &subs, is_exr, space_given),
    }
}

/// The [`Image`] of what OpenImageIO read (`subs`: the file's subimages, for messages).
fn to_image<T: Samples>(
    path: &Path,
    d: o::ImageData<T>,
    subs: &[o::SubimageInfo],
    is_exr: bool,
    space_given: bool,
) -> Result<Image> {
    let (w, h) = (d.width as usize, d.height as usize);
    let n = d.channels.len();
    let rgb_channels = match (channel(&d, "R"), channel(&d, "G"), channel(&d, "B"), channel(&d, "Y")) {
        (Some(r), Some(g), Some(b), _) => [r, g, b],
        (_, _, _, Some(y)) => [y, y, y],
        _ => {
            let layers: Vec<String> = subs
                .iter()
                .flat_map(|s| s.layers())
                .filter(|l| !l.name.is_empty())
                .map(|l| format!("{} ({})", l.name, l.channels.join(",")))
                .collect();
            return Err(Error::unsupported(
                path,
                format!(
                    "no R, G, B or Y channels (have {}){}",
                    d.channels.join(", "),
                    if layers.is_empty() {
                        String::new()
                    } else {
                        format!("; pick a layer with --layer: {}", layers.join(", "))
                    }
                ),
            ));
        }
    };
    let (rgb, alpha) = planes(&d.data, (w, h, n), rgb_channels, channel(&d, "A"));
    let mut img = Image::from_rgb(w, h, rgb, default_space(path, &d, space_given)?)?;
    img.set_alpha(alpha)?;
    let (dw, fw) = (d.data_window, d.display_window);
    let trivial = dw == fw && dw.x == 0 && dw.y == 0;
    if is_exr || !trivial {
        img.windows = Some(Windows {
            data_origin: [dw.x, dw.y],
            display: [fw.x, fw.y, fw.width as i32, fw.height as i32],
        });
    }
    img.attributes = attributes_from_oiio(&d.attributes);
    Ok(img)
}

/// Rounds to the `bits`-bit grid of an integer format (clamped to [0, 1]), as `raster`.
fn quantise(v: f32, max: f32) -> f32 {
    (v.clamp(0.0, 1.0) * max).round() / max
}

/// Writes `img` to `tmp` (named like `dest`, whose extension picks OIIO's writer).
pub fn write(tmp: &Path, dest: &Path, img: &Image, options: &WriteOptions) -> Result<()> {
    let format = super::Format::from_path(dest)?;
    let float_file = matches!(format, super::Format::Exr)
        || dest.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("hdr"));
    let alpha = img.alpha().filter(|_| format != super::Format::Jpeg);
    let names: &[&str] = if alpha.is_some() { &["R", "G", "B", "A"] } else { &["R", "G", "B"] };
    let max = if options.eight_bit || format == super::Format::Jpeg { 255.0 } else { 65535.0 };
    let opts = o::WriteOptions {
        half: options.half,
        compression: (format == super::Format::Exr).then(|| options.compression.name().to_string()),
        format: None,
        // Integer formats get the --depth they were asked for (JPEG: 8).
        bits: (!float_file).then_some(if max == 255.0 { 8 } else { 16 }),
    };
    // A half EXR gets half samples (converted here, in parallel), so OpenImageIO writes
    // them as they are; everything else gets f32 and OpenImageIO's conversion.
    if format == super::Format::Exr && options.half {
        let d = interleaved::<half::f16>(img, alpha, names, super::half_range);
        o::write_image(tmp, &with_metadata(d, img, options, float_file), &opts).map_err(map_error)
    } else {
        let q = |v: f32| if float_file { v } else { quantise(v, max) };
        let d = interleaved::<f32>(img, alpha, names, q);
        o::write_image(tmp, &with_metadata(d, img, options, float_file), &opts).map_err(map_error)
    }
}

/// `img`'s RGB (and `alpha`) as interleaved `T` samples through `q`, one parallel pass
/// over rows.
fn interleaved<T: Samples>(
    img: &Image,
    alpha: Option<&[f32]>,
    names: &[&str],
    q: impl Fn(f32) -> f32 + Sync,
) -> o::ImageData<T> {
    let (w, h) = img.dimensions();
    let mut d = o::ImageData::<T>::zeroed(w as u32, h as u32, names);
    let (n, w1) = (names.len(), w.max(1));
    d.data.par_chunks_mut(w1 * n).zip(img.pixels().par_chunks(w1)).enumerate().for_each_init(
        Vec::new,
        |scratch, (y, (out, rgb))| {
            T::fill(out, scratch, |out| match alpha.map(|a| &a[y * w1..][..rgb.len()]) {
                Some(a) => {
                    for ((o, p), &a) in out.chunks_exact_mut(4).zip(rgb).zip(a) {
                        o.copy_from_slice(&[q(p[0]), q(p[1]), q(p[2]), q(a)]);
                    }
                }
                None => {
                    for (o, p) in out.chunks_exact_mut(3).zip(rgb) {
                        o.copy_from_slice(&[q(p[0]), q(p[1]), q(p[2])]);
                    }
                }
            })
        },
    );
    d
}

/// `d` with `img`'s windows, carried attributes, provenance (`options`) and, for float
/// files in a linear space, chromaticities.
fn with_metadata<T: o::Sample>(
    mut d: o::ImageData<T>,
    img: &Image,
    options: &WriteOptions,
    float_file: bool,
) -> o::ImageData<T> {
    if let Some(win) = img.windows {
        d.data_window.x = win.data_origin[0];
        d.data_window.y = win.data_origin[1];
        let [x, y, fw, fh] = win.display;
        d.display_window = o::Window { x, y, width: fw.max(1) as u32, height: fh.max(1) as u32 };
    }
    for (k, v) in img.attributes.iter().chain(&options.extra_attributes) {
        if is_structural(k) {
            continue;
        }
        if let Some(v) = attr_to_oiio(v) {
            d.set_attribute(oiio_name(k), v);
        }
    }
    // Chromaticities from the space, as `exr_file` writes them (none for srgb files and raw).
    if let Some(c) = img.space.chromaticities().filter(|_| img.space.is_linear() && float_file) {
        let values =
            [c.red, c.green, c.blue, c.white].iter().flat_map(|p| [p[0] as f32, p[1] as f32]).collect();
        d.set_attribute("chromaticities", o::AttrValue::Floats { type_name: "float[8]".into(), values });
    }
    d
}

/// The largest data window of `path`'s subimages, from the headers only.
pub fn probe_size(path: &Path) -> Result<(usize, usize)> {
    let subs = o::list_subimages(path).map_err(map_error)?;
    Ok(subs.iter().map(|s| (s.data_window.width as usize, s.data_window.height as usize)).fold(
        (0, 0),
        |a, b| {
            if b.0.saturating_mul(b.1) > a.0.saturating_mul(a.1) {
                b
            } else {
                a
            }
        },
    ))
}
