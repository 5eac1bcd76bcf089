//! `cosmetic-oiio`: OpenImageIO 2.x for `cosmetic`, through a small C++ shim.
//!
//! Three layers, as in `libgit2-sys` → `git2`:
//!
//! 1. `shim/cosmetic_oiio.{h,cpp}`: an `extern "C"` shim over the OIIO C++ API. Every
//!    function catches every exception, returns a status code, and moves OIIO's error
//!    text into a thread-local slot that the Rust side reads and clears right after the
//!    call. OIIO keeps errors in two places, and the shim looks in the right one: the
//!    global `OIIO::geterror()` when a file cannot be opened or created (no object
//!    exists yet), the object's own `geterror()` for everything after.
//! 2. `raw` (private): bindgen output for that header only, committed as `src/sys.rs`
//!    (README.md "Bindings" explains why it is committed rather than generated).
//! 3. `handle` (private): owned handles `Input(NonNull<..>)`, `Spec(NonNull<..>)` with
//!    `Drop`, reasoned `Send`/`Sync`; and this module: plain Rust types, no handles.
//!
//! The public API is a few functions over plain data, so the core crate (which must not
//! link C++ by default) can call it behind its `oiio` feature without seeing OIIO:
//!
//! ```no_run
//! use cosmetic_oiio::{read_image, write_image, list_subimages, WriteOptions};
//! let plate = read_image("plate.exr", None)?;                 // subimage 0, all channels
//! let diffuse = read_image("aovs.exr", Some("diffuse"))?;     // channels diffuse.R/G/B → R/G/B
//! for s in list_subimages("aovs.exr")? {
//!     println!("{} {:?} layers {:?}", s.index, s.name, s.layers());
//! }
//! write_image("out.exr", &plate, &WriteOptions { half: true, compression: Some("piz".into()), ..Default::default() })?;
//! # Ok::<(), cosmetic_oiio::Error>(())
//! ```
//!
//! This crate does not depend on the core crate `cosmetic`; see `STUDIO_INTEGRATION.md`.

use std::path::{Path, PathBuf};

mod handle;

#[allow(dead_code, non_camel_case_types, non_upper_case_globals, clippy::all)]
mod raw {
    #[cfg(not(feature = "regen-bindings"))]
    include!("sys.rs");
    #[cfg(feature = "regen-bindings")]
    include!(concat!(env!("OUT_DIR"), "/sys.rs"));
}

use handle::{Failure, Input, Spec};

/// Errors of this crate: each names the file and carries OIIO's message.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The file does not exist.
    #[error("{}: no such file", path.display())]
    NotFound { path: PathBuf },
    /// OIIO could not open the file (unknown format, not an image, unreadable header).
    #[error("{}: cannot open: {message}", path.display())]
    Open { path: PathBuf, message: String },
    /// Opened, but the pixels could not be read (truncated or corrupt data).
    #[error("{}: cannot read: {message}", path.display())]
    Read { path: PathBuf, message: String },
    /// The file could not be written (no partial file is left behind).
    #[error("{}: cannot write: {message}", path.display())]
    Write { path: PathBuf, message: String },
    /// A kind of image this crate does not handle (deep, volumes, several subimages in a
    /// single-image format).
    #[error("{}: unsupported: {message}", path.display())]
    Unsupported { path: PathBuf, message: String },
    /// No subimage or channel layer of that name.
    #[error("{}: no layer or subimage named '{layer}' (available: {available})", path.display())]
    LayerNotFound { path: PathBuf, layer: String, available: String },
    /// An [`ImageData`] or attribute that does not describe a valid image.
    #[error("invalid image data: {0}")]
    InvalidData(String),
    /// A C++ exception caught in the shim (e.g. `std::bad_alloc` for a huge image).
    #[error("{}: C++ exception in OpenImageIO: {message}", path.display())]
    Cpp { path: PathBuf, message: String },
    /// OpenImageIO could not be loaded (it is loaded on first use: see [`is_loaded`]).
    #[error("{}: {message}", path.display())]
    Unavailable { path: PathBuf, message: String },
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    fn from_failure(f: Failure, path: &Path, stage: Stage) -> Error {
        let path = path.to_path_buf();
        let message = f.message;
        match f.code {
            handle::ERR_LOAD => Error::Unavailable { path, message },
            raw::COSMETIC_OIIO_ERR_UNSUPPORTED => Error::Unsupported { path, message },
            raw::COSMETIC_OIIO_ERR_INVALID_ARGUMENT => Error::InvalidData(message),
            raw::COSMETIC_OIIO_ERR_STD | raw::COSMETIC_OIIO_ERR_UNKNOWN => Error::Cpp { path, message },
            raw::COSMETIC_OIIO_ERR_OPEN if stage == Stage::Read => Error::Open { path, message },
            _ => match stage {
                Stage::Read => Error::Read { path, message },
                Stage::Write => Error::Write { path, message },
            },
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Stage {
    Read,
    Write,
}

/// OIIO's version: the headers the shim was built with and the library's number.
/// Loads OpenImageIO if it is not loaded yet (`("", 0)` when it cannot be loaded).
pub fn version() -> (String, i32) {
    handle::version()
}

/// The OpenImageIO version this crate was built against (pkg-config), known without
/// loading the library.
pub const BUILT_AGAINST: &str = env!("COSMETIC_OIIO_BUILT_AGAINST");

/// Whether this process has loaded OpenImageIO yet. It is loaded on the first call that
/// needs it (reading, writing, [`version`]), not at process start: linking Debian's
/// OIIO 2.4 costs ~0.3 s CPU and ~130 MB at start (README.md "Loaded on first use").
pub fn is_loaded() -> bool {
    handle::is_loaded()
}

/// A pixel rectangle: origin and size (OIIO's `x, y, width, height` or `full_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Window {
    pub x: i32,
    pub y: i32,
    pub width: u32,
    pub height: u32,
}

impl Window {
    /// A window at the origin.
    pub fn new(width: u32, height: u32) -> Window {
        Window { x: 0, y: 0, width, height }
    }
}

/// How samples are stored in the file (they are always read as `f32`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SampleFormat {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    Half,
    Float,
    Double,
    Unknown,
}

impl SampleFormat {
    fn from_base(b: i32) -> SampleFormat {
        match b {
            raw::COSMETIC_OIIO_BASE_UINT8 => SampleFormat::U8,
            raw::COSMETIC_OIIO_BASE_INT8 => SampleFormat::I8,
            raw::COSMETIC_OIIO_BASE_UINT16 => SampleFormat::U16,
            raw::COSMETIC_OIIO_BASE_INT16 => SampleFormat::I16,
            raw::COSMETIC_OIIO_BASE_UINT32 => SampleFormat::U32,
            raw::COSMETIC_OIIO_BASE_INT32 => SampleFormat::I32,
            raw::COSMETIC_OIIO_BASE_UINT64 => SampleFormat::U64,
            raw::COSMETIC_OIIO_BASE_INT64 => SampleFormat::I64,
            raw::COSMETIC_OIIO_BASE_HALF => SampleFormat::Half,
            raw::COSMETIC_OIIO_BASE_FLOAT => SampleFormat::Float,
            raw::COSMETIC_OIIO_BASE_DOUBLE => SampleFormat::Double,
            _ => SampleFormat::Unknown,
        }
    }

    /// Whether samples are integers (8/16-bit PNG, TIFF, JPEG: display-referred by
    /// convention, `srgb` in the core's defaults).
    pub fn is_integer(self) -> bool {
        !matches!(
            self,
            SampleFormat::Half | SampleFormat::Float | SampleFormat::Double | SampleFormat::Unknown
        )
    }
}

/// A metadata value. Scalars of the four common types have their own variants; other
/// types keep OIIO's type name (`"matrix"`, `"float[8]"` for EXR chromaticities,
/// `"timecode"`, `"vector2"`, `"int[2]"`, ...) so that they write back as they were read.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum AttrValue {
    Int(i32),
    UInt(u32),
    Float(f32),
    Double(f64),
    String(String),
    Ints {
        type_name: String,
        values: Vec<i32>,
    },
    UInts {
        type_name: String,
        values: Vec<u32>,
    },
    Floats {
        type_name: String,
        values: Vec<f32>,
    },
    Doubles {
        type_name: String,
        values: Vec<f64>,
    },
    Strings {
        type_name: String,
        values: Vec<String>,
    },
    /// A type this crate does not convert (8/16/64-bit ints, half, pointers): read, not
    /// written back.
    Other {
        type_name: String,
    },
}

impl AttrValue {
    fn from_raw(a: handle::RawAttr) -> AttrValue {
        let t = a.type_name;
        let one = a.ints.len() == 1 || a.floats.len() == 1 || a.strings.len() == 1;
        match a.base {
            raw::COSMETIC_OIIO_BASE_INT32 if t == "int" && one => AttrValue::Int(a.ints[0] as i32),
            raw::COSMETIC_OIIO_BASE_INT32 => {
                AttrValue::Ints { type_name: t, values: a.ints.iter().map(|&v| v as i32).collect() }
            }
            raw::COSMETIC_OIIO_BASE_UINT32 if t == "uint" && one => AttrValue::UInt(a.ints[0] as u32),
            raw::COSMETIC_OIIO_BASE_UINT32 => {
                AttrValue::UInts { type_name: t, values: a.ints.iter().map(|&v| v as u32).collect() }
            }
            raw::COSMETIC_OIIO_BASE_FLOAT if t == "float" && one => AttrValue::Float(a.floats[0] as f32),
            raw::COSMETIC_OIIO_BASE_FLOAT => {
                AttrValue::Floats { type_name: t, values: a.floats.iter().map(|&v| v as f32).collect() }
            }
            raw::COSMETIC_OIIO_BASE_DOUBLE if t == "double" && one => AttrValue::Double(a.floats[0]),
            raw::COSMETIC_OIIO_BASE_DOUBLE => AttrValue::Doubles { type_name: t, values: a.floats },
            raw::COSMETIC_OIIO_BASE_STRING if t == "string" && one => {
                AttrValue::String(a.strings.into_iter().next().unwrap_or_default())
            }
            raw::COSMETIC_OIIO_BASE_STRING => AttrValue::Strings { type_name: t, values: a.strings },
            _ => AttrValue::Other { type_name: t },
        }
    }

    /// The value as a string, if it is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            AttrValue::String(s) => Some(s),
            _ => None,
        }
    }

    /// The value as floats (scalars and arrays of float, double or int).
    pub fn as_floats(&self) -> Option<Vec<f64>> {
        Some(match self {
            AttrValue::Int(v) => vec![f64::from(*v)],
            AttrValue::UInt(v) => vec![f64::from(*v)],
            AttrValue::Float(v) => vec![f64::from(*v)],
            AttrValue::Double(v) => vec![*v],
            AttrValue::Ints { values, .. } => values.iter().map(|&v| f64::from(v)).collect(),
            AttrValue::UInts { values, .. } => values.iter().map(|&v| f64::from(v)).collect(),
            AttrValue::Floats { values, .. } => values.iter().map(|&v| f64::from(v)).collect(),
            AttrValue::Doubles { values, .. } => values.clone(),
            _ => return None,
        })
    }
}

/// One image (one subimage of a file, or one layer of it) as plain data.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageData {
    /// Size of the data window (= `data_window.width`, `.height`).
    pub width: u32,
    pub height: u32,
    /// Channel names in file order (`R`, `G`, `B`, `A`, `Z`, ...; a layer read by name
    /// has its prefix removed: `diffuse.R` → `R`).
    pub channels: Vec<String>,
    /// Interleaved samples, row-major from the data window's top-left:
    /// `data[(y * width + x) * channels.len() + c]`.
    pub data: Vec<f32>,
    /// Where the pixels are (EXR data window).
    pub data_window: Window,
    /// The frame (EXR display window); equal to the data window for most formats.
    pub display_window: Window,
    /// Metadata, in OIIO's names (`compression`, `chromaticities`, `oiio:ColorSpace`,
    /// `Software`, `openexr:...`, camera matrices, ...).
    pub attributes: Vec<(String, AttrValue)>,
    /// How samples were stored in the file (informational; ignored when writing).
    pub sample_format: SampleFormat,
    /// The subimage's name (EXR part name), if any.
    pub name: Option<String>,
}

impl ImageData {
    /// A float image of `channels` at the origin, all zeros, no metadata.
    pub fn new(width: u32, height: u32, channels: &[&str]) -> ImageData {
        let n = width as usize * height as usize * channels.len();
        ImageData {
            width,
            height,
            channels: channels.iter().map(|c| c.to_string()).collect(),
            data: vec![0.0; n],
            data_window: Window::new(width, height),
            display_window: Window::new(width, height),
            attributes: Vec::new(),
            sample_format: SampleFormat::Float,
            name: None,
        }
    }

    /// The value of attribute `name`, if present.
    pub fn attribute(&self, name: &str) -> Option<&AttrValue> {
        self.attributes.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }

    /// Sets (replaces) attribute `name`.
    pub fn set_attribute(&mut self, name: &str, value: AttrValue) {
        match self.attributes.iter_mut().find(|(n, _)| n == name) {
            Some(slot) => slot.1 = value,
            None => self.attributes.push((name.to_owned(), value)),
        }
    }

    /// Index of channel `name`.
    pub fn channel_index(&self, name: &str) -> Option<usize> {
        self.channels.iter().position(|c| c == name)
    }

    fn validate(&self) -> Result<()> {
        let n = self.channels.len();
        let bad = |m: String| Err(Error::InvalidData(m));
        if self.width == 0 || self.height == 0 || n == 0 {
            return bad(format!("empty image {}x{} with {n} channels", self.width, self.height));
        }
        if self.data_window.width != self.width || self.data_window.height != self.height {
            return bad(format!(
                "data window {}x{} differs from the image size {}x{}",
                self.data_window.width, self.data_window.height, self.width, self.height
            ));
        }
        if self.display_window.width == 0 || self.display_window.height == 0 {
            return bad("empty display window".into());
        }
        let want = self.width as usize * self.height as usize * n;
        if self.data.len() != want {
            return bad(format!(
                "{} samples for {}x{}x{n} (= {want})",
                self.data.len(),
                self.width,
                self.height
            ));
        }
        Ok(())
    }
}

/// One subimage of a file, without its pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct SubimageInfo {
    pub index: usize,
    /// `oiio:subimagename` (EXR part name).
    pub name: Option<String>,
    pub channels: Vec<String>,
    pub data_window: Window,
    pub display_window: Window,
    pub sample_format: SampleFormat,
    /// The file format (`openexr`, `png`, `tiff`, ...).
    pub format_name: String,
}

/// A named group of channels (`diffuse` for `diffuse.R`, `diffuse.G`, `diffuse.B`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layer {
    /// The prefix before the last `.`; `""` for channels without one (`R`, `G`, `B`, `A`).
    pub name: String,
    /// The channels' names without the prefix, in file order.
    pub channels: Vec<String>,
}

fn split_channel(c: &str) -> (&str, &str) {
    c.rsplit_once('.').unwrap_or(("", c))
}

impl SubimageInfo {
    /// The channel layers of this subimage, in order of first appearance.
    pub fn layers(&self) -> Vec<Layer> {
        let mut out: Vec<Layer> = Vec::new();
        for c in &self.channels {
            let (layer, short) = split_channel(c);
            match out.iter_mut().find(|l| l.name == layer) {
                Some(l) => l.channels.push(short.to_owned()),
                None => out.push(Layer { name: layer.to_owned(), channels: vec![short.to_owned()] }),
            }
        }
        out
    }
}

/// How [`write_image`] writes.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Store samples as 16-bit half (EXR); otherwise 32-bit float.
    pub half: bool,
    /// EXR compression (`none`, `rle`, `zip`, `zips`, `piz`, `pxr24`, `b44`, `b44a`,
    /// `dwaa`, `dwab`; OIIO accepts `zip:LEVEL` / `dwaa:LEVEL`). `None` keeps the image's
    /// own `compression` attribute, else the writer's default (`zip` for EXR).
    pub compression: Option<String>,
    /// The writer to use (`openexr`, `tiff`, ...), whatever the file name says; `None`
    /// picks it from the extension. Lets a temporary file (`out.exr.tmp`) be written
    /// as EXR before it is renamed.
    pub format: Option<String>,
    /// Store samples as 8- or 16-bit unsigned integers (`Some(8)`, `Some(16)`: PNG,
    /// TIFF, DPX, JPEG output of the core's `--depth`); overrides `half`. `None`: float
    /// or half, which OIIO converts to the nearest type the format supports.
    pub bits: Option<u8>,
}

fn check_exists(path: &Path) -> Result<()> {
    if path.exists() {
        Ok(())
    } else {
        Err(Error::NotFound { path: path.to_path_buf() })
    }
}

fn path_str(path: &Path) -> Result<&str> {
    path.to_str().ok_or_else(|| Error::InvalidData(format!("path is not UTF-8: {}", path.display())))
}

fn open(path: &Path) -> Result<Input> {
    check_exists(path)?;
    Input::open(path_str(path)?).map_err(|f| Error::from_failure(f, path, Stage::Read))
}

fn window(x: i32, y: i32, w: i32, h: i32) -> Window {
    Window { x, y, width: w.max(0) as u32, height: h.max(0) as u32 }
}

struct Sub {
    info: SubimageInfo,
    spec: Spec,
}

fn subimage(input: &mut Input, path: &Path, index: usize, format_name: &str) -> Result<Option<Sub>> {
    let e = |f| Error::from_failure(f, path, Stage::Read);
    let Some(spec) = input.subimage_spec(index).map_err(e)? else { return Ok(None) };
    let d = spec.dims().map_err(e)?;
    let channels = spec.channel_names(d.nchannels.max(0) as usize).map_err(e)?;
    let attrs = spec.attrs().map_err(e)?;
    let name = attrs.iter().find(|a| a.name == "oiio:subimagename").and_then(|a| a.strings.first().cloned());
    let info = SubimageInfo {
        index,
        name: name.filter(|n| !n.is_empty()),
        channels,
        data_window: window(d.x, d.y, d.width, d.height),
        display_window: window(d.full_x, d.full_y, d.full_width, d.full_height),
        sample_format: SampleFormat::from_base(d.format),
        format_name: format_name.to_owned(),
    };
    Ok(Some(Sub { info, spec }))
}

fn all_subimages(input: &mut Input, path: &Path) -> Result<Vec<Sub>> {
    let format_name = input.format_name().map_err(|f| Error::from_failure(f, path, Stage::Read))?;
    let mut out = Vec::new();
    while let Some(s) = subimage(input, path, out.len(), &format_name)? {
        out.push(s);
    }
    if out.is_empty() {
        return Err(Error::Read { path: path.to_path_buf(), message: "the file has no images".into() });
    }
    Ok(out)
}

/// Lists the subimages of a file (EXR parts, TIFF directories) with their channels;
/// [`SubimageInfo::layers`] groups the channels into named layers.
pub fn list_subimages(path: impl AsRef<Path>) -> Result<Vec<SubimageInfo>> {
    let path = path.as_ref();
    let mut input = open(path)?;
    Ok(all_subimages(&mut input, path)?.into_iter().map(|s| s.info).collect())
}

/// Reads a subimage's pixels and keeps the channels in `keep` (all if `None`), with
/// `strip` removed from the front of their names.
fn read_sub(
    input: &mut Input,
    path: &Path,
    sub: Sub,
    keep: Option<Vec<usize>>,
    strip: Option<&str>,
) -> Result<ImageData> {
    let e = |f| Error::from_failure(f, path, Stage::Read);
    let info = sub.info;
    let d = sub.spec.dims().map_err(e)?;
    if d.deep != 0 {
        return Err(Error::Unsupported { path: path.to_path_buf(), message: "deep image".into() });
    }
    let n = info.channels.len();
    let (w, h) = (info.data_window.width, info.data_window.height);
    let too_large = || Error::Unsupported {
        path: path.to_path_buf(),
        message: format!(
            "{w}x{h} pixels x {n} channels is more than this reader allocates ({MAX_SAMPLES} samples)"
        ),
    };
    let count = (w as usize)
        .checked_mul(h as usize)
        .and_then(|p| p.checked_mul(n))
        .filter(|&c| c <= MAX_SAMPLES)
        .ok_or_else(too_large)?;
    // Fallible allocation: a damaged header must give an error, not abort the process.
    let mut all: Vec<f32> = Vec::new();
    all.try_reserve_exact(count).map_err(|_| too_large())?;
    all.resize(count, 0.0);
    input.read(info.index, &mut all).map_err(e)?;
    let attributes =
        sub.spec.attrs().map_err(e)?.into_iter().map(|a| (a.name.clone(), AttrValue::from_raw(a))).collect();
    let (channels, data) = match keep {
        None => (info.channels.clone(), all),
        Some(idx) => {
            let data = all.chunks_exact(n).flat_map(|px| idx.iter().map(move |&i| px[i])).collect();
            (idx.iter().map(|&i| info.channels[i].clone()).collect(), data)
        }
    };
    let channels = channels
        .into_iter()
        .map(|c| match strip {
            Some(prefix) if !prefix.is_empty() => {
                c.strip_prefix(prefix).and_then(|r| r.strip_prefix('.')).map(str::to_owned).unwrap_or(c)
            }
            _ => c,
        })
        .collect();
    Ok(ImageData {
        width: info.data_window.width,
        height: info.data_window.height,
        channels,
        data,
        data_window: info.data_window,
        display_window: info.display_window,
        attributes,
        sample_format: info.sample_format,
        name: info.name,
    })
}

/// Reads an image as float.
///
/// - `layer = None`: subimage 0, all channels, names as in the file.
/// - `layer = Some(name)`: the subimage (EXR part) called `name`, all its channels;
///   else the first subimage with channels `name.*` (`diffuse` selects `diffuse.R`,
///   `diffuse.G`, `diffuse.B`), only those. Either way the `name.` prefix is removed
///   from channel names. `Some("")` selects the channels with no prefix (`R`, `G`, `B`,
///   `A`) of subimage 0. An unknown name is [`Error::LayerNotFound`], listing what the
///   file has.
pub fn read_image(path: impl AsRef<Path>, layer: Option<&str>) -> Result<ImageData> {
    let path = path.as_ref();
    let mut input = open(path)?;
    let Some(layer) = layer else {
        let format_name = input.format_name().map_err(|f| Error::from_failure(f, path, Stage::Read))?;
        let sub = subimage(&mut input, path, 0, &format_name)?.ok_or_else(|| Error::Read {
            path: path.to_path_buf(),
            message: "the file has no images".into(),
        })?;
        return read_sub(&mut input, path, sub, None, None);
    };
    let subs = all_subimages(&mut input, path)?;
    if !layer.is_empty() {
        if let Some(i) = subs.iter().position(|s| s.info.name.as_deref() == Some(layer)) {
            let sub = subs.into_iter().nth(i).expect("index from position");
            return read_sub(&mut input, path, sub, None, Some(layer));
        }
    }
    let pick = |s: &Sub| -> Vec<usize> {
        s.info
            .channels
            .iter()
            .enumerate()
            .filter(|(_, c)| split_channel(c).0 == layer)
            .map(|(i, _)| i)
            .collect()
    };
    if let Some(i) = subs.iter().position(|s| !pick(s).is_empty()) {
        let sub = subs.into_iter().nth(i).expect("index from position");
        let keep = pick(&sub);
        return read_sub(&mut input, path, sub, Some(keep), Some(layer));
    }
    let mut available: Vec<String> = Vec::new();
    for s in &subs {
        if let Some(n) = &s.info.name {
            available.push(format!("subimage '{n}'"));
        }
        for l in s.info.layers() {
            available.push(if l.name.is_empty() {
                format!("'' ({})", l.channels.join(","))
            } else {
                format!("'{}' ({})", l.name, l.channels.join(","))
            });
        }
    }
    Err(Error::LayerNotFound {
        path: path.to_path_buf(),
        layer: layer.to_owned(),
        available: available.join(", "),
    })
}

/// Reads subimage `index` (all channels).
pub fn read_subimage(path: impl AsRef<Path>, index: usize) -> Result<ImageData> {
    let path = path.as_ref();
    let mut input = open(path)?;
    let format_name = input.format_name().map_err(|f| Error::from_failure(f, path, Stage::Read))?;
    let sub = subimage(&mut input, path, index, &format_name)?.ok_or_else(|| Error::LayerNotFound {
        path: path.to_path_buf(),
        layer: format!("#{index}"),
        available: "fewer subimages".into(),
    })?;
    read_sub(&mut input, path, sub, None, None)
}

/// The most samples (pixels x channels) one read allocates: 2^32 f32 = 16 GiB, far
/// above a 16K RGBA plate (1.1e9), far below what a damaged header can claim. The core's
/// `--max-pixels` guard (via [`list_subimages`], which decodes no pixels) is the
/// user-facing limit.
pub const MAX_SAMPLES: usize = 1 << 32;

/// Attributes that describe the file's structure rather than the image: OIIO derives
/// them, so they are never copied from an [`ImageData`].
const STRUCTURAL: [&str; 3] = ["oiio:subimages", "oiio:subimagename", "oiio:BitsPerSample"];

fn make_spec(image: &ImageData, opts: &WriteOptions) -> Result<Spec> {
    image.validate()?;
    let e = |f: Failure| Error::InvalidData(f.message);
    let mut spec = Spec::new(image.width, image.height, image.channels.len()).map_err(e)?;
    let (dw, fw) = (image.data_window, image.display_window);
    let to_i = |v: u32| i32::try_from(v).map_err(|_| Error::InvalidData("window too large".into()));
    spec.set_windows(dw.x, dw.y, fw.x, fw.y, to_i(fw.width)?, to_i(fw.height)?).map_err(e)?;
    let base = match opts.bits {
        Some(8) => raw::COSMETIC_OIIO_BASE_UINT8,
        Some(16) => raw::COSMETIC_OIIO_BASE_UINT16,
        Some(b) => return Err(Error::InvalidData(format!("{b} bits per sample: use 8 or 16"))),
        None if opts.half => raw::COSMETIC_OIIO_BASE_HALF,
        None => raw::COSMETIC_OIIO_BASE_FLOAT,
    };
    spec.set_format(base).map_err(e)?;
    for (i, c) in image.channels.iter().enumerate() {
        spec.set_channel_name(i, c).map_err(e)?;
    }
    for (name, value) in &image.attributes {
        if STRUCTURAL.contains(&name.as_str()) || (name == "compression" && opts.compression.is_some()) {
            continue;
        }
        let r = match value {
            AttrValue::Int(v) => spec.set_attr_ints(name, "int", &[*v], false),
            AttrValue::UInt(v) => spec.set_attr_ints(name, "uint", &[*v as i32], true),
            AttrValue::Float(v) => spec.set_attr_floats(name, "float", &[*v]),
            AttrValue::Double(v) => spec.set_attr_doubles(name, "double", &[*v]),
            AttrValue::String(v) => spec.set_attr_strings(name, "string", std::slice::from_ref(v)),
            // OIIO prints TypeRational as "rational2i" but parses only "rational".
            AttrValue::Ints { type_name, values } if type_name == "rational2i" => {
                spec.set_attr_ints(name, "rational", values, false)
            }
            AttrValue::Ints { type_name, values } => spec.set_attr_ints(name, type_name, values, false),
            AttrValue::UInts { type_name, values } => {
                let v: Vec<i32> = values.iter().map(|&u| u as i32).collect();
                spec.set_attr_ints(name, type_name, &v, true)
            }
            AttrValue::Floats { type_name, values } => spec.set_attr_floats(name, type_name, values),
            AttrValue::Doubles { type_name, values } => spec.set_attr_doubles(name, type_name, values),
            AttrValue::Strings { type_name, values } => spec.set_attr_strings(name, type_name, values),
            AttrValue::Other { .. } => Ok(()),
        };
        r.map_err(|f| Error::InvalidData(format!("attribute '{name}': {}", f.message)))?;
    }
    if let Some(c) = &opts.compression {
        spec.set_attr_strings("compression", "string", std::slice::from_ref(c)).map_err(e)?;
    }
    if let Some(n) = &image.name {
        spec.set_attr_strings("oiio:subimagename", "string", std::slice::from_ref(n)).map_err(e)?;
    } else {
        spec.erase_attr("oiio:subimagename").map_err(e)?;
    }
    Ok(spec)
}

/// Writes one image. The format comes from the extension (or `opts.format`); the sample
/// type is half or float (`opts.half`); attributes are written as they are, except
/// OIIO's structural ones (`oiio:subimages`, `oiio:BitsPerSample`). On failure no
/// partial file is left. The core adds its own temporary-file + rename on top.
pub fn write_image(path: impl AsRef<Path>, image: &ImageData, opts: &WriteOptions) -> Result<()> {
    write_subimages(path, std::slice::from_ref(image), opts)
}

/// Writes several subimages to one file (a multi-part EXR: give each an
/// [`ImageData::name`], which becomes its part name).
pub fn write_subimages(path: impl AsRef<Path>, images: &[ImageData], opts: &WriteOptions) -> Result<()> {
    let path = path.as_ref();
    if images.is_empty() {
        return Err(Error::InvalidData("no image to write".into()));
    }
    let specs = images.iter().map(|i| make_spec(i, opts)).collect::<Result<Vec<_>>>()?;
    let spec_refs: Vec<&Spec> = specs.iter().collect();
    let data: Vec<&[f32]> = images.iter().map(|i| i.data.as_slice()).collect();
    handle::write(path_str(path)?, opts.format.as_deref(), &spec_refs, &data)
        .map_err(|f| Error::from_failure(f, path, Stage::Write))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_is_2x() {
        let (header, lib) = version();
        assert!(header.starts_with("2."), "{header}");
        assert!((20200..30000).contains(&lib), "{lib}");
    }

    #[test]
    fn layers_group_by_prefix() {
        let info = SubimageInfo {
            index: 0,
            name: None,
            channels: ["R", "G", "B", "A", "diffuse.R", "diffuse.G", "a.b.Z"].map(String::from).to_vec(),
            data_window: Window::new(1, 1),
            display_window: Window::new(1, 1),
            sample_format: SampleFormat::Half,
            format_name: "openexr".into(),
        };
        let l = info.layers();
        assert_eq!(l.len(), 3);
        assert_eq!(
            l[0],
            Layer { name: "".into(), channels: ["R", "G", "B", "A"].map(String::from).to_vec() }
        );
        assert_eq!(l[1].name, "diffuse");
        assert_eq!(l[2], Layer { name: "a.b".into(), channels: vec!["Z".into()] });
    }

    #[test]
    fn attribute_count_is_checked_before_oiio_reads() {
        let mut spec = Spec::new(2, 2, 3).unwrap();
        assert!(spec.set_attr_floats("m", "matrix", &[1.0; 15]).is_err());
        assert!(spec.set_attr_floats("m", "matrix", &[1.0; 16]).is_ok());
        assert!(spec.set_attr_floats("m", "no_such_type", &[1.0]).is_err());
        assert!(spec.set_attr_ints("t", "timecode", &[1, 2], true).is_ok());
    }

    #[test]
    fn types_are_send() {
        fn assert_send<T: Send>() {}
        fn assert_sync<T: Sync>() {}
        assert_send::<handle::Input>();
        assert_send::<Spec>();
        assert_sync::<Spec>();
    }
}

/// With `--features regen-bindings`, the freshly generated bindings must equal the
/// committed `src/sys.rs`; `scripts/regen-bindings.sh oiio` updates it.
#[cfg(all(test, feature = "regen-bindings"))]
mod bindings_fresh {
    #[test]
    fn committed_bindings_match_the_header() {
        let generated = include_str!(concat!(env!("OUT_DIR"), "/sys.rs"));
        let committed = include_str!("sys.rs");
        assert!(
            generated == committed,
            "src/sys.rs is stale: run scripts/regen-bindings.sh oiio and commit it"
        );
    }
}
