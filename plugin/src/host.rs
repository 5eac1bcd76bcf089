//! Safe wrappers over the host's suites: the only module besides [`crate::entry`]
//! that dereferences host pointers.
//!
//! The host pointer arrives in `setHost`, the suites are fetched in `kOfxActionLoad`
//! and kept in a [`OnceLock`] for as long as the binary is loaded (the spec
//! guarantees a fetched suite stays valid that long). Handles given to us by the host
//! are wrapped in small `Copy` types ([`Props`], [`Effect`], [`Clip`], [`Param`])
//! whose methods check for NULL members and turn a failing status into [`Failure`].

use crate::ffi::*;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::ptr::{self, NonNull};
use std::sync::OnceLock;

/// A failed host call or action: the status to return and, optionally, what to tell
/// the user (posted as a persistent message by the entry point).
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    pub status: OfxStatus,
    pub message: Option<String>,
}

impl Failure {
    /// A failure with no message (a host call that did not succeed).
    pub fn status(status: OfxStatus) -> Self {
        Failure { status, message: None }
    }
    /// `kOfxStatFailed` with a message for the user.
    pub fn user(message: impl Into<String>) -> Self {
        Failure { status: kOfxStatFailed, message: Some(message.into()) }
    }
    /// A given status with a message for the user.
    pub fn with(status: OfxStatus, message: impl Into<String>) -> Self {
        Failure { status, message: Some(message.into()) }
    }
}

pub type HostResult<T> = Result<T, Failure>;

fn check(status: OfxStatus) -> HostResult<()> {
    if status == kOfxStatOK {
        Ok(())
    } else {
        Err(Failure::status(status))
    }
}

/// Turns a NULL suite member into a "missing host feature" failure.
fn member<T: Copy>(f: Option<T>, what: &str) -> HostResult<T> {
    f.ok_or_else(|| Failure::with(kOfxStatErrMissingHostFeature, format!("the host does not provide {what}")))
}

// ---------------------------------------------------------------------------
// Globals: the host and its suites.
// ---------------------------------------------------------------------------

/// The `OfxHost` given in `setHost`.
#[derive(Clone, Copy)]
struct HostPtr(NonNull<OfxHost>);
// Safety: the host struct is owned by the host, valid while the binary is loaded, and
// only read (never written) by us; sharing the pointer between threads is what OFX does.
unsafe impl Send for HostPtr {}
// Safety: see `Send`: read-only access to host-owned, immutable data.
unsafe impl Sync for HostPtr {}

static HOST: OnceLock<HostPtr> = OnceLock::new();
static SUITES: OnceLock<Suites> = OnceLock::new();

/// Records the host pointer. A second call (which the spec rules out) is ignored:
/// suites fetched from the first host stay in use.
pub fn set_host(host: *mut OfxHost) {
    if let Some(h) = NonNull::new(host) {
        let _ = HOST.set(HostPtr(h));
    }
}

/// The suites this plugin uses; `property`, `effect` and `param` are required.
pub struct Suites {
    pub prop: &'static OfxPropertySuiteV1,
    pub effect: &'static OfxImageEffectSuiteV1,
    pub param: &'static OfxParameterSuiteV1,
    pub message_v2: Option<&'static OfxMessageSuiteV2>,
    pub message_v1: Option<&'static OfxMessageSuiteV1>,
    pub memory: Option<&'static OfxMemorySuiteV1>,
    pub multithread: Option<&'static OfxMultiThreadSuiteV1>,
    /// The host's own property set (its name, capabilities).
    pub host_props: OfxPropertySetHandle,
}

// Safety: every field is a shared reference to a host suite (immutable tables of
// function pointers, valid while the binary is loaded) or the host's property-set
// handle, which the OFX threading rules let any thread read.
unsafe impl Send for Suites {}
// Safety: as for `Send`.
unsafe impl Sync for Suites {}

/// Fetches one suite; `None` when the host does not have it (or returns NULL).
fn fetch<T>(host: &OfxHost, name: &CStr, version: c_int) -> Option<&'static T> {
    let f = host.fetchSuite?;
    // Safety: `fetchSuite` is the host's function, called with its own host handle and
    // a NUL-terminated name, as the spec says.
    let p = unsafe { f(host.host, name.as_ptr(), version) } as *const T;
    // Safety: a non-NULL result points to the suite struct `T` for that name and
    // version (header contract), valid while the binary is loaded, so `'static`
    // from our point of view.
    unsafe { p.as_ref() }
}

/// Fetches the suites (idempotent). Fails when `setHost` was never called or a
/// required suite is missing.
pub fn load() -> HostResult<&'static Suites> {
    if let Some(s) = SUITES.get() {
        return Ok(s);
    }
    let host =
        HOST.get().ok_or_else(|| Failure::with(kOfxStatErrFatal, "setHost was not called before load"))?;
    // Safety: the pointer was non-NULL in setHost and the host keeps it valid while the
    // binary is loaded.
    let host = unsafe { host.0.as_ref() };
    let missing =
        |n: &str| Failure::with(kOfxStatErrMissingHostFeature, format!("the host has no {n} suite"));
    let suites = Suites {
        prop: fetch(host, kOfxPropertySuite, 1).ok_or_else(|| missing("property"))?,
        effect: fetch(host, kOfxImageEffectSuite, 1).ok_or_else(|| missing("image effect"))?,
        param: fetch(host, kOfxParameterSuite, 1).ok_or_else(|| missing("parameter"))?,
        message_v2: fetch(host, kOfxMessageSuite, 2),
        message_v1: fetch(host, kOfxMessageSuite, 1),
        memory: fetch(host, kOfxMemorySuite, 1),
        multithread: fetch(host, kOfxMultiThreadSuite, 1),
        host_props: host.host,
    };
    Ok(SUITES.get_or_init(|| suites))
}

/// The suites, once loaded.
pub fn suites() -> HostResult<&'static Suites> {
    SUITES.get().ok_or_else(|| Failure::with(kOfxStatErrFatal, "the plugin was not loaded (kOfxActionLoad)"))
}

// ---------------------------------------------------------------------------
// Property sets.
// ---------------------------------------------------------------------------

/// A property set handle with the property suite to read and write it.
#[derive(Clone, Copy)]
pub struct Props {
    h: OfxPropertySetHandle,
    s: &'static OfxPropertySuiteV1,
}

impl Props {
    /// Wraps a handle; `None` for NULL.
    pub fn new(h: OfxPropertySetHandle, s: &'static Suites) -> Option<Self> {
        (!h.is_null()).then_some(Props { h, s: s.prop })
    }
    pub fn handle(&self) -> OfxPropertySetHandle {
        self.h
    }

    pub fn set_string(&self, name: &CStr, index: c_int, value: &CStr) -> HostResult<()> {
        let f = member(self.s.propSetString, "propSetString")?;
        // Safety: host function called with a live handle and NUL-terminated strings;
        // the host copies the value.
        check(unsafe { f(self.h, name.as_ptr(), index, value.as_ptr()) })
    }
    pub fn set_strings(&self, name: &CStr, values: &[&CStr]) -> HostResult<()> {
        for (i, v) in values.iter().enumerate() {
            self.set_string(name, i as c_int, v)?;
        }
        Ok(())
    }
    pub fn set_int(&self, name: &CStr, index: c_int, value: c_int) -> HostResult<()> {
        let f = member(self.s.propSetInt, "propSetInt")?;
        // Safety: host function, live handle, NUL-terminated name.
        check(unsafe { f(self.h, name.as_ptr(), index, value) })
    }
    pub fn set_double(&self, name: &CStr, index: c_int, value: f64) -> HostResult<()> {
        let f = member(self.s.propSetDouble, "propSetDouble")?;
        // Safety: host function, live handle, NUL-terminated name.
        check(unsafe { f(self.h, name.as_ptr(), index, value) })
    }
    pub fn set_doubles(&self, name: &CStr, values: &[f64]) -> HostResult<()> {
        let f = member(self.s.propSetDoubleN, "propSetDoubleN")?;
        // Safety: host function reading `values.len()` doubles from a live slice.
        check(unsafe { f(self.h, name.as_ptr(), values.len() as c_int, values.as_ptr()) })
    }
    pub(crate) fn set_pointer(&self, name: &CStr, index: c_int, value: *mut c_void) -> HostResult<()> {
        let f = member(self.s.propSetPointer, "propSetPointer")?;
        // Safety: host function, live handle; the pointer is stored, not dereferenced.
        check(unsafe { f(self.h, name.as_ptr(), index, value) })
    }

    pub fn get_int(&self, name: &CStr, index: c_int) -> HostResult<c_int> {
        let f = member(self.s.propGetInt, "propGetInt")?;
        let mut v: c_int = 0;
        // Safety: host function writing one int into a live local.
        check(unsafe { f(self.h, name.as_ptr(), index, &mut v) })?;
        Ok(v)
    }
    pub fn get_double(&self, name: &CStr, index: c_int) -> HostResult<f64> {
        let f = member(self.s.propGetDouble, "propGetDouble")?;
        let mut v = 0.0;
        // Safety: host function writing one double into a live local.
        check(unsafe { f(self.h, name.as_ptr(), index, &mut v) })?;
        Ok(v)
    }
    pub fn get_doubles<const N: usize>(&self, name: &CStr) -> HostResult<[f64; N]> {
        let f = member(self.s.propGetDoubleN, "propGetDoubleN")?;
        let mut v = [0.0; N];
        // Safety: host function writing at most N doubles into a live array of N.
        check(unsafe { f(self.h, name.as_ptr(), N as c_int, v.as_mut_ptr()) })?;
        Ok(v)
    }
    pub fn get_ints<const N: usize>(&self, name: &CStr) -> HostResult<[c_int; N]> {
        let f = member(self.s.propGetIntN, "propGetIntN")?;
        let mut v = [0; N];
        // Safety: host function writing at most N ints into a live array of N.
        check(unsafe { f(self.h, name.as_ptr(), N as c_int, v.as_mut_ptr()) })?;
        Ok(v)
    }
    pub fn get_pointer(&self, name: &CStr, index: c_int) -> HostResult<*mut c_void> {
        let f = member(self.s.propGetPointer, "propGetPointer")?;
        let mut v: *mut c_void = ptr::null_mut();
        // Safety: host function writing one pointer into a live local.
        check(unsafe { f(self.h, name.as_ptr(), index, &mut v) })?;
        Ok(v)
    }
    /// A string property, copied out (the host's buffer is only valid until the next
    /// call). A NULL string reads as empty.
    pub fn get_string(&self, name: &CStr, index: c_int) -> HostResult<String> {
        let f = member(self.s.propGetString, "propGetString")?;
        let mut v: *mut c_char = ptr::null_mut();
        // Safety: host function writing one string pointer into a live local.
        check(unsafe { f(self.h, name.as_ptr(), index, &mut v) })?;
        if v.is_null() {
            return Ok(String::new());
        }
        // Safety: a non-NULL string from the host is NUL-terminated and valid until the
        // next property call on this set; we copy it at once.
        Ok(unsafe { CStr::from_ptr(v) }.to_string_lossy().into_owned())
    }
    pub fn dimension(&self, name: &CStr) -> HostResult<c_int> {
        let f = member(self.s.propGetDimension, "propGetDimension")?;
        let mut v: c_int = 0;
        // Safety: host function writing one int into a live local.
        check(unsafe { f(self.h, name.as_ptr(), &mut v) })?;
        Ok(v)
    }
}

// ---------------------------------------------------------------------------
// Effects, clips, params.
// ---------------------------------------------------------------------------

/// An image-effect handle (descriptor or instance).
#[derive(Clone, Copy)]
pub struct Effect {
    pub h: OfxImageEffectHandle,
    pub s: &'static Suites,
}

impl Effect {
    pub fn new(h: *const c_void, s: &'static Suites) -> HostResult<Self> {
        if h.is_null() {
            return Err(Failure::status(kOfxStatErrBadHandle));
        }
        Ok(Effect { h: h as OfxImageEffectHandle, s })
    }

    pub fn props(&self) -> HostResult<Props> {
        let f = member(self.s.effect.getPropertySet, "getPropertySet")?;
        let mut p: OfxPropertySetHandle = ptr::null_mut();
        // Safety: host function writing a handle into a live local.
        check(unsafe { f(self.h, &mut p) })?;
        Props::new(p, self.s).ok_or(Failure::status(kOfxStatErrBadHandle))
    }

    pub fn param_set(&self) -> HostResult<OfxParamSetHandle> {
        let f = member(self.s.effect.getParamSet, "getParamSet")?;
        let mut p: OfxParamSetHandle = ptr::null_mut();
        // Safety: host function writing a handle into a live local.
        check(unsafe { f(self.h, &mut p) })?;
        if p.is_null() {
            return Err(Failure::status(kOfxStatErrBadHandle));
        }
        Ok(p)
    }

    /// Defines a clip (describe-in-context) and returns its descriptor properties.
    pub fn define_clip(&self, name: &CStr) -> HostResult<Props> {
        let f = member(self.s.effect.clipDefine, "clipDefine")?;
        let mut p: OfxPropertySetHandle = ptr::null_mut();
        // Safety: host function, NUL-terminated name, writes a handle into a live local.
        check(unsafe { f(self.h, name.as_ptr(), &mut p) })?;
        Props::new(p, self.s).ok_or(Failure::status(kOfxStatErrBadHandle))
    }

    /// An instance's clip by name.
    pub fn clip(&self, name: &CStr) -> HostResult<Clip> {
        let f = member(self.s.effect.clipGetHandle, "clipGetHandle")?;
        let mut c: OfxImageClipHandle = ptr::null_mut();
        let mut p: OfxPropertySetHandle = ptr::null_mut();
        // Safety: host function, NUL-terminated name, writes two handles into locals.
        check(unsafe { f(self.h, name.as_ptr(), &mut c, &mut p) })?;
        let props = Props::new(p, self.s).ok_or(Failure::status(kOfxStatErrBadHandle))?;
        if c.is_null() {
            return Err(Failure::status(kOfxStatErrBadHandle));
        }
        Ok(Clip { h: c, props, s: self.s })
    }

    /// Defines a parameter and returns its descriptor properties.
    pub fn define_param(&self, kind: &CStr, name: &CStr) -> HostResult<Props> {
        let set = self.param_set()?;
        let f = member(self.s.param.paramDefine, "paramDefine")?;
        let mut p: OfxPropertySetHandle = ptr::null_mut();
        // Safety: host function, NUL-terminated strings, writes a handle into a local.
        check(unsafe { f(set, kind.as_ptr(), name.as_ptr(), &mut p) })?;
        Props::new(p, self.s).ok_or(Failure::status(kOfxStatErrBadHandle))
    }

    /// An instance's parameter by name.
    pub fn param(&self, name: &CStr) -> HostResult<Param> {
        let set = self.param_set()?;
        let f = member(self.s.param.paramGetHandle, "paramGetHandle")?;
        let mut h: OfxParamHandle = ptr::null_mut();
        // Safety: host function, NUL-terminated name, writes a handle into a local
        // (the property-set out pointer may be NULL per the header).
        check(unsafe { f(set, name.as_ptr(), &mut h, ptr::null_mut()) })?;
        if h.is_null() {
            return Err(Failure::status(kOfxStatErrBadHandle));
        }
        Ok(Param { h, s: self.s })
    }

    /// Whether the host asks us to stop (false when it cannot say).
    pub fn aborted(&self) -> bool {
        match self.s.effect.abort {
            // Safety: host function on a live instance handle.
            Some(f) => unsafe { f(self.h) != 0 },
            None => false,
        }
    }

    /// Posts (or, with `None`, clears) the persistent error message on this instance.
    /// Falls back to a one-off message on hosts without the v2 message suite.
    pub fn persistent_message(&self, text: Option<&str>) {
        post_message(self.h, text, true)
    }
}

/// Posts a message through the message suite (persistent when possible and asked for).
/// `handle` may be NULL (messages outside an instance).
pub(crate) fn post_message(handle: *mut c_void, text: Option<&str>, persistent: bool) {
    let Some(s) = SUITES.get() else { return };
    let id = c"org.cosmetic.CosmeticTransfer";
    match text {
        None => {
            if let Some(clear) = s.message_v2.and_then(|m| m.clearPersistentMessage) {
                // Safety: host function on the handle it gave us (or NULL, allowed).
                unsafe { clear(handle) };
            }
        }
        Some(t) => {
            let msg = CString::new(t.replace('\0', " ")).unwrap_or_default();
            let f = if persistent { s.message_v2.and_then(|m| m.setPersistentMessage) } else { None }
                .or_else(|| s.message_v2.and_then(|m| m.message))
                .or_else(|| s.message_v1.and_then(|m| m.message));
            if let Some(f) = f {
                // Safety: a printf-style host function given the format "%s" and exactly
                // one NUL-terminated string argument, so no format injection from `t`.
                unsafe { f(handle, kOfxMessageError.as_ptr(), id.as_ptr(), c"%s".as_ptr(), msg.as_ptr()) };
            }
        }
    }
}

/// A clip of an instance.
#[derive(Clone, Copy)]
pub struct Clip {
    h: OfxImageClipHandle,
    pub props: Props,
    s: &'static Suites,
}

impl Clip {
    /// Whether the clip is connected (a host that does not say counts as connected).
    pub fn connected(&self) -> bool {
        self.props.get_int(kOfxImageClipPropConnected, 0).map(|v| v != 0).unwrap_or(true)
    }

    /// The clip's region of definition in canonical coordinates.
    pub fn rod(&self, time: f64) -> HostResult<OfxRectD> {
        let f = member(self.s.effect.clipGetRegionOfDefinition, "clipGetRegionOfDefinition")?;
        let mut r = OfxRectD::default();
        // Safety: host function writing one rectangle into a live local.
        check(unsafe { f(self.h, time, &mut r) })?;
        Ok(r)
    }

    /// Fetches the image at `time` (whole RoI); `Ok(None)` when the host has none
    /// (`kOfxStatFailed`: "assume black and transparent").
    pub fn image(&self, time: f64) -> HostResult<Option<HostImage>> {
        let f = member(self.s.effect.clipGetImage, "clipGetImage")?;
        let mut h: OfxPropertySetHandle = ptr::null_mut();
        // Safety: host function; a NULL region means "the RoI we asked for".
        let st = unsafe { f(self.h, time, ptr::null(), &mut h) };
        if st == kOfxStatFailed || (st == kOfxStatOK && h.is_null()) {
            return Ok(None);
        }
        check(st)?;
        let release = self.s.effect.clipReleaseImage;
        // From here on `guard` releases the image whatever happens.
        let guard = ImageGuard { h, release };
        HostImage::from_guard(guard, self.s).map(Some)
    }
}

/// A parameter of an instance.
#[derive(Clone, Copy)]
pub struct Param {
    h: OfxParamHandle,
    s: &'static Suites,
}

impl Param {
    fn get_at<T: Default>(&self, time: f64) -> HostResult<T> {
        let f = member(self.s.param.paramGetValueAtTime, "paramGetValueAtTime")?;
        let mut v = T::default();
        // Safety: variadic host function given one pointer to a value of the param's
        // C type (`T` is chosen by the typed callers below: double, int, char*).
        check(unsafe { f(self.h, time, &mut v as *mut T) })?;
        Ok(v)
    }
    pub fn double_at(&self, time: f64) -> HostResult<f64> {
        self.get_at::<f64>(time)
    }
    pub fn bool_at(&self, time: f64) -> HostResult<bool> {
        self.get_at::<c_int>(time).map(|v| v != 0)
    }
    pub fn string_at(&self, time: f64) -> HostResult<String> {
        let p = self.get_at::<usize>(time)? as *const c_char;
        if p.is_null() {
            return Ok(String::new());
        }
        // Safety: the host wrote a NUL-terminated string pointer valid until the next
        // call on this param; copied at once.
        Ok(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

// ---------------------------------------------------------------------------
// Images.
// ---------------------------------------------------------------------------

/// Releases a fetched image when dropped (RAII: every `clipGetImage` is matched by
/// one `clipReleaseImage`, on every path, panics included).
struct ImageGuard {
    h: OfxPropertySetHandle,
    release: Option<unsafe extern "C" fn(OfxPropertySetHandle) -> OfxStatus>,
}

impl Drop for ImageGuard {
    fn drop(&mut self) {
        if let (Some(f), false) = (self.release, self.h.is_null()) {
            // Safety: `h` came from clipGetImage and is released exactly once, here.
            unsafe { f(self.h) };
        }
    }
}

/// Pixel depth of a host image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Components {
    Rgba,
    Rgb,
    Alpha,
}

impl Components {
    pub fn count(self) -> usize {
        match self {
            Components::Rgba => 4,
            Components::Rgb => 3,
            Components::Alpha => 1,
        }
    }
}

/// Largest image accepted (16384 × 16384): the transfer holds several float copies of
/// the Source, so anything bigger fails with a message instead of exhausting memory.
pub const MAX_PIXELS: usize = 1 << 28;

/// A fetched host image: float pixels with bounds and a (possibly negative) row
/// stride, released on drop.
pub struct HostImage {
    _guard: ImageGuard,
    data: NonNull<u8>,
    pub bounds: OfxRectI,
    row_bytes: isize,
    pub components: Components,
    pub premultiplied: bool,
}

// Safety: the image memory belongs to the host and stays valid until release; each
// render owns its fetched images, and the plugin never hands an image to two threads
// for writing (outputs are only written through `&mut self`).
unsafe impl Send for HostImage {}
// Safety: `&HostImage` only reads the pixels (`row`, `rgba`), which the host does not
// change while the render that fetched them runs; writing needs `&mut` (`row_mut`,
// `rows_mut`), so shared references on several threads never race.
unsafe impl Sync for HostImage {}

impl HostImage {
    fn from_guard(guard: ImageGuard, s: &'static Suites) -> HostResult<Self> {
        let props = Props::new(guard.h, s).ok_or(Failure::status(kOfxStatErrBadHandle))?;
        let depth = props.get_string(kOfxImageEffectPropPixelDepth, 0).unwrap_or_default();
        if depth != "OfxBitDepthFloat" {
            return Err(Failure::with(
                kOfxStatErrImageFormat,
                format!(
                    "CosmeticTransfer works on 32-bit float images only, got {}; convert the input to float",
                    if depth.is_empty() { "an unknown depth".to_string() } else { depth }
                ),
            ));
        }
        let comps = props.get_string(kOfxImageEffectPropComponents, 0).unwrap_or_default();
        let components = match comps.as_str() {
            "OfxImageComponentRGBA" => Components::Rgba,
            "OfxImageComponentRGB" => Components::Rgb,
            "OfxImageComponentAlpha" => Components::Alpha,
            other => {
                return Err(Failure::with(
                    kOfxStatErrImageFormat,
                    format!("CosmeticTransfer needs RGBA or RGB images, got components '{other}'"),
                ))
            }
        };
        let premult = props.get_string(kOfxImageEffectPropPreMultiplication, 0).unwrap_or_default();
        let [x1, y1, x2, y2] = props.get_ints::<4>(kOfxImagePropBounds)?;
        let bounds = OfxRectI { x1, y1, x2: x2.max(x1), y2: y2.max(y1) };
        let row_bytes = props.get_int(kOfxImagePropRowBytes, 0)? as isize;
        let data = props.get_pointer(kOfxImagePropData, 0)?;
        let data = NonNull::new(data as *mut u8)
            .ok_or_else(|| Failure::user("the host gave an image with no pixels"))?;
        let width = (bounds.x2 as i64 - bounds.x1 as i64) as usize;
        let height = (bounds.y2 as i64 - bounds.y1 as i64) as usize;
        if width.saturating_mul(height) > MAX_PIXELS {
            return Err(Failure::with(
                kOfxStatErrMemory,
                format!(
                    "a {width}x{height} image is larger than CosmeticTransfer handles ({MAX_PIXELS} pixels)"
                ),
            ));
        }
        let min_row = width * components.count() * 4;
        if (row_bytes.unsigned_abs()) < min_row {
            return Err(Failure::user(format!(
                "the host gave an image whose rows ({row_bytes} bytes) are shorter than {width} pixels"
            )));
        }
        if !(data.as_ptr() as *const f32).is_aligned() || row_bytes % 4 != 0 {
            return Err(Failure::user("the host gave float pixels that are not 4-byte aligned"));
        }
        Ok(HostImage {
            _guard: guard,
            data,
            bounds,
            row_bytes,
            components,
            premultiplied: premult == "OfxImageAlphaPremultiplied",
        })
    }

    pub fn width(&self) -> usize {
        (self.bounds.x2 as i64 - self.bounds.x1 as i64) as usize
    }
    pub fn height(&self) -> usize {
        (self.bounds.y2 as i64 - self.bounds.y1 as i64) as usize
    }

    fn row_ptr(&self, y: i32) -> Option<*mut f32> {
        if y < self.bounds.y1 || y >= self.bounds.y2 {
            return None;
        }
        let dy = (y as i64 - self.bounds.y1 as i64) as isize;
        // Safety: `dy` is inside the image, so the offset stays inside the host's
        // allocation (rows are `row_bytes` apart from the data pointer, the first row
        // being `y1`; a negative stride walks backwards through memory).
        Some(unsafe { self.data.as_ptr().offset(dy * self.row_bytes) } as *mut f32)
    }

    /// Row `y` (in pixel coordinates) as `width × components` floats.
    pub fn row(&self, y: i32) -> Option<&[f32]> {
        let p = self.row_ptr(y)?;
        // Safety: the row holds at least `width*components` floats (checked against
        // `row_bytes` on construction), float-aligned per the spec, and the image is
        // not written while `&self` is borrowed.
        Some(unsafe { std::slice::from_raw_parts(p, self.width() * self.components.count()) })
    }

    /// Row `y` for writing (output images).
    pub fn row_mut(&mut self, y: i32) -> Option<&mut [f32]> {
        let p = self.row_ptr(y)?;
        // Safety: as `row`; `&mut self` makes this the only live view of the image.
        Some(unsafe { std::slice::from_raw_parts_mut(p, self.width() * self.components.count()) })
    }

    /// Rows `ys` (clipped to the image) for writing at once, e.g. by several threads.
    pub fn rows_mut(&mut self, ys: std::ops::Range<i32>) -> Vec<(i32, &mut [f32])> {
        let n = self.width() * self.components.count();
        (ys.start.max(self.bounds.y1)..ys.end.min(self.bounds.y2))
            .filter_map(|y| self.row_ptr(y).map(|p| (y, p)))
            // Safety: as `row_mut`, and the rows do not overlap: they start `row_bytes`
            // apart and each is `n` floats long, with `|row_bytes| >= 4 n` (checked in
            // `from_guard`); `&mut self` is held for as long as the slices live.
            .map(|(y, p)| (y, unsafe { std::slice::from_raw_parts_mut(p, n) }))
            .collect()
    }
}
