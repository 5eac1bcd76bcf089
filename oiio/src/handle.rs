//! The unsafe boundary: loading the shim library, owned handles over its C objects, and
//! the status-code → error conversion. Everything `pub(crate)`; the public API in
//! `lib.rs` is safe.
//!
//! # Loaded on first use
//!
//! The shim is a shared library (`libcosmetic_oiio_shim.so`, linked against
//! OpenImageIO by `build.rs`) embedded in this crate, not linked into the process:
//! Debian's OIIO 2.4 pulls in ~260 libraries whose loading costs ~0.3 s CPU and
//! ~130 MB at every process start, so a process that never reads a file through OIIO
//! (`cosmetic --help`, a native-only batch, a host loading the plugin) must not pay it.
//! [`shim`] loads it once per process on the first call, from `$COSMETIC_OIIO_SHIM` if
//! set (a packaged copy) or else from the embedded bytes through an anonymous in-memory
//! file (`memfd_create`, Linux), so nothing is written to disk and the binary stays
//! self-contained. Every FFI call goes through the returned function table.

use crate::raw;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::ptr::{self, NonNull};
use std::sync::OnceLock;

/// The shim built by `build.rs`.
static EMBEDDED: &[u8] = include_bytes!(env!("COSMETIC_OIIO_SHIM_SO"));

/// Status of a shim that could not be loaded (not one of the shim's own codes).
pub(crate) const ERR_LOAD: c_int = -1;

static SHIM: OnceLock<Result<raw::Shim, String>> = OnceLock::new();

/// The shim's function table, loading it on the first call.
pub(crate) fn shim() -> Result<&'static raw::Shim, Failure> {
    SHIM.get_or_init(load).as_ref().map_err(|m| Failure { code: ERR_LOAD, message: m.clone() })
}

/// Whether this process has loaded OpenImageIO (tests and `--version`).
pub(crate) fn is_loaded() -> bool {
    SHIM.get().is_some_and(|r| r.is_ok())
}

const MISSING_HINT: &str = "OpenImageIO is needed at run time for this file: install it (Debian: \
     apt-get install libopenimageio2.4, or `bash scripts/setup.sh`), or read and write EXR/PNG/JPEG/TIFF \
     with --io native";

fn load() -> Result<raw::Shim, String> {
    if let Some(path) = std::env::var_os("COSMETIC_OIIO_SHIM").filter(|p| !p.is_empty()) {
        // Safety: loading runs the initialisers of the shim, OIIO and its dependencies,
        // which have no preconditions; `Shim::new` resolves every symbol of the header
        // by name, so the file must be a build of this crate's shim (same header), which
        // is what $COSMETIC_OIIO_SHIM documents.
        return unsafe { raw::Shim::new(&path) }.map_err(|e| {
            let shown = std::path::Path::new(&path).display();
            format!("cannot load the OpenImageIO shim $COSMETIC_OIIO_SHIM={shown}: {e}; {MISSING_HINT}")
        });
    }
    load_embedded().map_err(|e| format!("cannot load OpenImageIO: {e}; {MISSING_HINT}"))
}

/// Loads [`EMBEDDED`] from an anonymous memory file (`/proc/self/fd/N`).
#[cfg(target_os = "linux")]
fn load_embedded() -> Result<raw::Shim, String> {
    use std::io::Write;
    use std::os::fd::FromRawFd;
    // Safety: a static NUL-terminated name and a valid flag; returns a new fd or -1.
    let fd = unsafe { libc::memfd_create(c"cosmetic_oiio_shim".as_ptr(), libc::MFD_CLOEXEC) };
    if fd < 0 {
        return Err(format!("memfd_create: {}", std::io::Error::last_os_error()));
    }
    // Safety: `fd` was just created and is owned by nothing else; the File closes it.
    let mut file = unsafe { std::fs::File::from_raw_fd(fd) };
    file.write_all(EMBEDDED).map_err(|e| format!("writing the shim to memory: {e}"))?;
    let path = format!("/proc/self/fd/{fd}");
    // Safety: as in `load`; the bytes are this crate's own shim. dlopen maps the file,
    // so closing `file` afterwards (end of scope) keeps the library loaded.
    unsafe { raw::Shim::new(&path) }.map_err(|e| e.to_string())
}

/// Loads [`EMBEDDED`] from a temporary file, removed once loaded (other Unix systems;
/// only Linux builds are tested).
#[cfg(not(target_os = "linux"))]
fn load_embedded() -> Result<raw::Shim, String> {
    let path = std::env::temp_dir().join(format!("cosmetic-oiio-shim-{}.so", std::process::id()));
    std::fs::write(&path, EMBEDDED).map_err(|e| format!("{}: {e}", path.display()))?;
    // Safety: as in `load`; the bytes are this crate's own shim.
    let shim = unsafe { raw::Shim::new(&path) }.map_err(|e| e.to_string());
    let _ = std::fs::remove_file(&path);
    shim
}

/// A shim failure: status code and OIIO's message.
#[derive(Debug)]
pub(crate) struct Failure {
    pub code: c_int,
    pub message: String,
}

/// Reads and clears the shim's thread-local error message (git2's `try_call!`).
fn last_error() -> String {
    let lib = match shim() {
        Ok(lib) => lib,
        Err(f) => return f.message,
    };
    // Safety: `cosmetic_oiio_last_error` returns NULL or a NUL-terminated string owned by
    // this thread's error slot, valid until the next shim call on this thread; it is
    // copied before `cosmetic_oiio_clear_error` (no arguments) empties the slot.
    unsafe {
        let p = lib.cosmetic_oiio_last_error();
        let msg = if p.is_null() {
            "(OpenImageIO gave no message)".to_owned()
        } else {
            CStr::from_ptr(p).to_string_lossy().into_owned()
        };
        lib.cosmetic_oiio_clear_error();
        msg
    }
}

/// Turns a shim status into a `Result`; must run right after the call, on its thread.
pub(crate) fn check(code: c_int) -> Result<(), Failure> {
    if code == raw::COSMETIC_OIIO_OK {
        Ok(())
    } else {
        Err(Failure { code, message: last_error() })
    }
}

pub(crate) fn cstring(s: &str) -> Result<CString, Failure> {
    CString::new(s).map_err(|_| Failure {
        code: raw::COSMETIC_OIIO_ERR_INVALID_ARGUMENT,
        message: format!("string with a NUL byte: {s:?}"),
    })
}

fn invalid(message: impl Into<String>) -> Failure {
    Failure { code: raw::COSMETIC_OIIO_ERR_INVALID_ARGUMENT, message: message.into() }
}

/// Copies a C string. Safety: `p` is NULL or a NUL-terminated string alive for the call.
pub(crate) unsafe fn owned(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // Safety: non-null and NUL-terminated per this function's contract.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// OIIO's header version string and library version number.
pub(crate) fn version() -> (String, i32) {
    let Ok(lib) = shim() else { return (String::new(), 0) };
    let (mut s, mut n) = (ptr::null(), 0);
    // Safety: both out-pointers are valid; `s` receives a static string.
    if check(unsafe { lib.cosmetic_oiio_version(&mut s, &mut n) }).is_err() {
        return (String::new(), 0);
    }
    // Safety: static NUL-terminated storage.
    (unsafe { owned(s) }, n)
}

/// Base type and scalar count of an OIIO type name.
pub(crate) fn type_info(type_name: &str) -> Result<(c_int, usize), Failure> {
    let c = cstring(type_name)?;
    let (mut base, mut count) = (0, 0);
    // Safety: `c` is valid for the call; out-pointers valid.
    check(unsafe { shim()?.cosmetic_oiio_type_info(c.as_ptr(), &mut base, &mut count) })?;
    Ok((base, usize::try_from(count).unwrap_or(0)))
}

/// An open image file (`std::unique_ptr<OIIO::ImageInput>` inside the shim).
pub(crate) struct Input(NonNull<raw::cosmetic_oiio_input>);

// Safety (Send): an ImageInput has no thread affinity. OIIO 2.4 keeps error messages
// per thread, but the shim reads them within the same call that failed, so moving the
// handle between calls loses nothing. Not Sync: reading seeks, which changes the
// object's state (all such methods take `&mut self`).
unsafe impl Send for Input {}

impl Drop for Input {
    fn drop(&mut self) {
        // A handle exists only once the shim is loaded, so `shim()` is `Ok` here.
        if let Ok(lib) = shim() {
            // Safety: from a successful `cosmetic_oiio_input_open`, freed once here.
            unsafe { lib.cosmetic_oiio_input_free(self.0.as_ptr()) };
        }
    }
}

impl Input {
    pub fn open(path: &str) -> Result<Input, Failure> {
        let c = cstring(path)?;
        let mut p = ptr::null_mut();
        // Safety: `c` valid for the call; `p` a valid out-pointer.
        check(unsafe { shim()?.cosmetic_oiio_input_open(c.as_ptr(), &mut p) })?;
        NonNull::new(p).map(Input).ok_or_else(|| invalid("the shim returned no input"))
    }

    pub fn format_name(&self) -> Result<String, Failure> {
        let mut p = ptr::null();
        // Safety: live handle; valid out-pointer.
        check(unsafe { shim()?.cosmetic_oiio_input_format_name(self.0.as_ptr(), &mut p) })?;
        // Safety: points to the plugin's static format name.
        Ok(unsafe { owned(p) })
    }

    /// The spec of `subimage`, or `None` past the last one.
    pub fn subimage_spec(&mut self, subimage: usize) -> Result<Option<Spec>, Failure> {
        let index = c_int::try_from(subimage).map_err(|_| invalid("subimage index too large"))?;
        let mut p = ptr::null_mut();
        // Safety: live handle, exclusively borrowed; valid out-pointer.
        check(unsafe { shim()?.cosmetic_oiio_input_subimage_spec(self.0.as_ptr(), index, &mut p) })?;
        Ok(NonNull::new(p).map(Spec))
    }

    /// Reads all channels of `subimage` into `data` (sized by the caller from its spec).
    pub fn read(&mut self, subimage: usize, data: &mut [f32]) -> Result<(), Failure> {
        let index = c_int::try_from(subimage).map_err(|_| invalid("subimage index too large"))?;
        // Safety: live handle, exclusively borrowed; `data` is `data.len()` writable f32s
        // and the shim checks that length against the subimage before writing.
        check(unsafe {
            shim()?.cosmetic_oiio_input_read(self.0.as_ptr(), index, data.as_mut_ptr(), data.len())
        })
    }
}

/// A raw attribute, copied out of a spec.
pub(crate) struct RawAttr {
    pub name: String,
    pub type_name: String,
    pub base: c_int,
    pub ints: Vec<i64>,
    pub floats: Vec<f64>,
    pub strings: Vec<String>,
}

/// An image description (`OIIO::ImageSpec` inside the shim).
pub(crate) struct Spec(NonNull<raw::cosmetic_oiio_spec>);

// Safety (Send + Sync): an ImageSpec is a plain value (vectors, strings, a parameter
// list) with no thread affinity and no interior mutability in the const accessors used
// through `&self` here; every mutation goes through `&mut self`.
unsafe impl Send for Spec {}
unsafe impl Sync for Spec {}

impl Drop for Spec {
    fn drop(&mut self) {
        // A handle exists only once the shim is loaded, so `shim()` is `Ok` here.
        if let Ok(lib) = shim() {
            // Safety: from a successful shim constructor, freed once here.
            unsafe { lib.cosmetic_oiio_spec_free(self.0.as_ptr()) };
        }
    }
}

impl Spec {
    pub fn new(width: u32, height: u32, channels: usize) -> Result<Spec, Failure> {
        let w = c_int::try_from(width).map_err(|_| invalid("width too large"))?;
        let h = c_int::try_from(height).map_err(|_| invalid("height too large"))?;
        let n = c_int::try_from(channels).map_err(|_| invalid("too many channels"))?;
        let mut p = ptr::null_mut();
        // Safety: plain integers in, valid out-pointer.
        check(unsafe { shim()?.cosmetic_oiio_spec_new(w, h, n, &mut p) })?;
        NonNull::new(p).map(Spec).ok_or_else(|| invalid("the shim returned no spec"))
    }

    pub(crate) fn as_ptr(&self) -> *const raw::cosmetic_oiio_spec {
        self.0.as_ptr()
    }

    pub fn dims(&self) -> Result<raw::cosmetic_oiio_dims, Failure> {
        let mut d = raw::cosmetic_oiio_dims {
            x: 0,
            y: 0,
            width: 0,
            height: 0,
            full_x: 0,
            full_y: 0,
            full_width: 0,
            full_height: 0,
            depth: 0,
            nchannels: 0,
            format: 0,
            deep: 0,
            tile_width: 0,
            tile_height: 0,
            alpha_channel: -1,
        };
        // Safety: live spec; `d` a valid out-struct of the header's layout (bindgen's
        // layout tests check it).
        check(unsafe { shim()?.cosmetic_oiio_spec_dims(self.0.as_ptr(), &mut d) })?;
        Ok(d)
    }

    pub fn set_windows(&mut self, x: i32, y: i32, fx: i32, fy: i32, fw: i32, fh: i32) -> Result<(), Failure> {
        // Safety: live spec, exclusively borrowed; plain integers.
        check(unsafe { shim()?.cosmetic_oiio_spec_set_windows(self.0.as_ptr(), x, y, fx, fy, fw, fh) })
    }

    pub fn set_format(&mut self, base: c_int) -> Result<(), Failure> {
        // Safety: live spec, exclusively borrowed.
        check(unsafe { shim()?.cosmetic_oiio_spec_set_format(self.0.as_ptr(), base) })
    }

    pub fn channel_names(&self, n: usize) -> Result<Vec<String>, Failure> {
        (0..n)
            .map(|i| {
                let mut p = ptr::null();
                let i = c_int::try_from(i).map_err(|_| invalid("channel index"))?;
                // Safety: live spec; index checked by the shim; valid out-pointer.
                check(unsafe { shim()?.cosmetic_oiio_spec_channel_name(self.0.as_ptr(), i, &mut p) })?;
                // Safety: points into the spec's channel names, alive during the copy.
                Ok(unsafe { owned(p) })
            })
            .collect()
    }

    pub fn set_channel_name(&mut self, index: usize, name: &str) -> Result<(), Failure> {
        let c = cstring(name)?;
        let i = c_int::try_from(index).map_err(|_| invalid("channel index"))?;
        // Safety: live spec, exclusively borrowed; `c` valid for the call.
        check(unsafe { shim()?.cosmetic_oiio_spec_set_channel_name(self.0.as_ptr(), i, c.as_ptr()) })
    }

    pub fn attrs(&self) -> Result<Vec<RawAttr>, Failure> {
        let mut n = 0;
        // Safety: live spec; valid out-pointer.
        check(unsafe { shim()?.cosmetic_oiio_spec_num_attrs(self.0.as_ptr(), &mut n) })?;
        let mut out = Vec::with_capacity(usize::try_from(n).unwrap_or(0));
        for i in 0..n {
            let mut a = raw::cosmetic_oiio_attr {
                name: ptr::null(),
                type_name: ptr::null(),
                basetype: 0,
                count: 0,
                data: ptr::null(),
            };
            // Safety: live spec; `i` in range; `a` a valid out-struct.
            check(unsafe { shim()?.cosmetic_oiio_spec_attr(self.0.as_ptr(), i, &mut a) })?;
            let count = usize::try_from(a.count).unwrap_or(0);
            let mut attr = RawAttr {
                // Safety: interned OIIO strings (ustring), alive forever.
                name: unsafe { owned(a.name) },
                type_name: unsafe { owned(a.type_name) },
                base: a.basetype,
                ints: Vec::new(),
                floats: Vec::new(),
                strings: Vec::new(),
            };
            if !a.data.is_null() && count > 0 {
                // Safety: the shim says `a.data` holds `count` scalars of `a.basetype`,
                // owned by the spec, which `&self` keeps alive and unchanged here.
                unsafe { copy_values(&mut attr, a.data, count) };
            }
            out.push(attr);
        }
        Ok(out)
    }

    /// Sets an attribute from typed values; checks the count against the type first, so
    /// OIIO never reads past the buffer.
    pub fn set_attr_ints(
        &mut self,
        name: &str,
        type_name: &str,
        v: &[i32],
        unsigned: bool,
    ) -> Result<(), Failure> {
        let want = if unsigned { raw::COSMETIC_OIIO_BASE_UINT32 } else { raw::COSMETIC_OIIO_BASE_INT32 };
        self.set_attr_raw(name, type_name, want, v.len(), v.as_ptr().cast())
    }

    pub fn set_attr_floats(&mut self, name: &str, type_name: &str, v: &[f32]) -> Result<(), Failure> {
        self.set_attr_raw(name, type_name, raw::COSMETIC_OIIO_BASE_FLOAT, v.len(), v.as_ptr().cast())
    }

    pub fn set_attr_doubles(&mut self, name: &str, type_name: &str, v: &[f64]) -> Result<(), Failure> {
        self.set_attr_raw(name, type_name, raw::COSMETIC_OIIO_BASE_DOUBLE, v.len(), v.as_ptr().cast())
    }

    pub fn set_attr_strings(&mut self, name: &str, type_name: &str, v: &[String]) -> Result<(), Failure> {
        let owned: Vec<CString> = v.iter().map(|s| cstring(s)).collect::<Result<_, _>>()?;
        let ptrs: Vec<*const c_char> = owned.iter().map(|c| c.as_ptr()).collect();
        // `owned` outlives the call, so every pointer in `ptrs` stays valid.
        self.set_attr_raw(name, type_name, raw::COSMETIC_OIIO_BASE_STRING, ptrs.len(), ptrs.as_ptr().cast())
    }

    fn set_attr_raw(
        &mut self,
        name: &str,
        type_name: &str,
        base: c_int,
        len: usize,
        data: *const c_void,
    ) -> Result<(), Failure> {
        let (tb, tc) = type_info(type_name)?;
        if tb != base || tc != len || len == 0 {
            return Err(invalid(format!(
                "attribute '{name}': type '{type_name}' wants {tc} values of base type {tb}, got {len} of {base}"
            )));
        }
        let (cn, ct) = (cstring(name)?, cstring(type_name)?);
        // Safety: live spec, exclusively borrowed; `data` points to `len` scalars of the
        // base type that `type_name` was just checked to need; C strings valid.
        check(unsafe { shim()?.cosmetic_oiio_spec_set_attr(self.0.as_ptr(), cn.as_ptr(), ct.as_ptr(), data) })
    }

    pub fn erase_attr(&mut self, name: &str) -> Result<(), Failure> {
        let c = cstring(name)?;
        // Safety: live spec, exclusively borrowed; `c` valid for the call.
        check(unsafe { shim()?.cosmetic_oiio_spec_erase_attr(self.0.as_ptr(), c.as_ptr()) })
    }
}

/// Copies `count` scalars of `attr.base` from `data`.
///
/// Safety: `data` points to `count` readable, aligned scalars of that base type (for
/// STRING, `count` pointers that are NULL or NUL-terminated strings).
unsafe fn copy_values(attr: &mut RawAttr, data: *const c_void, count: usize) {
    macro_rules! ints {
        ($t:ty) => {{
            // Safety: per this function's contract.
            let s = unsafe { std::slice::from_raw_parts(data.cast::<$t>(), count) };
            attr.ints = s.iter().map(|&v| v as i64).collect();
        }};
    }
    match attr.base {
        raw::COSMETIC_OIIO_BASE_UINT8 => ints!(u8),
        raw::COSMETIC_OIIO_BASE_INT8 => ints!(i8),
        raw::COSMETIC_OIIO_BASE_UINT16 => ints!(u16),
        raw::COSMETIC_OIIO_BASE_INT16 => ints!(i16),
        raw::COSMETIC_OIIO_BASE_UINT32 => ints!(u32),
        raw::COSMETIC_OIIO_BASE_INT32 => ints!(i32),
        raw::COSMETIC_OIIO_BASE_UINT64 => ints!(u64),
        raw::COSMETIC_OIIO_BASE_INT64 => ints!(i64),
        raw::COSMETIC_OIIO_BASE_FLOAT => {
            // Safety: per this function's contract.
            let s = unsafe { std::slice::from_raw_parts(data.cast::<f32>(), count) };
            attr.floats = s.iter().map(|&v| f64::from(v)).collect();
        }
        raw::COSMETIC_OIIO_BASE_DOUBLE => {
            // Safety: per this function's contract.
            attr.floats = unsafe { std::slice::from_raw_parts(data.cast::<f64>(), count) }.to_vec();
        }
        raw::COSMETIC_OIIO_BASE_STRING => {
            // Safety: per this function's contract (ustrings are one `const char *`).
            let s = unsafe { std::slice::from_raw_parts(data.cast::<*const c_char>(), count) };
            // Safety: each is NULL (empty ustring) or an interned NUL-terminated string.
            attr.strings = s.iter().map(|&p| unsafe { owned(p) }).collect();
        }
        _ => {} // half, pointers, unknown: kept as name + type only
    }
}

/// Writes subimages; `specs[i]` describes `data[i]`.
pub(crate) fn write(
    path: &str,
    format: Option<&str>,
    specs: &[&Spec],
    data: &[&[f32]],
) -> Result<(), Failure> {
    if specs.len() != data.len() || specs.is_empty() {
        return Err(invalid("one pixel buffer per subimage"));
    }
    for (s, d) in specs.iter().zip(data) {
        let dims = s.dims()?;
        let want = dims.width as usize * dims.height as usize * dims.nchannels as usize;
        if d.len() != want {
            return Err(invalid(format!("pixel buffer holds {} floats, the spec needs {want}", d.len())));
        }
    }
    let n = c_int::try_from(specs.len()).map_err(|_| invalid("too many subimages"))?;
    let cpath = cstring(path)?;
    let cformat = format.map(cstring).transpose()?;
    let spec_ptrs: Vec<*const raw::cosmetic_oiio_spec> = specs.iter().map(|s| s.as_ptr()).collect();
    let data_ptrs: Vec<*const f32> = data.iter().map(|d| d.as_ptr()).collect();
    // Safety: all pointers are valid for the call: C strings owned above, `n` live specs
    // borrowed from `specs`, `n` buffers each checked to hold width*height*channels f32s.
    check(unsafe {
        shim()?.cosmetic_oiio_write(
            cpath.as_ptr(),
            cformat.as_ref().map_or(ptr::null(), |c| c.as_ptr()),
            spec_ptrs.as_ptr(),
            data_ptrs.as_ptr(),
            n,
        )
    })
}
