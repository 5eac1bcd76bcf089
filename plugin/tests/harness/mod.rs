//! A small fake OpenFX host for testing the built plugin binary the way a compositing
//! host does: `dlopen` the cdylib, look up `OfxGetNumberOfPlugins` / `OfxGetPlugin`,
//! hand it an `OfxHost` whose `fetchSuite` returns this file's own property,
//! image-effect, parameter, memory, multithread and message suites, and drive the
//! actions.
//!
//! Object model: every handle is a pointer to a Rust object owned by the harness
//! (`PropSet`, `EffectObj`, `ClipObj`, `ParamObj`, `ParamSetObj`); images are
//! `PropSet`s created by `clipGetImage` and freed by `clipReleaseImage`, counted per
//! clip so a test can check that every fetched image was released.
//!
//! C-variadic members (`paramGetValue*`, `message`, `setPersistentMessage`) cannot be
//! *defined* in stable Rust: they are C functions in the `ofx-harness-shim` crate
//! (`plugin/harness-shim`, built with `cc`), which read their variable arguments with
//! `<stdarg.h>` (formatting messages with `vsnprintf`) and forward them to this file's
//! fixed-arity callbacks.
#![allow(dead_code, non_snake_case, clippy::missing_safety_doc)]
// Boxed elements in vectors are deliberate: their addresses are handles given to the
// plugin and must not move when the vector grows.
#![allow(clippy::vec_box)]

pub mod scene;

use cosmetic_ofx::ffi::*;
use ofx_harness_shim as shim;
use std::collections::HashMap;
use std::ffi::{c_char, c_double, c_int, c_uint, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicIsize, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, OnceLock};

// ---------------------------------------------------------------------------
// Locating and loading the plugin binary.
// ---------------------------------------------------------------------------

/// The plugin binary under test: `$COSMETIC_OFX_PLUGIN` when set (e.g. the bundle's
/// `Contents/Linux-x86-64/CosmeticTransfer.ofx`), else the cdylib cargo builds
/// together with the rlib this test links, in the target profile directory (`deps/`
/// and its parent). When it is not there (a custom runner), it is built with
/// `cargo build -p cosmetic-ofx` into a separate target directory, so no lock is
/// shared with the running `cargo test`.
pub fn plugin_path() -> PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        if let Some(p) = std::env::var_os("COSMETIC_OFX_PLUGIN") {
            return PathBuf::from(p);
        }
        let name = format!("{}cosmetic_ofx{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX);
        let exe = std::env::current_exe().expect("test executable path");
        for dir in exe.ancestors().skip(1).take(2) {
            let p = dir.join(&name);
            if p.is_file() {
                return p;
            }
        }
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let target =
            exe.parent().and_then(Path::parent).and_then(Path::parent).unwrap().join("harness-build");
        let st = std::process::Command::new(cargo)
            .args(["build", "-p", "cosmetic-ofx", "--target-dir"])
            .arg(&target)
            .status()
            .expect("run cargo build");
        assert!(st.success(), "cargo build -p cosmetic-ofx failed");
        target.join("debug").join(&name)
    })
    .clone()
}

type GetNumber = unsafe extern "C" fn() -> c_int;
type GetPlugin = unsafe extern "C" fn(c_int) -> *mut OfxPlugin;

/// One loaded copy of the plugin binary. Each `Plugin` is loaded from its own copy of
/// the file, so its globals (`OnceLock`s) are its own and tests do not share state.
pub struct Plugin {
    lib: Option<libloading::Library>,
    pub record: *const OfxPlugin,
    _dir: TempDir,
}

// Safety: the record pointer targets an immutable static in the loaded library, and
// the library handle is only used to keep it loaded; the plugin is FullySafe.
unsafe impl Sync for Plugin {}

pub struct TempDir(pub PathBuf);
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub fn temp_dir(tag: &str) -> TempDir {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "cosmetic-ofx-{}-{}-{}",
        tag,
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    std::fs::create_dir_all(&d).unwrap();
    TempDir(d)
}

impl Plugin {
    pub fn load() -> Plugin {
        let dir = temp_dir("lib");
        let copy = dir.0.join("CosmeticTransfer.ofx");
        std::fs::copy(plugin_path(), &copy).expect("copy plugin binary");
        // Safety: loading our own plugin binary; its initialisers are Rust statics only.
        let lib = unsafe { libloading::Library::new(&copy) }.expect("dlopen plugin");
        // Safety: symbol types as declared in ofxCore.h.
        let n: libloading::Symbol<GetNumber> =
            unsafe { lib.get(b"OfxGetNumberOfPlugins\0") }.expect("symbol");
        // Safety: as above.
        let get: libloading::Symbol<GetPlugin> = unsafe { lib.get(b"OfxGetPlugin\0") }.expect("symbol");
        // Safety: calling the plugin's exported C functions as the spec says.
        assert_eq!(unsafe { n() }, 1, "one plugin in the binary");
        // Safety: as above.
        let record = unsafe { get(0) };
        assert!(!record.is_null());
        Plugin { record, lib: Some(lib), _dir: dir }
    }

    pub fn record(&self) -> &OfxPlugin {
        // Safety: non-NULL, static in the loaded library, which `self` keeps loaded.
        unsafe { &*self.record }
    }

    pub fn set_host(&self) {
        let f = self.record().setHost.expect("setHost");
        // Safety: the fake host lives for the whole process.
        unsafe { f(fake_host() as *const OfxHost as *mut OfxHost) };
    }

    /// Calls the main entry with an action name and raw handles.
    pub fn action(
        &self,
        action: &CStr,
        handle: *const c_void,
        in_args: *const PropSet,
        out_args: *const PropSet,
    ) -> OfxStatus {
        let f = self.record().mainEntry.expect("mainEntry");
        // Safety: handles are harness objects alive for the call.
        unsafe {
            f(action.as_ptr(), handle, in_args as OfxPropertySetHandle, out_args as OfxPropertySetHandle)
        }
    }

    /// setHost → load → describe → describeInContext(context): a described descriptor.
    pub fn described(&self, context: &CStr) -> Box<EffectObj> {
        self.set_host();
        assert_eq!(
            self.action(kOfxActionLoad, std::ptr::null(), std::ptr::null(), std::ptr::null()),
            kOfxStatOK
        );
        let desc = EffectObj::new();
        assert_eq!(
            self.action(kOfxActionDescribe, desc.handle(), std::ptr::null(), std::ptr::null()),
            kOfxStatOK
        );
        let args = PropSet::new();
        args.set(kOfxImageEffectPropContext, vec![Value::s(context)]);
        let st = self.action(kOfxImageEffectActionDescribeInContext, desc.handle(), &*args, std::ptr::null());
        assert_eq!(st, kOfxStatOK);
        desc
    }

    /// The destroy-instance action on `inst`, which must succeed.
    pub fn destroy(&self, inst: &EffectObj) {
        let st = self.action(kOfxActionDestroyInstance, inst.handle(), std::ptr::null(), std::ptr::null());
        assert_eq!(st, kOfxStatOK, "destroy instance");
    }

    pub fn unload(mut self) {
        assert_eq!(
            self.action(kOfxActionUnload, std::ptr::null(), std::ptr::null(), std::ptr::null()),
            kOfxStatOK
        );
        drop(self.lib.take());
    }
}

// ---------------------------------------------------------------------------
// Property sets.
// ---------------------------------------------------------------------------

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Int(c_int),
    Double(f64),
    Str(CString),
    Ptr(usize),
}

impl Value {
    pub fn s(s: &CStr) -> Value {
        Value::Str(s.to_owned())
    }
    pub fn string(s: &str) -> Value {
        Value::Str(CString::new(s).unwrap())
    }
}

#[derive(Default, Debug)]
pub struct PropSet {
    map: Mutex<HashMap<String, Vec<Value>>>,
}

impl PropSet {
    pub fn new() -> Box<PropSet> {
        Box::default()
    }
    pub fn handle(&self) -> OfxPropertySetHandle {
        self as *const PropSet as OfxPropertySetHandle
    }
    pub fn set(&self, name: &CStr, v: Vec<Value>) {
        self.map.lock().unwrap().insert(name.to_string_lossy().into_owned(), v);
    }
    pub fn set_str(&self, name: &str, v: Vec<Value>) {
        self.map.lock().unwrap().insert(name.to_string(), v);
    }
    pub fn remove(&self, name: &str) {
        self.map.lock().unwrap().remove(name);
    }
    pub fn get(&self, name: &str) -> Option<Vec<Value>> {
        self.map.lock().unwrap().get(name).cloned()
    }
    pub fn string(&self, name: &str, i: usize) -> Option<String> {
        match self.get(name)?.get(i)? {
            Value::Str(s) => Some(s.to_string_lossy().into_owned()),
            _ => None,
        }
    }
    pub fn strings(&self, name: &str) -> Vec<String> {
        self.get(name)
            .unwrap_or_default()
            .into_iter()
            .filter_map(|v| if let Value::Str(s) = v { Some(s.to_string_lossy().into_owned()) } else { None })
            .collect()
    }
    pub fn int(&self, name: &str, i: usize) -> Option<c_int> {
        match self.get(name)?.get(i)? {
            Value::Int(v) => Some(*v),
            _ => None,
        }
    }
    pub fn double(&self, name: &str, i: usize) -> Option<f64> {
        match self.get(name)?.get(i)? {
            Value::Double(v) => Some(*v),
            Value::Int(v) => Some(*v as f64),
            _ => None,
        }
    }
    pub fn doubles(&self, name: &str) -> Vec<f64> {
        (0..self.get(name).map_or(0, |v| v.len())).filter_map(|i| self.double(name, i)).collect()
    }
    fn copy_from(&self, other: &PropSet) {
        let m = other.map.lock().unwrap().clone();
        *self.map.lock().unwrap() = m;
    }
}

/// # Safety
/// `h` is a live `PropSet` made by this harness (or NULL).
unsafe fn props<'a>(h: OfxPropertySetHandle) -> Option<&'a PropSet> {
    // Safety: per the function contract.
    unsafe { (h as *const PropSet).as_ref() }
}

/// # Safety
/// `p` is NULL or a NUL-terminated string.
unsafe fn name<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        return None;
    }
    // Safety: per the function contract.
    unsafe { CStr::from_ptr(p) }.to_str().ok()
}

fn set_value(h: OfxPropertySetHandle, n: *const c_char, i: c_int, v: Value) -> OfxStatus {
    // Safety: the plugin passes handles it got from us and NUL-terminated names.
    let (Some(ps), Some(n)) = (unsafe { props(h) }, unsafe { name(n) }) else { return kOfxStatErrBadHandle };
    if i < 0 {
        return kOfxStatErrBadIndex;
    }
    let mut m = ps.map.lock().unwrap();
    let e = m.entry(n.to_string()).or_default();
    while e.len() <= i as usize {
        e.push(v.clone());
    }
    e[i as usize] = v;
    kOfxStatOK
}

fn get_value(h: OfxPropertySetHandle, n: *const c_char, i: c_int) -> Result<Value, OfxStatus> {
    // Safety: as in set_value.
    let (Some(ps), Some(n)) = (unsafe { props(h) }, unsafe { name(n) }) else {
        return Err(kOfxStatErrBadHandle);
    };
    let m = ps.map.lock().unwrap();
    let e = m.get(n).ok_or(kOfxStatErrUnknown)?;
    if i < 0 {
        return Err(kOfxStatErrBadIndex);
    }
    e.get(i as usize).cloned().ok_or(kOfxStatErrBadIndex)
}

unsafe extern "C" fn propSetPointer(
    h: OfxPropertySetHandle,
    n: *const c_char,
    i: c_int,
    v: *mut c_void,
) -> OfxStatus {
    set_value(h, n, i, Value::Ptr(v as usize))
}
unsafe extern "C" fn propSetString(
    h: OfxPropertySetHandle,
    n: *const c_char,
    i: c_int,
    v: *const c_char,
) -> OfxStatus {
    if v.is_null() {
        return kOfxStatErrValue;
    }
    // Safety: the plugin passes a NUL-terminated string.
    set_value(h, n, i, Value::Str(unsafe { CStr::from_ptr(v) }.to_owned()))
}
unsafe extern "C" fn propSetDouble(
    h: OfxPropertySetHandle,
    n: *const c_char,
    i: c_int,
    v: c_double,
) -> OfxStatus {
    set_value(h, n, i, Value::Double(v))
}
unsafe extern "C" fn propSetInt(h: OfxPropertySetHandle, n: *const c_char, i: c_int, v: c_int) -> OfxStatus {
    set_value(h, n, i, Value::Int(v))
}
unsafe extern "C" fn propSetPointerN(
    h: OfxPropertySetHandle,
    n: *const c_char,
    c: c_int,
    v: *const *mut c_void,
) -> OfxStatus {
    for i in 0..c {
        // Safety: the plugin passes `c` values.
        let st = propSetPointer(h, n, i, unsafe { *v.add(i as usize) });
        if st != kOfxStatOK {
            return st;
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn propSetStringN(
    h: OfxPropertySetHandle,
    n: *const c_char,
    c: c_int,
    v: *const *const c_char,
) -> OfxStatus {
    for i in 0..c {
        // Safety: the plugin passes `c` values.
        let st = unsafe { propSetString(h, n, i, *v.add(i as usize)) };
        if st != kOfxStatOK {
            return st;
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn propSetDoubleN(
    h: OfxPropertySetHandle,
    n: *const c_char,
    c: c_int,
    v: *const c_double,
) -> OfxStatus {
    for i in 0..c {
        // Safety: the plugin passes `c` values.
        let st = set_value(h, n, i, Value::Double(unsafe { *v.add(i as usize) }));
        if st != kOfxStatOK {
            return st;
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn propSetIntN(
    h: OfxPropertySetHandle,
    n: *const c_char,
    c: c_int,
    v: *const c_int,
) -> OfxStatus {
    for i in 0..c {
        // Safety: the plugin passes `c` values.
        let st = set_value(h, n, i, Value::Int(unsafe { *v.add(i as usize) }));
        if st != kOfxStatOK {
            return st;
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn propGetPointer(
    h: OfxPropertySetHandle,
    n: *const c_char,
    i: c_int,
    v: *mut *mut c_void,
) -> OfxStatus {
    match get_value(h, n, i) {
        Ok(Value::Ptr(p)) => {
            // Safety: the plugin passes a writable out pointer.
            unsafe { *v = p as *mut c_void };
            kOfxStatOK
        }
        Ok(_) => kOfxStatErrValue,
        Err(e) => e,
    }
}
unsafe extern "C" fn propGetString(
    h: OfxPropertySetHandle,
    n: *const c_char,
    i: c_int,
    v: *mut *mut c_char,
) -> OfxStatus {
    // Safety: as in set_value.
    let (Some(ps), Some(nm)) = (unsafe { props(h) }, unsafe { name(n) }) else { return kOfxStatErrBadHandle };
    let m = ps.map.lock().unwrap();
    match m.get(nm).and_then(|e| e.get(i.max(0) as usize)) {
        Some(Value::Str(s)) => {
            // Safety: writable out pointer; the CString stays in the set until it is
            // overwritten, which the plugin's immediate copy outlives.
            unsafe { *v = s.as_ptr() as *mut c_char };
            kOfxStatOK
        }
        Some(_) => kOfxStatErrValue,
        None if m.contains_key(nm) => kOfxStatErrBadIndex,
        None => kOfxStatErrUnknown,
    }
}
unsafe extern "C" fn propGetDouble(
    h: OfxPropertySetHandle,
    n: *const c_char,
    i: c_int,
    v: *mut c_double,
) -> OfxStatus {
    match get_value(h, n, i) {
        Ok(Value::Double(d)) => {
            // Safety: writable out pointer.
            unsafe { *v = d };
            kOfxStatOK
        }
        Ok(_) => kOfxStatErrValue,
        Err(e) => e,
    }
}
unsafe extern "C" fn propGetInt(
    h: OfxPropertySetHandle,
    n: *const c_char,
    i: c_int,
    v: *mut c_int,
) -> OfxStatus {
    match get_value(h, n, i) {
        Ok(Value::Int(d)) => {
            // Safety: writable out pointer.
            unsafe { *v = d };
            kOfxStatOK
        }
        Ok(_) => kOfxStatErrValue,
        Err(e) => e,
    }
}
unsafe extern "C" fn propGetPointerN(
    h: OfxPropertySetHandle,
    n: *const c_char,
    c: c_int,
    v: *mut *mut c_void,
) -> OfxStatus {
    for i in 0..c {
        // Safety: `c` writable slots.
        let st = unsafe { propGetPointer(h, n, i, v.add(i as usize)) };
        if st != kOfxStatOK {
            return st;
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn propGetStringN(
    h: OfxPropertySetHandle,
    n: *const c_char,
    c: c_int,
    v: *mut *mut c_char,
) -> OfxStatus {
    for i in 0..c {
        // Safety: `c` writable slots.
        let st = unsafe { propGetString(h, n, i, v.add(i as usize)) };
        if st != kOfxStatOK {
            return st;
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn propGetDoubleN(
    h: OfxPropertySetHandle,
    n: *const c_char,
    c: c_int,
    v: *mut c_double,
) -> OfxStatus {
    for i in 0..c {
        // Safety: `c` writable slots.
        let st = unsafe { propGetDouble(h, n, i, v.add(i as usize)) };
        if st != kOfxStatOK {
            return st;
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn propGetIntN(
    h: OfxPropertySetHandle,
    n: *const c_char,
    c: c_int,
    v: *mut c_int,
) -> OfxStatus {
    for i in 0..c {
        // Safety: `c` writable slots.
        let st = unsafe { propGetInt(h, n, i, v.add(i as usize)) };
        if st != kOfxStatOK {
            return st;
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn propReset(h: OfxPropertySetHandle, n: *const c_char) -> OfxStatus {
    // Safety: as in set_value.
    let (Some(ps), Some(n)) = (unsafe { props(h) }, unsafe { name(n) }) else { return kOfxStatErrBadHandle };
    ps.map.lock().unwrap().remove(n);
    kOfxStatOK
}
unsafe extern "C" fn propGetDimension(h: OfxPropertySetHandle, n: *const c_char, c: *mut c_int) -> OfxStatus {
    // Safety: as in set_value.
    let (Some(ps), Some(n)) = (unsafe { props(h) }, unsafe { name(n) }) else { return kOfxStatErrBadHandle };
    match ps.map.lock().unwrap().get(n) {
        Some(e) => {
            // Safety: writable out pointer.
            unsafe { *c = e.len() as c_int };
            kOfxStatOK
        }
        None => kOfxStatErrUnknown,
    }
}

static PROPERTY_SUITE: OfxPropertySuiteV1 = OfxPropertySuiteV1 {
    propSetPointer: Some(propSetPointer),
    propSetString: Some(propSetString),
    propSetDouble: Some(propSetDouble),
    propSetInt: Some(propSetInt),
    propSetPointerN: Some(propSetPointerN),
    propSetStringN: Some(propSetStringN),
    propSetDoubleN: Some(propSetDoubleN),
    propSetIntN: Some(propSetIntN),
    propGetPointer: Some(propGetPointer),
    propGetString: Some(propGetString),
    propGetDouble: Some(propGetDouble),
    propGetInt: Some(propGetInt),
    propGetPointerN: Some(propGetPointerN),
    propGetStringN: Some(propGetStringN),
    propGetDoubleN: Some(propGetDoubleN),
    propGetIntN: Some(propGetIntN),
    propReset: Some(propReset),
    propGetDimension: Some(propGetDimension),
};

// ---------------------------------------------------------------------------
// Effects, clips, params, images.
// ---------------------------------------------------------------------------

/// Pixel storage handed to the plugin: `height` rows of `stride` bytes; OFX row `y1`
/// is the first row in memory for a positive stride and the last for a negative one.
pub struct Buffer {
    ptr: *mut f32,
    len: usize,
    pub bounds: OfxRectI,
    pub comps: usize,
    /// Bytes between rows as given to the plugin (negative: rows go down in memory).
    pub row_bytes: isize,
}
// Safety: plain heap memory; concurrent writes only through disjoint renders.
unsafe impl Send for Buffer {}
// Safety: as above.
unsafe impl Sync for Buffer {}

impl Buffer {
    /// `pad` extra floats per row; `flip` gives a negative row stride.
    pub fn new(bounds: OfxRectI, comps: usize, pad: usize, flip: bool, fill: f32) -> Arc<Buffer> {
        let w = (bounds.x2 - bounds.x1) as usize;
        let h = (bounds.y2 - bounds.y1) as usize;
        let stride = w * comps + pad;
        let v = vec![fill; stride * h.max(1)].into_boxed_slice();
        let len = v.len();
        let ptr = Box::into_raw(v) as *mut f32;
        let rb = (stride * 4) as isize;
        Arc::new(Buffer { ptr, len, bounds, comps, row_bytes: if flip { -rb } else { rb } })
    }
    fn stride(&self) -> usize {
        self.row_bytes.unsigned_abs() / 4
    }
    /// Offset in floats of OFX row `y`'s first pixel.
    fn row_offset(&self, y: i32) -> usize {
        let h = (self.bounds.y2 - self.bounds.y1) as usize;
        let r = (y - self.bounds.y1) as usize;
        if self.row_bytes < 0 {
            (h - 1 - r) * self.stride()
        } else {
            r * self.stride()
        }
    }
    /// The pointer given as kOfxImagePropData (row y1, pixel x1).
    pub fn data(&self) -> *mut c_void {
        // Safety: offset inside the allocation.
        unsafe { self.ptr.add(self.row_offset(self.bounds.y1)) as *mut c_void }
    }
    pub fn get(&self, x: i32, y: i32) -> Vec<f32> {
        let i = self.row_offset(y) + (x - self.bounds.x1) as usize * self.comps;
        // Safety: in bounds (callers stay inside `bounds`); no render is running.
        let s = unsafe { std::slice::from_raw_parts(self.ptr, self.len) };
        s[i..i + self.comps].to_vec()
    }
    pub fn set(&self, x: i32, y: i32, v: &[f32]) {
        let i = self.row_offset(y) + (x - self.bounds.x1) as usize * self.comps;
        // Safety: in bounds; no render is running while a test fills a buffer.
        let s = unsafe { std::slice::from_raw_parts_mut(self.ptr, self.len) };
        s[i..i + self.comps].copy_from_slice(&v[..self.comps]);
    }
    pub fn fill(&self, v: f32) {
        // Safety: whole allocation; no render is running.
        unsafe { std::slice::from_raw_parts_mut(self.ptr, self.len) }.fill(v);
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // Safety: `ptr`/`len` came from `Box::into_raw` of a boxed slice.
        drop(unsafe { Box::from_raw(std::ptr::slice_from_raw_parts_mut(self.ptr, self.len)) });
    }
}

/// An image a clip returns: pixels plus the properties that describe them.
#[derive(Clone)]
pub struct ClipImage {
    pub buf: Arc<Buffer>,
    pub depth: CString,
    pub components: CString,
    pub premult: CString,
    /// Bounds to report instead of the buffer's (a misbehaving host).
    pub claimed_bounds: Option<OfxRectI>,
}

impl ClipImage {
    pub fn float(buf: Arc<Buffer>, premultiplied: bool) -> ClipImage {
        let components = match buf.comps {
            4 => kOfxImageComponentRGBA,
            3 => kOfxImageComponentRGB,
            _ => kOfxImageComponentAlpha,
        };
        ClipImage {
            buf,
            depth: kOfxBitDepthFloat.to_owned(),
            components: components.to_owned(),
            premult: if premultiplied { kOfxImagePreMultiplied } else { kOfxImageUnPreMultiplied }.to_owned(),
            claimed_bounds: None,
        }
    }
}

pub struct ClipObj {
    pub name: String,
    pub props: Box<PropSet>,
    pub rod: Mutex<OfxRectD>,
    /// Images by time (`None` = any time).
    pub images: Mutex<HashMap<Option<u64>, ClipImage>>,
    pub live: AtomicIsize,
    pub fetched: AtomicUsize,
}

impl ClipObj {
    pub fn set_image(&self, time: Option<f64>, img: ClipImage) {
        self.images.lock().unwrap().insert(time.map(f64::to_bits), img);
    }
    pub fn set_connected(&self, c: bool) {
        self.props.set(kOfxImageClipPropConnected, vec![Value::Int(c as c_int)]);
    }
}

pub struct ParamObj {
    pub name: String,
    pub kind: String,
    pub props: Box<PropSet>,
    pub value: Mutex<Value>,
}

#[derive(Default)]
pub struct ParamSetObj {
    pub params: Mutex<Vec<Box<ParamObj>>>,
    pub props: Box<PropSet>,
}

impl ParamSetObj {
    pub fn find(&self, n: &str) -> Option<*const ParamObj> {
        self.params.lock().unwrap().iter().find(|p| p.name == n).map(|p| &**p as *const ParamObj)
    }
}

pub struct EffectObj {
    pub props: Box<PropSet>,
    pub params: ParamSetObj,
    pub clips: Mutex<Vec<Box<ClipObj>>>,
    pub abort: AtomicBool,
}

impl EffectObj {
    pub fn new() -> Box<EffectObj> {
        let e = Box::new(EffectObj {
            props: PropSet::new(),
            params: ParamSetObj::default(),
            clips: Mutex::new(Vec::new()),
            abort: AtomicBool::new(false),
        });
        e.props.set(kOfxPropType, vec![Value::s(kOfxTypeImageEffect)]);
        e
    }
    pub fn handle(&self) -> *const c_void {
        self as *const EffectObj as *const c_void
    }
    pub fn clip(&self, n: &str) -> Option<&ClipObj> {
        let clips = self.clips.lock().unwrap();
        let c = clips.iter().find(|c| c.name == n)?;
        let p = &**c as *const ClipObj;
        // Safety: clips are boxed and never removed while the effect lives.
        Some(unsafe { &*p })
    }
    pub fn clip_names(&self) -> Vec<String> {
        self.clips.lock().unwrap().iter().map(|c| c.name.clone()).collect()
    }
    /// Images fetched from the clips and not released yet.
    pub fn live_images(&self) -> isize {
        self.clips.lock().unwrap().iter().map(|c| c.live.load(Ordering::SeqCst)).sum()
    }
    pub fn param(&self, n: &str) -> Option<&ParamObj> {
        // Safety: params are boxed and never removed while the effect lives.
        self.params.find(n).map(|p| unsafe { &*p })
    }
    pub fn param_names(&self) -> Vec<String> {
        self.params.params.lock().unwrap().iter().map(|p| p.name.clone()).collect()
    }
    pub fn set_param(&self, n: &str, v: Value) {
        *self.param(n).unwrap_or_else(|| panic!("no param {n}")).value.lock().unwrap() = v;
    }

    /// An instance of a described effect in `context`: clips and params copied from
    /// the descriptor, params at their defaults, clips connected with an empty RoD.
    pub fn instance_of(desc: &EffectObj, context: &CStr) -> Box<EffectObj> {
        let inst = EffectObj::new();
        inst.props.copy_from(&desc.props);
        inst.props.set(kOfxPropType, vec![Value::s(kOfxTypeImageEffectInstance)]);
        inst.props.set(kOfxImageEffectPropContext, vec![Value::s(context)]);
        for c in desc.clips.lock().unwrap().iter() {
            let nc = new_clip(&c.name);
            nc.props.copy_from(&c.props);
            nc.set_connected(true);
            inst.clips.lock().unwrap().push(nc);
        }
        for p in desc.params.params.lock().unwrap().iter() {
            let props = PropSet::new();
            props.copy_from(&p.props);
            let default = p.props.get("OfxParamPropDefault").and_then(|v| v.first().cloned()).unwrap_or(
                match p.kind.as_str() {
                    "OfxParamTypeString" => Value::string(""),
                    "OfxParamTypeBoolean" => Value::Int(0),
                    _ => Value::Double(0.0),
                },
            );
            inst.params.params.lock().unwrap().push(Box::new(ParamObj {
                name: p.name.clone(),
                kind: p.kind.clone(),
                props,
                value: Mutex::new(default),
            }));
        }
        inst
    }
}

fn new_clip(n: &str) -> Box<ClipObj> {
    let c = Box::new(ClipObj {
        name: n.to_string(),
        props: PropSet::new(),
        rod: Mutex::new(OfxRectD::default()),
        images: Mutex::new(HashMap::new()),
        live: AtomicIsize::new(0),
        fetched: AtomicUsize::new(0),
    });
    c.props.set(kOfxPropType, vec![Value::s(kOfxTypeClip)]);
    c.props.set_str("OfxPropName", vec![Value::string(n)]);
    c
}

/// # Safety
/// `h` is NULL or an `EffectObj` made by the harness and alive.
unsafe fn effect<'a>(h: OfxImageEffectHandle) -> Option<&'a EffectObj> {
    // Safety: per the contract.
    unsafe { (h as *const EffectObj).as_ref() }
}

unsafe extern "C" fn getPropertySet(h: OfxImageEffectHandle, out: *mut OfxPropertySetHandle) -> OfxStatus {
    // Safety: handle from us.
    let Some(e) = (unsafe { effect(h) }) else { return kOfxStatErrBadHandle };
    // Safety: writable out pointer.
    unsafe { *out = e.props.handle() };
    kOfxStatOK
}
unsafe extern "C" fn getParamSet(h: OfxImageEffectHandle, out: *mut OfxParamSetHandle) -> OfxStatus {
    // Safety: handle from us.
    let Some(e) = (unsafe { effect(h) }) else { return kOfxStatErrBadHandle };
    // Safety: writable out pointer.
    unsafe { *out = &e.params as *const ParamSetObj as OfxParamSetHandle };
    kOfxStatOK
}
unsafe extern "C" fn clipDefine(
    h: OfxImageEffectHandle,
    n: *const c_char,
    out: *mut OfxPropertySetHandle,
) -> OfxStatus {
    // Safety: handle and name from the plugin.
    let (Some(e), Some(n)) = (unsafe { effect(h) }, unsafe { name(n) }) else { return kOfxStatErrBadHandle };
    if e.clip(n).is_some() {
        return kOfxStatErrExists;
    }
    let c = new_clip(n);
    // Safety: writable out pointer.
    unsafe { *out = c.props.handle() };
    e.clips.lock().unwrap().push(c);
    kOfxStatOK
}
unsafe extern "C" fn clipGetHandle(
    h: OfxImageEffectHandle,
    n: *const c_char,
    clip: *mut OfxImageClipHandle,
    out: *mut OfxPropertySetHandle,
) -> OfxStatus {
    // Safety: handle and name from the plugin.
    let (Some(e), Some(n)) = (unsafe { effect(h) }, unsafe { name(n) }) else { return kOfxStatErrBadHandle };
    let Some(c) = e.clip(n) else { return kOfxStatErrUnknown };
    // Safety: writable out pointers (the property one may be NULL).
    unsafe {
        *clip = c as *const ClipObj as OfxImageClipHandle;
        if !out.is_null() {
            *out = c.props.handle();
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn clipGetPropertySet(
    clip: OfxImageClipHandle,
    out: *mut OfxPropertySetHandle,
) -> OfxStatus {
    // Safety: clip handle from us.
    let Some(c) = (unsafe { (clip as *const ClipObj).as_ref() }) else { return kOfxStatErrBadHandle };
    // Safety: writable out pointer.
    unsafe { *out = c.props.handle() };
    kOfxStatOK
}

/// Image property sets remember their clip so release can count.
struct ImageProps {
    props: PropSet,
    clip: *const ClipObj,
}

unsafe extern "C" fn clipGetImage(
    clip: OfxImageClipHandle,
    time: OfxTime,
    _region: *const OfxRectD,
    out: *mut OfxPropertySetHandle,
) -> OfxStatus {
    // Safety: clip handle from us.
    let Some(c) = (unsafe { (clip as *const ClipObj).as_ref() }) else { return kOfxStatErrBadHandle };
    if c.props.int("OfxImageClipPropConnected", 0) == Some(0) || c.props.int("HarnessNoImage", 0) == Some(1) {
        return kOfxStatFailed;
    }
    let img = {
        let m = c.images.lock().unwrap();
        match m.get(&Some(time.to_bits())).or_else(|| m.get(&None)) {
            Some(i) => i.clone(),
            None => return kOfxStatFailed,
        }
    };
    let ip = Box::new(ImageProps { props: PropSet::default(), clip: c });
    let p = &ip.props;
    let b = img.claimed_bounds.unwrap_or(img.buf.bounds);
    p.set(kOfxPropType, vec![Value::s(kOfxTypeImage)]);
    p.set(kOfxImagePropData, vec![Value::Ptr(img.buf.data() as usize)]);
    p.set(kOfxImagePropBounds, vec![Value::Int(b.x1), Value::Int(b.y1), Value::Int(b.x2), Value::Int(b.y2)]);
    p.set(
        kOfxImagePropRegionOfDefinition,
        vec![Value::Int(b.x1), Value::Int(b.y1), Value::Int(b.x2), Value::Int(b.y2)],
    );
    p.set(kOfxImagePropRowBytes, vec![Value::Int(img.buf.row_bytes as c_int)]);
    p.set(kOfxImageEffectPropPixelDepth, vec![Value::Str(img.depth.clone())]);
    p.set(kOfxImageEffectPropComponents, vec![Value::Str(img.components.clone())]);
    p.set(kOfxImageEffectPropPreMultiplication, vec![Value::Str(img.premult.clone())]);
    p.set(kOfxImagePropPixelAspectRatio, vec![Value::Double(1.0)]);
    c.live.fetch_add(1, Ordering::SeqCst);
    c.fetched.fetch_add(1, Ordering::SeqCst);
    // `ImageProps` starts with its PropSet (repr(Rust) gives no such promise, so the
    // handle is the PropSet's own address, and release finds the box from a registry).
    let handle = p.handle();
    live_images().lock().unwrap().insert(handle as usize, ip);
    // Safety: writable out pointer.
    unsafe { *out = handle };
    kOfxStatOK
}

fn live_images() -> &'static Mutex<HashMap<usize, Box<ImageProps>>> {
    static M: OnceLock<Mutex<HashMap<usize, Box<ImageProps>>>> = OnceLock::new();
    M.get_or_init(Default::default)
}
// Safety: the raw clip pointer in `ImageProps` is only used to count releases while
// the clip (owned by a live test) exists.
unsafe impl Send for ImageProps {}

unsafe extern "C" fn clipReleaseImage(h: OfxPropertySetHandle) -> OfxStatus {
    let Some(ip) = live_images().lock().unwrap().remove(&(h as usize)) else { return kOfxStatErrBadHandle };
    // Safety: the clip outlives its images in every test.
    unsafe { (*ip.clip).live.fetch_sub(1, Ordering::SeqCst) };
    kOfxStatOK
}
unsafe extern "C" fn clipGetRegionOfDefinition(
    clip: OfxImageClipHandle,
    _t: OfxTime,
    out: *mut OfxRectD,
) -> OfxStatus {
    // Safety: clip handle from us.
    let Some(c) = (unsafe { (clip as *const ClipObj).as_ref() }) else { return kOfxStatErrBadHandle };
    // Safety: writable out pointer.
    unsafe { *out = *c.rod.lock().unwrap() };
    kOfxStatOK
}
unsafe extern "C" fn abort(h: OfxImageEffectHandle) -> c_int {
    // Safety: handle from us.
    unsafe { effect(h) }.map_or(0, |e| e.abort.load(Ordering::SeqCst) as c_int)
}
unsafe extern "C" fn imageMemoryAlloc(
    _h: OfxImageEffectHandle,
    n: usize,
    out: *mut OfxImageMemoryHandle,
) -> OfxStatus {
    let mut p = std::ptr::null_mut();
    // Safety: delegated to memoryAlloc with a local out pointer.
    let st = unsafe { memoryAlloc(std::ptr::null_mut(), n, &mut p) };
    // Safety: writable out pointer.
    unsafe { *out = p };
    st
}
unsafe extern "C" fn imageMemoryFree(h: OfxImageMemoryHandle) -> OfxStatus {
    // Safety: `h` came from imageMemoryAlloc.
    unsafe { memoryFree(h) }
}
unsafe extern "C" fn imageMemoryLock(h: OfxImageMemoryHandle, out: *mut *mut c_void) -> OfxStatus {
    // Safety: writable out pointer; the memory handle is the memory itself.
    unsafe { *out = h };
    kOfxStatOK
}
unsafe extern "C" fn imageMemoryUnlock(_h: OfxImageMemoryHandle) -> OfxStatus {
    kOfxStatOK
}

static IMAGE_EFFECT_SUITE: OfxImageEffectSuiteV1 = OfxImageEffectSuiteV1 {
    getPropertySet: Some(getPropertySet),
    getParamSet: Some(getParamSet),
    clipDefine: Some(clipDefine),
    clipGetHandle: Some(clipGetHandle),
    clipGetPropertySet: Some(clipGetPropertySet),
    clipGetImage: Some(clipGetImage),
    clipReleaseImage: Some(clipReleaseImage),
    clipGetRegionOfDefinition: Some(clipGetRegionOfDefinition),
    abort: Some(abort),
    imageMemoryAlloc: Some(imageMemoryAlloc),
    imageMemoryFree: Some(imageMemoryFree),
    imageMemoryLock: Some(imageMemoryLock),
    imageMemoryUnlock: Some(imageMemoryUnlock),
};

// Parameters.

unsafe extern "C" fn paramDefine(
    set: OfxParamSetHandle,
    kind: *const c_char,
    n: *const c_char,
    out: *mut OfxPropertySetHandle,
) -> OfxStatus {
    // Safety: param-set handle from us; strings from the plugin.
    let (Some(s), Some(k), Some(n)) =
        (unsafe { (set as *const ParamSetObj).as_ref() }, unsafe { name(kind) }, unsafe { name(n) })
    else {
        return kOfxStatErrBadHandle;
    };
    if s.find(n).is_some() {
        return kOfxStatErrExists;
    }
    let p = Box::new(ParamObj {
        name: n.into(),
        kind: k.into(),
        props: PropSet::new(),
        value: Mutex::new(Value::Int(0)),
    });
    p.props.set(kOfxPropType, vec![Value::s(kOfxTypeParameter)]);
    p.props.set_str("OfxPropName", vec![Value::string(n)]);
    p.props.set_str("OfxParamPropType", vec![Value::string(k)]);
    if !out.is_null() {
        // Safety: writable out pointer.
        unsafe { *out = p.props.handle() };
    }
    s.params.lock().unwrap().push(p);
    kOfxStatOK
}
unsafe extern "C" fn paramGetHandle(
    set: OfxParamSetHandle,
    n: *const c_char,
    out: *mut OfxParamHandle,
    props_out: *mut OfxPropertySetHandle,
) -> OfxStatus {
    // Safety: param-set handle from us; name from the plugin.
    let (Some(s), Some(n)) = (unsafe { (set as *const ParamSetObj).as_ref() }, unsafe { name(n) }) else {
        return kOfxStatErrBadHandle;
    };
    let Some(p) = s.find(n) else { return kOfxStatErrUnknown };
    // Safety: writable out pointers (the property one may be NULL); `p` is boxed.
    unsafe {
        *out = p as OfxParamHandle;
        if !props_out.is_null() {
            *props_out = (*p).props.handle();
        }
    }
    kOfxStatOK
}
unsafe extern "C" fn paramSetGetPropertySet(
    set: OfxParamSetHandle,
    out: *mut OfxPropertySetHandle,
) -> OfxStatus {
    // Safety: param-set handle from us.
    let Some(s) = (unsafe { (set as *const ParamSetObj).as_ref() }) else { return kOfxStatErrBadHandle };
    // Safety: writable out pointer.
    unsafe { *out = s.props.handle() };
    kOfxStatOK
}
unsafe extern "C" fn paramGetPropertySet(p: OfxParamHandle, out: *mut OfxPropertySetHandle) -> OfxStatus {
    // Safety: param handle from us.
    let Some(p) = (unsafe { (p as *const ParamObj).as_ref() }) else { return kOfxStatErrBadHandle };
    // Safety: writable out pointer.
    unsafe { *out = p.props.handle() };
    kOfxStatOK
}
/// Writes a param's value to the one out pointer the plugin passes.
fn write_param(p: OfxParamHandle, out: *mut c_void) -> OfxStatus {
    // Safety: param handle from us.
    let Some(p) = (unsafe { (p as *const ParamObj).as_ref() }) else { return kOfxStatErrBadHandle };
    if out.is_null() {
        return kOfxStatErrBadHandle;
    }
    let v = p.value.lock().unwrap();
    // Safety: the out pointer has the C type of the param's kind (double*, int*,
    // char**), per ofxParam.h; string values live in the param until changed.
    unsafe {
        match (p.kind.as_str(), &*v) {
            ("OfxParamTypeDouble", Value::Double(d)) => *(out as *mut f64) = *d,
            ("OfxParamTypeBoolean" | "OfxParamTypeInteger", Value::Int(i)) => *(out as *mut c_int) = *i,
            ("OfxParamTypeString", Value::Str(s)) => *(out as *mut *const c_char) = s.as_ptr(),
            _ => return kOfxStatErrValue,
        }
    }
    kOfxStatOK
}
/// `paramGetValue*` through the C shim: how many pointers the call carries.
unsafe extern "C" fn param_arity(p: *mut c_void) -> c_int {
    // Safety: param handle from us (anything else is refused by a bad arity).
    match unsafe { (p as *const ParamObj).as_ref() } {
        Some(_) => 1,
        None => -1,
    }
}
/// `paramGetValue*` through the C shim: the value, written through its one pointer.
unsafe extern "C" fn param_get(
    p: *mut c_void,
    _has_time: c_int,
    _time: c_double,
    outs: *mut *mut c_void,
    n: c_int,
) -> OfxStatus {
    if n != 1 || outs.is_null() {
        return kOfxStatErrBadHandle;
    }
    // Safety: the shim passes `n` (= 1) pointers read from the variadic call.
    write_param(p as OfxParamHandle, unsafe { *outs })
}

static PARAMETER_SUITE: OfxParameterSuiteV1 = OfxParameterSuiteV1 {
    paramDefine: Some(paramDefine),
    paramGetHandle: Some(paramGetHandle),
    paramSetGetPropertySet: Some(paramSetGetPropertySet),
    paramGetPropertySet: Some(paramGetPropertySet),
    // The C-variadic members, defined in C (plugin/harness-shim).
    paramGetValue: Some(shim::ofxshim_paramGetValue),
    paramGetValueAtTime: Some(shim::ofxshim_paramGetValueAtTime),
    paramGetDerivative: None,
    paramGetIntegral: None,
    paramSetValue: None,
    paramSetValueAtTime: None,
    paramGetNumKeys: None,
    paramGetKeyTime: None,
    paramGetKeyIndex: None,
    paramDeleteKey: None,
    paramDeleteAllKeys: None,
    paramCopy: None,
    paramEditBegin: None,
    paramEditEnd: None,
};

// Memory.

unsafe extern "C" fn memoryAlloc(_h: *mut c_void, n: usize, out: *mut *mut c_void) -> OfxStatus {
    let layout = std::alloc::Layout::from_size_align(n + 16, 16).unwrap();
    // Safety: non-zero size layout.
    let p = unsafe { std::alloc::alloc(layout) };
    if p.is_null() {
        return kOfxStatErrMemory;
    }
    // Safety: the first 16 bytes hold the size; the caller gets the rest.
    unsafe {
        *(p as *mut usize) = n;
        *out = p.add(16) as *mut c_void;
    }
    kOfxStatOK
}
unsafe extern "C" fn memoryFree(p: *mut c_void) -> OfxStatus {
    if p.is_null() {
        return kOfxStatErrBadHandle;
    }
    // Safety: `p` came from memoryAlloc, 16 bytes past the size header.
    unsafe {
        let base = (p as *mut u8).sub(16);
        let n = *(base as *const usize);
        std::alloc::dealloc(base, std::alloc::Layout::from_size_align(n + 16, 16).unwrap());
    }
    kOfxStatOK
}
static MEMORY_SUITE: OfxMemorySuiteV1 =
    OfxMemorySuiteV1 { memoryAlloc: Some(memoryAlloc), memoryFree: Some(memoryFree) };

// Multithread.

thread_local!(static SPAWNED: std::cell::Cell<Option<c_uint>> = const { std::cell::Cell::new(None) });

struct SendPtr(*mut c_void);
// Safety: the plugin promises its custom argument may be used from the threads it asks for.
unsafe impl Send for SendPtr {}
// Safety: as above.
unsafe impl Sync for SendPtr {}

unsafe extern "C" fn multiThread(f: OfxThreadFunctionV1, n: c_uint, arg: *mut c_void) -> OfxStatus {
    let arg = SendPtr(arg);
    let arg = &arg;
    std::thread::scope(|s| {
        for i in 0..n.max(1) {
            s.spawn(move || {
                SPAWNED.with(|c| c.set(Some(i)));
                // Safety: the plugin's thread function with its own argument.
                unsafe { f(i, n.max(1), arg.0) };
            });
        }
    });
    kOfxStatOK
}
unsafe extern "C" fn multiThreadNumCPUs(n: *mut c_uint) -> OfxStatus {
    // Safety: writable out pointer.
    unsafe { *n = std::thread::available_parallelism().map_or(1, |n| n.get()) as c_uint };
    kOfxStatOK
}
unsafe extern "C" fn multiThreadIndex(n: *mut c_uint) -> OfxStatus {
    // Safety: writable out pointer.
    unsafe { *n = SPAWNED.with(|c| c.get()).unwrap_or(0) };
    kOfxStatOK
}
unsafe extern "C" fn multiThreadIsSpawnedThread() -> c_int {
    SPAWNED.with(|c| c.get()).is_some() as c_int
}

/// A recursive-count mutex usable across C calls (lock and unlock are separate calls).
struct CMutex {
    count: Mutex<(Option<std::thread::ThreadId>, c_int)>,
    cv: Condvar,
}
unsafe extern "C" fn mutexCreate(out: *mut OfxMutexHandle, lock_count: c_int) -> OfxStatus {
    let owner = (lock_count > 0).then(|| std::thread::current().id());
    let m = Box::new(CMutex { count: Mutex::new((owner, lock_count.max(0))), cv: Condvar::new() });
    // Safety: writable out pointer.
    unsafe { *out = Box::into_raw(m) as OfxMutexHandle };
    kOfxStatOK
}
unsafe extern "C" fn mutexDestroy(m: OfxMutexHandle) -> OfxStatus {
    if m.is_null() {
        return kOfxStatErrBadHandle;
    }
    // Safety: made by mutexCreate, destroyed once.
    drop(unsafe { Box::from_raw(m as *mut CMutex) });
    kOfxStatOK
}
fn cmutex<'a>(m: OfxMutexHandle) -> Option<&'a CMutex> {
    // Safety: handles come from mutexCreate.
    unsafe { (m as *const CMutex).as_ref() }
}
unsafe extern "C" fn mutexLock(m: OfxMutexHandle) -> OfxStatus {
    let Some(m) = cmutex(m) else { return kOfxStatErrBadHandle };
    let me = std::thread::current().id();
    let mut g = m.count.lock().unwrap();
    while g.1 > 0 && g.0 != Some(me) {
        g = m.cv.wait(g).unwrap();
    }
    *g = (Some(me), g.1 + 1);
    kOfxStatOK
}
unsafe extern "C" fn mutexUnLock(m: OfxMutexHandle) -> OfxStatus {
    let Some(m) = cmutex(m) else { return kOfxStatErrBadHandle };
    let mut g = m.count.lock().unwrap();
    if g.1 == 0 || g.0 != Some(std::thread::current().id()) {
        return kOfxStatErrValue;
    }
    g.1 -= 1;
    if g.1 == 0 {
        g.0 = None;
        m.cv.notify_one();
    }
    kOfxStatOK
}
unsafe extern "C" fn mutexTryLock(m: OfxMutexHandle) -> OfxStatus {
    let Some(c) = cmutex(m) else { return kOfxStatErrBadHandle };
    let me = std::thread::current().id();
    let mut g = c.count.lock().unwrap();
    if g.1 > 0 && g.0 != Some(me) {
        return kOfxStatFailed;
    }
    *g = (Some(me), g.1 + 1);
    kOfxStatOK
}
static MULTITHREAD_SUITE: OfxMultiThreadSuiteV1 = OfxMultiThreadSuiteV1 {
    multiThread: Some(multiThread),
    multiThreadNumCPUs: Some(multiThreadNumCPUs),
    multiThreadIndex: Some(multiThreadIndex),
    multiThreadIsSpawnedThread: Some(multiThreadIsSpawnedThread),
    mutexCreate: Some(mutexCreate),
    mutexDestroy: Some(mutexDestroy),
    mutexLock: Some(mutexLock),
    mutexUnLock: Some(mutexUnLock),
    mutexTryLock: Some(mutexTryLock),
};

// Messages.

/// One message the plugin posted.
#[derive(Clone, Debug)]
pub struct Message {
    pub handle: usize,
    pub kind: String,
    pub text: String,
    pub persistent: bool,
}

pub fn messages() -> &'static Mutex<Vec<Message>> {
    static M: OnceLock<Mutex<Vec<Message>>> = OnceLock::new();
    M.get_or_init(Default::default)
}

/// Messages posted on one handle (persistent ones still standing, and one-offs).
pub fn messages_for(handle: *const c_void) -> Vec<Message> {
    messages().lock().unwrap().iter().filter(|m| m.handle == handle as usize).cloned().collect()
}

/// `message` / `setPersistentMessage` through the C shim: the text already formatted.
unsafe extern "C" fn record(
    h: *mut c_void,
    kind: *const c_char,
    _id: *const c_char,
    text: *const c_char,
    persistent: c_int,
) -> OfxStatus {
    // Safety: NUL-terminated strings from the shim, alive for the call.
    let (kind, text) =
        unsafe { (name(kind).unwrap_or("").to_string(), name(text).unwrap_or("").to_string()) };
    let persistent = persistent != 0;
    let mut m = messages().lock().unwrap();
    if persistent {
        m.retain(|x| !(x.persistent && x.handle == h as usize));
    }
    m.push(Message { handle: h as usize, kind, text, persistent });
    kOfxStatOK
}
unsafe extern "C" fn clearPersistentMessage(h: *mut c_void) -> OfxStatus {
    messages().lock().unwrap().retain(|x| !(x.persistent && x.handle == h as usize));
    kOfxStatOK
}
static MESSAGE_SUITE_V2: OfxMessageSuiteV2 = OfxMessageSuiteV2 {
    message: Some(shim::ofxshim_message),
    setPersistentMessage: Some(shim::ofxshim_setPersistentMessage),
    clearPersistentMessage: Some(clearPersistentMessage),
};
static MESSAGE_SUITE_V1: OfxMessageSuiteV1 = OfxMessageSuiteV1 { message: Some(shim::ofxshim_message) };

// ---------------------------------------------------------------------------
// The host.
// ---------------------------------------------------------------------------

/// Suites fetched, by name and version, in order (for tests).
pub fn fetched_suites() -> &'static Mutex<Vec<(String, c_int)>> {
    static M: OnceLock<Mutex<Vec<(String, c_int)>>> = OnceLock::new();
    M.get_or_init(Default::default)
}

unsafe extern "C" fn fetchSuite(_host: OfxPropertySetHandle, n: *const c_char, v: c_int) -> *const c_void {
    // Safety: NUL-terminated suite name from the plugin.
    let Some(n) = (unsafe { name(n) }) else { return std::ptr::null() };
    fetched_suites().lock().unwrap().push((n.to_string(), v));
    match (n, v) {
        ("OfxPropertySuite", 1) => &PROPERTY_SUITE as *const _ as *const c_void,
        ("OfxImageEffectSuite", 1) => &IMAGE_EFFECT_SUITE as *const _ as *const c_void,
        ("OfxParameterSuite", 1) => &PARAMETER_SUITE as *const _ as *const c_void,
        ("OfxMemorySuite", 1) => &MEMORY_SUITE as *const _ as *const c_void,
        ("OfxMultiThreadSuite", 1) => &MULTITHREAD_SUITE as *const _ as *const c_void,
        ("OfxMessageSuite", 1) => &MESSAGE_SUITE_V1 as *const _ as *const c_void,
        ("OfxMessageSuite", 2) => &MESSAGE_SUITE_V2 as *const _ as *const c_void,
        _ => std::ptr::null(),
    }
}

struct HostBox(OfxHost, Box<PropSet>);
// Safety: the host record is immutable after creation; its property set is a Mutex.
unsafe impl Send for HostBox {}
// Safety: as above.
unsafe impl Sync for HostBox {}

/// The process-wide fake host.
pub fn fake_host() -> &'static OfxHost {
    static H: OnceLock<HostBox> = OnceLock::new();
    &H.get_or_init(|| {
        shim::register(param_arity, param_get, record);
        let p = PropSet::new();
        p.set(kOfxPropType, vec![Value::s(kOfxTypeImageEffectHost)]);
        p.set(kOfxPropName, vec![Value::string("org.cosmetic.testhost")]);
        p.set(kOfxPropLabel, vec![Value::string("cosmetic-ofx test host")]);
        p.set(kOfxImageEffectPropSupportsMultiResolution, vec![Value::Int(1)]);
        p.set(kOfxImageEffectPropSupportsTiles, vec![Value::Int(1)]);
        p.set(
            kOfxImageEffectPropSupportedContexts,
            vec![Value::s(kOfxImageEffectContextGeneral), Value::s(kOfxImageEffectContextFilter)],
        );
        p.set(kOfxImageEffectPropSupportedPixelDepths, vec![Value::s(kOfxBitDepthFloat)]);
        HostBox(OfxHost { host: p.handle(), fetchSuite: Some(fetchSuite) }, p)
    })
    .0
}
