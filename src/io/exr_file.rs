//! OpenEXR through the `exr` crate: half/float/uint channels of any compression the
//! crate reads, RGB / RGBA / Y layouts, data and display windows and header
//! attributes kept on the way through, chromaticities used to pick the colour space.

use super::exr_zip::{recompress, Zip};
use super::{ExrCompression, WriteOptions};
use crate::colour::{Chromaticities, ColourSpace};
use crate::error::{Error, Result};
use crate::image::{AttrValue, Attributes, Image, Windows};
use crate::limits::{Limits, IMAGE_BYTES_PER_PIXEL};
use exr::meta::attribute::{AttributeValue, Text};
use exr::prelude::{self as x, ReadChannels, ReadLayers, WritableImage};
use std::collections::HashMap;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// Whether every channel is half, the compression and the pixel count of the first part,
/// from the header alone (for `--io auto`, `super::auto`); `None` if unreadable.
#[cfg(feature = "oiio")]
pub fn summary(path: &Path) -> Option<(bool, ExrCompression, usize)> {
    let meta = x::MetaData::read_from_file(path, false).ok()?;
    let h = meta.headers.first()?;
    let half = h.channels.list.iter().all(|c| c.sample_type == x::SampleType::F16);
    let compression = match h.compression {
        x::Compression::Uncompressed => ExrCompression::None,
        x::Compression::RLE => ExrCompression::Rle,
        x::Compression::ZIP1 => ExrCompression::Zips,
        x::Compression::ZIP16 => ExrCompression::Zip,
        x::Compression::PIZ => ExrCompression::Piz,
        x::Compression::PXR24 => ExrCompression::Pxr24,
        x::Compression::B44 => ExrCompression::B44,
        x::Compression::B44A => ExrCompression::B44a,
        _ => return None,
    };
    Some((half, compression, h.layer_size.area()))
}

/// Reads the first part that has R, G, B (or Y) channels.
pub fn read(path: &Path, limits: &Limits) -> Result<Image> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    read_from(std::io::BufReader::new(file), path, limits)
}

/// The largest part's size, from the headers only.
pub fn probe_size(path: &Path) -> Result<(usize, usize)> {
    let meta = x::MetaData::read_from_file(path, false).map_err(|e| decode_error(path, e))?;
    Ok(meta.headers.iter().map(|h| (h.layer_size.width(), h.layer_size.height())).fold((0, 0), |a, b| {
        if b.0.saturating_mul(b.1) > a.0.saturating_mul(a.1) {
            b
        } else {
            a
        }
    }))
}

/// [`read`] from any seekable byte source (the fuzz target feeds bytes); `path` names
/// the source in errors.
pub fn read_from(mut source: impl Read + Seek, path: &Path, limits: &Limits) -> Result<Image> {
    // Read only the headers first so that a huge plate fails before any allocation: the
    // crate holds every channel of every part, then the image is made from them.
    let meta = x::MetaData::read_from_buffered(&mut source, false).map_err(|e| decode_error(path, e))?;
    let mut bytes = 0u64;
    for header in &meta.headers {
        let (w, h) = (header.layer_size.width(), header.layer_size.height());
        let n = limits.check_pixels(path, w, h)? as u64;
        let per_pixel: u64 =
            header.channels.list.iter().map(|c| c.sample_type.bytes_per_sample() as u64).sum();
        bytes = bytes.saturating_add(n.saturating_mul(per_pixel + IMAGE_BYTES_PER_PIXEL));
    }
    limits.check_memory(path, "reading this image", bytes)?;
    source.seek(SeekFrom::Start(0)).map_err(|e| Error::io(path, e))?;
    let image = x::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(source)
        .map_err(|e| decode_error(path, e))?;

    let find = |layer: &x::Layer<x::AnyChannels<x::FlatSamples>>, name: &str| {
        layer.channel_data.list.iter().position(|c| c.name.eq_case_insensitive(name))
    };
    let mut names_seen = Vec::new();
    for layer in &image.layer_data {
        let (w, h) = (layer.size.width(), layer.size.height());
        let rgb = [find(layer, "R"), find(layer, "G"), find(layer, "B")];
        let y = find(layer, "Y");
        let channels: Vec<usize> = match (rgb, y) {
            ([Some(r), Some(g), Some(b)], _) => vec![r, g, b],
            (_, Some(y)) => vec![y, y, y],
            _ => {
                names_seen.extend(layer.channel_data.list.iter().map(|c| c.name.to_string()));
                continue;
            }
        };
        let values: Vec<Vec<f32>> = channels
            .iter()
            .map(|&c| layer.channel_data.list[c].sample_data.values_as_f32().collect())
            .collect();
        // Subsampled channels (x/y sampling > 1, as in luminance/chroma files) hold fewer
        // samples than pixels.
        if let Some(c) = channels.iter().chain(find(layer, "A").iter()).find(|&&c| {
            let s = layer.channel_data.list[c].sampling;
            s.x() != 1 || s.y() != 1
        }) {
            return Err(Error::unsupported(
                path,
                format!(
                    "channel {} is subsampled; convert the file to full-resolution RGB",
                    layer.channel_data.list[*c].name
                ),
            ));
        }
        if values.iter().any(|v| v.len() != w * h) {
            return Err(Error::decoding(path, "a channel holds fewer samples than the part's size"));
        }
        let rgb_px: Vec<[f32; 3]> = (0..w * h).map(|i| [values[0][i], values[1][i], values[2][i]]).collect();
        let space = space_from_chromaticities(path, image.attributes.chromaticities)?;
        let mut out = Image::from_rgb(w, h, rgb_px, space)?;
        if let Some(a) = find(layer, "A") {
            out.set_alpha(Some(layer.channel_data.list[a].sample_data.values_as_f32().collect()))?;
        }
        let dw = image.attributes.display_window;
        out.windows = Some(Windows {
            data_origin: [layer.attributes.layer_position.x(), layer.attributes.layer_position.y()],
            display: [dw.position.x(), dw.position.y(), dw.size.width() as i32, dw.size.height() as i32],
        });
        out.attributes = collect_attributes(&image.attributes, &layer.attributes);
        return Ok(out);
    }
    Err(Error::unsupported(
        path,
        format!(
            "no part has R, G, B or Y channels (channels found: {}); multi-layer files need a layer \
             with plain RGB",
            if names_seen.is_empty() { "none".to_string() } else { names_seen.join(", ") }
        ),
    ))
}

fn decode_error(path: &Path, e: x::Error) -> Error {
    match e {
        x::Error::Io(io) if io.kind() == std::io::ErrorKind::NotFound => Error::io(path, io),
        x::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::decoding(path, "truncated EXR file (ends before its pixel data); re-export or re-copy it")
        }
        x::Error::Io(io) => Error::io(path, io),
        x::Error::NotSupported(m) => Error::unsupported(path, format!("EXR feature not supported: {m}")),
        // The crate's word for a file that ends early (bad-input table: truncated EXR).
        x::Error::Invalid(m) if m.contains("missing bytes") => {
            Error::decoding(path, "truncated EXR file (ends before its pixel data); re-export or re-copy it")
        }
        x::Error::Invalid(m) => Error::decoding(path, format!("damaged or not an EXR file: {m}")),
        x::Error::Aborted => Error::decoding(path, "reading was aborted"),
    }
}

/// The built-in space an EXR `chromaticities` attribute names (DESIGN.md: AP0 ⇒
/// `aces2065-1`; no attribute ⇒ `lin_rec709`).
fn space_from_chromaticities(path: &Path, c: Option<x::attribute::Chromaticities>) -> Result<ColourSpace> {
    let Some(c) = c else { return Ok(ColourSpace::LinRec709) };
    let v = |p: x::Vec2<f32>| [p.x() as f64, p.y() as f64];
    let chroma = Chromaticities { red: v(c.red), green: v(c.green), blue: v(c.blue), white: v(c.white) };
    for space in [ColourSpace::LinRec709, ColourSpace::AcesCg, ColourSpace::Aces2065_1] {
        if chroma.approx_eq(&space.chromaticities().expect("linear space"), 2e-4) {
            return Ok(space);
        }
    }
    Err(Error::unsupported(
        path,
        format!(
            "chromaticities attribute names primaries that are not built in ({chroma:?}); say what the \
             file is with --input-space, or use --ocio"
        ),
    ))
}

fn attr_from_exr(v: &AttributeValue) -> Option<AttrValue> {
    use AttributeValue as A;
    Some(match v {
        A::Text(t) => AttrValue::Text(t.to_string()),
        A::TextVector(l) => AttrValue::TextList(l.iter().map(|t| t.to_string()).collect()),
        A::F32(f) => AttrValue::Float(*f as f64),
        A::F64(f) => AttrValue::Float(*f),
        A::I32(i) => AttrValue::Int(*i as i64),
        A::Rational((n, d)) => AttrValue::Rational(*n, *d),
        A::Matrix3x3(m) => AttrValue::Floats(m.iter().map(|f| *f as f64).collect()),
        A::Matrix4x4(m) => AttrValue::Floats(m.iter().map(|f| *f as f64).collect()),
        A::FloatVec2(p) => AttrValue::Floats(vec![p.x() as f64, p.y() as f64]),
        A::FloatVec3((a, b, c)) => AttrValue::Floats(vec![*a as f64, *b as f64, *c as f64]),
        _ => return None,
    })
}

fn attr_to_exr(v: &AttrValue) -> Option<AttributeValue> {
    use AttributeValue as A;
    Some(match v {
        AttrValue::Text(t) => A::Text(Text::new_or_none(t)?),
        AttrValue::TextList(l) => A::TextVector(l.iter().filter_map(Text::new_or_none).collect()),
        AttrValue::Float(f) => A::F32(*f as f32),
        AttrValue::Int(i) => A::I32(i32::try_from(*i).ok()?),
        AttrValue::Rational(n, d) => A::Rational((*n, *d)),
        // Written only by the OpenImageIO backend (`src/io/oiio.rs`), which knows the types.
        AttrValue::Ints { .. } => return None,
        AttrValue::Floats(f) => match f.len() {
            2 => A::FloatVec2(x::Vec2(f[0] as f32, f[1] as f32)),
            3 => A::FloatVec3((f[0] as f32, f[1] as f32, f[2] as f32)),
            9 => A::Matrix3x3(std::array::from_fn(|i| f[i] as f32)),
            16 => A::Matrix4x4(std::array::from_fn(|i| f[i] as f32)),
            _ => return None,
        },
    })
}

/// SMPTE time code as OpenImageIO keeps it (`timecode`: the TV60-packed time and the
/// user data, SMPTE 12M), so that both I/O backends carry it the same way.
fn time_code_attr(t: &x::attribute::TimeCode) -> Option<AttrValue> {
    let time = t.pack_time_as_tv60_u32().ok()?;
    Some(AttrValue::Ints {
        type_name: "timecode".into(),
        values: vec![time.into(), t.pack_user_data_as_u32().into()],
    })
}

fn time_code_from(v: &AttrValue) -> Option<x::attribute::TimeCode> {
    match v {
        AttrValue::Ints { values, .. } if values.len() == 2 => {
            let (time, user) = (u32::try_from(values[0]).ok()?, u32::try_from(values[1]).ok()?);
            Some(x::attribute::TimeCode::from_tv60_time(time, user))
        }
        _ => None,
    }
}

/// Film key code as OpenImageIO keeps it (`keycode`: seven integers in the EXR order).
fn key_code_attr(k: &x::attribute::KeyCode) -> AttrValue {
    let v = [
        k.film_manufacturer_code,
        k.film_type,
        k.film_roll_prefix,
        k.count,
        k.perforation_offset,
        k.perforations_per_frame,
        k.perforations_per_count,
    ];
    AttrValue::Ints { type_name: "keycode".into(), values: v.iter().map(|&i| i.into()).collect() }
}

/// Header attributes worth carrying: custom ones plus the common named ones.
fn collect_attributes(shared: &x::ImageAttributes, own: &x::LayerAttributes) -> Attributes {
    let mut out: Attributes = Vec::new();
    let mut push_map = |m: &HashMap<Text, AttributeValue>| {
        let mut items: Vec<_> =
            m.iter().filter_map(|(k, v)| Some((k.to_string(), attr_from_exr(v)?))).collect();
        items.sort_by(|a, b| a.0.cmp(&b.0));
        out.extend(items);
    };
    push_map(&shared.other);
    push_map(&own.other);
    let text = |t: &Option<Text>| t.as_ref().map(|t| AttrValue::Text(t.to_string()));
    let float = |f: &Option<f32>| f.map(|f| AttrValue::Float(f as f64));
    let named = [
        ("owner", text(&own.owner)),
        ("comments", text(&own.comments)),
        ("capDate", text(&own.capture_date)),
        ("software", text(&own.software_name)),
        ("utcOffset", float(&own.utc_offset)),
        ("expTime", float(&own.exposure)),
        ("aperture", float(&own.aperture)),
        ("isoSpeed", float(&own.iso_speed)),
        ("framesPerSecond", own.frames_per_second.map(|(n, d)| AttrValue::Rational(n, d))),
        (
            "worldToCamera",
            own.world_to_camera.map(|m| AttrValue::Floats(m.iter().map(|f| *f as f64).collect())),
        ),
        (
            "worldToNDC",
            own.world_to_normalized_device.map(|m| AttrValue::Floats(m.iter().map(|f| *f as f64).collect())),
        ),
        ("whiteLuminance", float(&own.white_luminance)),
        ("adoptedNeutral", own.adopted_neutral.map(|v| AttrValue::Floats(vec![v.x() as f64, v.y() as f64]))),
        ("renderingTransform", text(&own.rendering_transform_name)),
        ("lookModTransform", text(&own.look_modification_transform_name)),
        ("xDensity", float(&own.horizontal_density)),
        ("longitude", float(&own.longitude)),
        ("latitude", float(&own.latitude)),
        ("altitude", float(&own.altitude)),
        ("focus", float(&own.focus)),
        ("wrapmodes", text(&own.wrap_mode_name)),
        ("view", text(&own.view_name)),
        ("near", float(&own.near_clip_plane)),
        ("far", float(&own.far_clip_plane)),
        ("fieldOfViewHorizontal", float(&own.horizontal_field_of_view)),
        ("fieldOfViewVertical", float(&own.vertical_field_of_view)),
        (
            "multiView",
            own.multi_view_names
                .as_ref()
                .map(|v| AttrValue::TextList(v.iter().map(|t| t.to_string()).collect())),
        ),
        ("keyCode", own.film_key_code.map(|k| key_code_attr(&k))),
        ("timeCode", shared.time_code.and_then(|t| time_code_attr(&t))),
    ];
    out.extend(named.into_iter().filter_map(|(k, v)| Some((k.to_string(), v?))));
    out
}

/// Writes RGB(A) as one scan-line part, half or float, with the chosen compression.
/// ZIP and ZIPS are written uncompressed by the `exr` crate and compressed here in
/// parallel ([`super::exr_zip`]: the same pixels, faster).
pub fn write(path: &Path, img: &Image, options: &WriteOptions) -> Result<()> {
    let zip = match options.compression {
        ExrCompression::Zip => Some(Zip::Lines16),
        ExrCompression::Zips => Some(Zip::Single),
        _ => None,
    };
    let bytes = match zip {
        Some(zip) => {
            let raw =
                encode(path, img, &WriteOptions { compression: ExrCompression::None, ..options.clone() })?;
            match recompress(&raw, zip) {
                Some(bytes) => bytes,
                // Not the layout recompress expects (not seen): the crate's own writer.
                None => encode(path, img, options)?,
            }
        }
        None => encode(path, img, options)?,
    };
    write_sorted(path, bytes)
}

/// The EXR file of `img` as the `exr` crate writes it (header attributes unsorted).
fn encode(path: &Path, img: &Image, options: &WriteOptions) -> Result<Vec<u8>> {
    let (w, h) = img.dimensions();
    let samples = |values: Vec<f32>| {
        if options.half {
            x::FlatSamples::F16(
                values.into_iter().map(|v| half::f16::from_f32(super::half_range(v))).collect(),
            )
        } else {
            x::FlatSamples::F32(values)
        }
    };
    let mut channels = smallvec::SmallVec::<[x::AnyChannel<x::FlatSamples>; 4]>::new();
    for (c, name) in ["R", "G", "B"].iter().enumerate() {
        channels.push(x::AnyChannel::new(*name, samples(img.pixels().iter().map(|p| p[c]).collect())));
    }
    if let Some(a) = img.alpha() {
        channels.push(x::AnyChannel::new("A", samples(a.to_vec())));
    }
    let compression = match options.compression {
        ExrCompression::None => x::Compression::Uncompressed,
        ExrCompression::Rle => x::Compression::RLE,
        ExrCompression::Zips => x::Compression::ZIP1,
        ExrCompression::Zip => x::Compression::ZIP16,
        ExrCompression::Piz => x::Compression::PIZ,
        ExrCompression::Pxr24 => x::Compression::PXR24,
        ExrCompression::B44 => x::Compression::B44,
        ExrCompression::B44a => x::Compression::B44A,
        ExrCompression::Dwaa | ExrCompression::Dwab => {
            return Err(Error::unsupported(
                path,
                format!(
                    "{} compression is written only through OpenImageIO: build with --features oiio \
                     and pass --io oiio, or choose zip/piz",
                    options.compression.name()
                ),
            ))
        }
    };
    let encoding =
        x::Encoding { compression, blocks: x::Blocks::ScanLines, line_order: x::LineOrder::Increasing };
    let mut layer_attrs = x::LayerAttributes::default();
    let mut time_code = None;
    for (k, v) in img.attributes.iter().chain(options.extra_attributes.iter()) {
        let text = || match v {
            AttrValue::Text(t) => Text::new_or_none(t),
            _ => None,
        };
        let float = || match v {
            AttrValue::Float(f) => Some(*f as f32),
            _ => None,
        };
        match k.as_str() {
            "owner" => layer_attrs.owner = text(),
            "comments" => layer_attrs.comments = text(),
            "capDate" => layer_attrs.capture_date = text(),
            "software" => layer_attrs.software_name = text(),
            "utcOffset" => layer_attrs.utc_offset = float(),
            "expTime" => layer_attrs.exposure = float(),
            "aperture" => layer_attrs.aperture = float(),
            "isoSpeed" => layer_attrs.iso_speed = float(),
            "framesPerSecond" => {
                if let AttrValue::Rational(n, d) = v {
                    layer_attrs.frames_per_second = Some((*n, *d));
                }
            }
            "worldToCamera" | "worldToNDC" => {
                if let AttrValue::Floats(f) = v {
                    let m: Option<[f32; 16]> = (f.len() == 16).then(|| std::array::from_fn(|i| f[i] as f32));
                    if k == "worldToCamera" {
                        layer_attrs.world_to_camera = m;
                    } else {
                        layer_attrs.world_to_normalized_device = m;
                    }
                }
            }
            "whiteLuminance" => layer_attrs.white_luminance = float(),
            "adoptedNeutral" => {
                layer_attrs.adopted_neutral = match v {
                    AttrValue::Floats(f) if f.len() == 2 => Some(x::Vec2(f[0] as f32, f[1] as f32)),
                    _ => None,
                }
            }
            "renderingTransform" => layer_attrs.rendering_transform_name = text(),
            "lookModTransform" => layer_attrs.look_modification_transform_name = text(),
            "xDensity" => layer_attrs.horizontal_density = float(),
            "longitude" => layer_attrs.longitude = float(),
            "latitude" => layer_attrs.latitude = float(),
            "altitude" => layer_attrs.altitude = float(),
            "focus" => layer_attrs.focus = float(),
            "wrapmodes" => layer_attrs.wrap_mode_name = text(),
            "view" => layer_attrs.view_name = text(),
            "near" => layer_attrs.near_clip_plane = float(),
            "far" => layer_attrs.far_clip_plane = float(),
            "fieldOfViewHorizontal" => layer_attrs.horizontal_field_of_view = float(),
            "fieldOfViewVertical" => layer_attrs.vertical_field_of_view = float(),
            "multiView" => {
                if let AttrValue::TextList(l) = v {
                    layer_attrs.multi_view_names = Some(l.iter().filter_map(Text::new_or_none).collect());
                }
            }
            // OpenImageIO spells it `smpte:TimeCode`.
            "timeCode" | "smpte:TimeCode" => time_code = time_code_from(v).or(time_code),
            // The `exr` crate (1.74) writes 6 of a key code's 7 integers (it leaves out
            // perforationsPerFrame) and then cannot read its own file: not written here
            // (read, and written through OpenImageIO, `--io oiio`).
            "keyCode" | "smpte:KeyCode" => {}
            // Written from the image's own fields.
            "chromaticities" | "displayWindow" | "dataWindow" | "channels" | "compression" | "lineOrder"
            | "pixelAspectRatio" | "screenWindowCenter" | "screenWindowWidth" | "name" | "type"
            | "version" | "chunkCount" | "tiles" => {}
            // The rest of the standard names (envmap, preview, deepImageState, ...) describe
            // the file's own layout; the crate refuses them as custom attributes.
            _ if exr::meta::header::standard_names::ALL.contains(&k.as_bytes()) => {}
            _ => {
                if let (Some(name), Some(value)) = (Text::new_or_none(k), attr_to_exr(v)) {
                    layer_attrs.other.insert(name, value);
                }
            }
        }
    }
    let windows = img.windows.unwrap_or(Windows { data_origin: [0, 0], display: [0, 0, w as i32, h as i32] });
    layer_attrs.layer_position = x::Vec2(windows.data_origin[0], windows.data_origin[1]);
    let layer = x::Layer::new((w, h), layer_attrs, encoding, x::AnyChannels::sort(channels));
    let mut image = x::Image::from_layer(layer);
    let d = windows.display;
    image.attributes.display_window =
        x::IntegerBounds::new((d[0], d[1]), (d[2].max(1) as usize, d[3].max(1) as usize));
    image.attributes.time_code = time_code;
    image.attributes.chromaticities = img.space.chromaticities().filter(|_| img.space.is_linear()).map(|c| {
        let v = |p: [f64; 2]| x::Vec2(p[0] as f32, p[1] as f32);
        x::attribute::Chromaticities { red: v(c.red), green: v(c.green), blue: v(c.blue), white: v(c.white) }
    });
    let mut buf = std::io::Cursor::new(Vec::new());
    image.write().to_buffered(&mut buf).map_err(|e| match e {
        x::Error::Io(io) => Error::io(path, io),
        other => Error::encoding(path, other.to_string()),
    })?;
    Ok(buf.into_inner())
}

/// Writes EXR bytes whose header attributes are put in name order first: the `exr`
/// crate writes custom attributes in `HashMap` order, which changes from run to run,
/// and a batch must write the same bytes every time (DESIGN.md "Scale-out": a pure
/// function of its inputs; issue 5: byte-identical whatever the thread count). The
/// header keeps its length, so the chunk offsets after it stay valid.
pub(crate) fn write_sorted(path: &Path, mut bytes: Vec<u8>) -> Result<()> {
    sort_header_attributes(&mut bytes);
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

/// Sorts the attributes of a single-part EXR header in place (multi-part and
/// unparsable headers are left as they are).
fn sort_header_attributes(bytes: &mut [u8]) {
    const MULTIPART: u32 = 0x1000;
    if bytes.len() < 8 || bytes[..4] != [0x76, 0x2f, 0x31, 0x01] {
        return;
    }
    let flags = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    if flags & MULTIPART != 0 {
        return;
    }
    let cstr_end = |from: usize| bytes[from..].iter().position(|b| *b == 0).map(|n| from + n);
    let mut attrs: Vec<std::ops::Range<usize>> = Vec::new();
    let mut pos = 8;
    loop {
        let Some(name_end) = cstr_end(pos) else { return };
        if name_end == pos {
            break; // the empty name ends the header
        }
        let Some(type_end) = cstr_end(name_end + 1) else { return };
        let size_at = type_end + 1;
        if size_at + 4 > bytes.len() {
            return;
        }
        let size =
            i32::from_le_bytes([bytes[size_at], bytes[size_at + 1], bytes[size_at + 2], bytes[size_at + 3]]);
        let Ok(size) = usize::try_from(size) else { return };
        let end = size_at + 4 + size;
        if end > bytes.len() {
            return;
        }
        attrs.push(pos..end);
        pos = end;
    }
    let start = 8;
    let name = |r: &std::ops::Range<usize>, b: &[u8]| {
        let e = b[r.start..].iter().position(|c| *c == 0).unwrap_or(0);
        b[r.start..r.start + e].to_vec()
    };
    let mut order: Vec<(Vec<u8>, std::ops::Range<usize>)> =
        attrs.into_iter().map(|r| (name(&r, bytes), r)).collect();
    order.sort_by(|a, b| a.0.cmp(&b.0));
    let sorted: Vec<u8> = order.iter().flat_map(|(_, r)| bytes[r.clone()].to_vec()).collect();
    bytes[start..start + sorted.len()].copy_from_slice(&sorted);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pixels that compress (smooth), do not (hashed noise: raw blocks), or mix.
    fn zip_case(w: usize, h: usize, noise: f32, alpha: bool, origin: [i32; 2]) -> Image {
        let mut img = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
            let n = ((x * 7919 + y * 104_729) % 1013) as f32 / 1013.0;
            [x as f32 * 0.01 + noise * n, y as f32 * 0.02, 0.5 + noise * (1.0 - n)]
        });
        if alpha {
            img.set_alpha(Some((0..w * h).map(|i| (i % 3) as f32 * 0.5).collect())).unwrap();
        }
        img.windows = Some(Windows { data_origin: origin, display: [0, 0, w as i32 + 40, h as i32 + 40] });
        img
    }

    #[test]
    fn parallel_zip_blocks_decode_to_the_bytes_of_the_crates_own_zip_writer() {
        let path = Path::new("unused.exr");
        for (w, h, noise, alpha, origin) in [
            (1usize, 1usize, 0.0f32, false, [0, 0]),
            (37, 17, 0.0, true, [0, 0]),
            (64, 33, 1.0, false, [5, -7]),
            (20, 16, 0.3, true, [-3, 11]),
        ] {
            let img = zip_case(w, h, noise, alpha, origin);
            for half in [false, true] {
                for (ours, theirs) in [
                    (ExrCompression::Zip, x::Compression::ZIP16),
                    (ExrCompression::Zips, x::Compression::ZIP1),
                ] {
                    let options = WriteOptions { half, compression: ours, ..WriteOptions::default() };
                    let raw = encode(
                        path,
                        &img,
                        &WriteOptions { compression: ExrCompression::None, ..options.clone() },
                    )
                    .unwrap();
                    let zip = if ours == ExrCompression::Zip { Zip::Lines16 } else { Zip::Single };
                    let fast = recompress(&raw, zip).expect("the crate's uncompressed layout");
                    let crate_zip = encode(path, &img, &options).unwrap();
                    // Another deflate (zlib-rs, not the crate's miniz_oxide): the same
                    // header, and every block decodes to the same raw bytes.
                    let ours = super::super::exr_zip::decoded_blocks(&fast, &raw, zip).expect("ours");
                    let crates =
                        super::super::exr_zip::decoded_blocks(&crate_zip, &raw, zip).expect("crate's");
                    let case = format!("{w}x{h} half {half} {theirs:?}");
                    assert_eq!(ours.header, crates.header, "{case}");
                    assert_eq!(ours.decoded.len(), ours.raw.len(), "{case}");
                    assert!(ours.decoded == ours.raw, "{case}: our blocks decode to other bytes");
                    assert!(crates.decoded == crates.raw, "{case}: the test's decoder is wrong");
                    // Never larger than the uncompressed file (a block that does not shrink
                    // is stored raw). The size differs from the crate's either way on these
                    // tiny cases (7 % larger to 13 % smaller); on a 1024² float face both
                    // give 0.946 of the raw size.
                    assert!(fast.len() <= raw.len(), "{case}: {} > {} bytes", fast.len(), raw.len());
                }
            }
        }
    }

    #[test]
    fn parallel_zip_files_read_back_exactly() {
        let dir = std::env::temp_dir().join(format!("cosmetic-zip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let img = zip_case(53, 41, 0.5, true, [2, 3]);
        for compression in [ExrCompression::Zip, ExrCompression::Zips] {
            let path = dir.join(format!("{}.exr", compression.name()));
            write(&path, &img, &WriteOptions { compression, ..WriteOptions::default() }).unwrap();
            let back = read(&path, &Limits::default()).unwrap();
            assert_eq!(back.pixels(), img.pixels());
            assert_eq!(back.alpha(), img.alpha());
            let meta = x::MetaData::read_from_file(&path, false).unwrap();
            let want =
                if compression == ExrCompression::Zip { x::Compression::ZIP16 } else { x::Compression::ZIP1 };
            assert_eq!(meta.headers[0].compression, want);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn attribute_order_does_not_depend_on_the_hash_map() {
        let mut img = Image::from_fn(8, 4, ColourSpace::LinRec709, |x, y| [x as f32, y as f32, 0.5]);
        for k in 0..20 {
            img.attributes.push((format!("custom/k{k}"), AttrValue::Int(k)));
        }
        let dir = tempfile::tempdir().unwrap();
        let mut files = Vec::new();
        for i in 0..4 {
            let p = dir.path().join(format!("{i}.exr"));
            write(&p, &img, &WriteOptions::default()).unwrap();
            files.push(std::fs::read(&p).unwrap());
            let back = read(&p, &Limits::default()).unwrap();
            assert_eq!(back.pixels(), img.pixels());
            assert!(back.attributes.iter().any(|(k, v)| k == "custom/k7" && *v == AttrValue::Int(7)));
        }
        assert!(files.windows(2).all(|w| w[0] == w[1]));
    }

    /// The standard header attributes a plate carries through a pipeline (SMPTE time and
    /// key codes, white luminance, camera and view data) come back as they went in.
    #[test]
    fn standard_attributes_round_trip() {
        let mut img = Image::from_fn(8, 4, ColourSpace::LinRec709, |x, y| [x as f32, y as f32, 0.5]);
        // 01:02:03:04 in TV60 packing (BCD digits), drop-frame bit 6 set; user data.
        let tc = (0x04 | 0x40) | (0x03 << 8) | (0x02 << 16) | (0x01 << 24);
        img.attributes = vec![
            (
                "timeCode".into(),
                AttrValue::Ints { type_name: "timecode".into(), values: vec![tc, 0x1234_5678] },
            ),
            ("whiteLuminance".into(), AttrValue::Float(100.0)),
            ("adoptedNeutral".into(), AttrValue::Floats(vec![0.3127, 0.329])),
            ("renderingTransform".into(), AttrValue::Text("RRT".into())),
            ("lookModTransform".into(), AttrValue::Text("LMT".into())),
            ("xDensity".into(), AttrValue::Float(72.0)),
            ("longitude".into(), AttrValue::Float(-122.5)),
            ("latitude".into(), AttrValue::Float(37.75)),
            ("altitude".into(), AttrValue::Float(12.0)),
            ("focus".into(), AttrValue::Float(3.5)),
            ("wrapmodes".into(), AttrValue::Text("clamp".into())),
            ("view".into(), AttrValue::Text("left".into())),
            ("multiView".into(), AttrValue::TextList(vec!["left".into(), "right".into()])),
            ("near".into(), AttrValue::Float(0.1)),
            ("far".into(), AttrValue::Float(1000.0)),
            ("fieldOfViewHorizontal".into(), AttrValue::Float(40.0)),
            ("fieldOfViewVertical".into(), AttrValue::Float(22.5)),
        ];
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("plate.exr");
        write(&p, &img, &WriteOptions::default()).unwrap();
        let back = read(&p, &Limits::default()).unwrap();
        for (k, v) in &img.attributes {
            let got = back.attributes.iter().find(|(n, _)| n == k).map(|(_, v)| v);
            let same = match (v, got) {
                (AttrValue::Float(a), Some(AttrValue::Float(b))) => (*a as f32) == (*b as f32),
                (AttrValue::Floats(a), Some(AttrValue::Floats(b))) => {
                    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (*p as f32) == (*q as f32))
                }
                (a, b) => Some(a) == b,
            };
            assert!(same, "{k}: wrote {v:?}, read {got:?}");
        }
        // A key code (read from OpenEXR files) is left out, so the file stays readable.
        let mut keyed = img.clone();
        let key = AttrValue::Ints { type_name: "keycode".into(), values: vec![1, 2, 3, 4, 5, 6, 7] };
        keyed.attributes.push(("keyCode".into(), key));
        let q = dir.path().join("keyed.exr");
        write(&q, &keyed, &WriteOptions::default()).unwrap();
        let back_keyed = read(&q, &Limits::default()).unwrap();
        assert!(back_keyed.attributes.iter().all(|(k, _)| k != "keyCode"));
        // The time code is the one the crate decodes: 01:02:03:04, drop frame.
        let meta = x::MetaData::read_from_file(&p, false).unwrap();
        let t = meta.headers[0].shared_attributes.time_code.expect("timeCode in the header");
        assert_eq!((t.hours, t.minutes, t.seconds, t.frame, t.drop_frame), (1, 2, 3, 4, true));
    }

    /// Half EXRs clamp samples beyond the half range to ±65504, never ±Inf (a plate that
    /// `cosmetic` would then refuse as input); in range they round as half floats do.
    #[test]
    fn half_output_clamps_to_the_half_range() {
        let mut img = Image::from_fn(4, 2, ColourSpace::LinRec709, |x, _| [1.0e6, -7.0e4, 0.25 * x as f32]);
        img.set_alpha(Some(vec![1.0e9; 8])).unwrap();
        assert_eq!(super::super::beyond_half(&img), 4 * 2 * 3);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("half.exr");
        write(&p, &img, &WriteOptions { half: true, ..WriteOptions::default() }).unwrap();
        let back = read(&p, &Limits::default()).unwrap();
        assert!(back.find_nonfinite().is_none());
        for (x, px) in back.pixels().iter().enumerate() {
            assert_eq!(px[0], 65504.0);
            assert_eq!(px[1], -65504.0);
            assert_eq!(px[2], 0.25 * (x % 4) as f32);
        }
        assert!(back.alpha().unwrap().iter().all(|a| *a == 65504.0));
    }
}
