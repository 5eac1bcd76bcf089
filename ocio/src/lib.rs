//! `cosmetic-ocio`: OpenColorIO 2.x for `cosmetic`, through a small C++ shim.
//!
//! Three layers, as in `libgit2-sys` → `git2`:
//!
//! 1. `shim/cosmetic_ocio.{h,cpp}`: an `extern "C"` shim over the OCIO C++ API. Every
//!    function catches every exception (OCIO throws from almost any `Config` call, and
//!    an exception crossing into Rust is undefined behaviour), returns a status code,
//!    and keeps the message in a thread-local that `last_error()` reads and clears.
//! 2. `raw` (private): bindgen output for that header only, committed as `src/sys.rs`
//!    (README.md "Bindings" explains why it is committed rather than generated).
//! 3. This module: safe types. [`Config`] (a loaded config, `Send + Sync`),
//!    [`Processor`] (a colour-space pair), [`CpuProcessor`] (an optimised F32 CPU
//!    processor whose [`apply_rgb`](CpuProcessor::apply_rgb) may run on many threads
//!    at once).
//!
//! ```no_run
//! use cosmetic_ocio::{Config, Optimization};
//! let config = Config::cosmetic()?; // the project's own configs/cosmetic.ocio
//! let cpu = config.processor("srgb", "scene_linear")?.cpu(Optimization::Lossless)?;
//! let mut pixels = vec![[0.5f32, 0.25, 1.0]; 1024];
//! cpu.apply_rgb(&mut pixels)?;
//! # Ok::<(), cosmetic_ocio::Error>(())
//! ```
//!
//! This crate does not depend on the core crate `cosmetic`; the core depends on it
//! (feature `ocio`). See `STUDIO_INTEGRATION.md` at the workspace root.

use std::ffi::{c_char, c_int, CStr, CString};
use std::path::{Path, PathBuf};
use std::ptr::{self, NonNull};
use std::sync::{Mutex, MutexGuard};

#[allow(dead_code, non_camel_case_types, non_upper_case_globals, clippy::all)]
mod raw {
    #[cfg(not(feature = "regen-bindings"))]
    include!("sys.rs");
    #[cfg(feature = "regen-bindings")]
    include!(concat!(env!("OUT_DIR"), "/sys.rs"));
}

/// The text of the project's OCIO config, `configs/cosmetic.ocio`, which describes
/// exactly the built-in colour spaces of `cosmetic::colour`.
pub const COSMETIC_CONFIG: &str = include_str!("../configs/cosmetic.ocio");

/// Errors of this crate. Each carries OCIO's own message.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A config could not be loaded or did not validate.
    #[error("OpenColorIO config {origin}: {message}")]
    Config { origin: String, message: String },
    /// A file named by the config (or the config itself) does not exist.
    #[error("OpenColorIO: missing file: {0}")]
    MissingFile(String),
    /// The config has no colour space, alias or role of that name.
    #[error("unknown colour space: {0}")]
    UnknownColourSpace(String),
    /// `$OCIO` is not set (or empty), so [`Config::from_env`] has nothing to load.
    #[error("the OCIO environment variable is not set: point it at a config.ocio or pass --ocio CONFIG")]
    EnvNotSet,
    /// Any other OCIO exception.
    #[error("OpenColorIO: {0}")]
    Ocio(String),
    /// A bad argument caught before or by the shim (an interior NUL, a buffer size).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// A C++ exception that is not an OCIO exception (e.g. `std::bad_alloc`).
    #[error("C++ exception in the OpenColorIO shim: {0}")]
    Cpp(String),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Reads and clears the shim's thread-local error message (git2's `try_call!`).
fn last_error() -> String {
    // Safety: `cosmetic_ocio_last_error` returns NULL or a NUL-terminated string owned
    // by this thread's error slot, valid until the next shim call on this thread; we
    // copy it before calling `cosmetic_ocio_clear_error`, which takes no arguments.
    unsafe {
        let p = raw::cosmetic_ocio_last_error();
        let msg = if p.is_null() {
            "(OpenColorIO gave no message)".to_owned()
        } else {
            CStr::from_ptr(p).to_string_lossy().into_owned()
        };
        raw::cosmetic_ocio_clear_error();
        msg
    }
}

/// Turns a shim status into a `Result`, reading the message on failure. Must be called
/// right after the shim call, on the same thread.
fn check(status: c_int) -> Result<()> {
    if status == raw::COSMETIC_OCIO_OK {
        return Ok(());
    }
    let message = last_error();
    Err(match status {
        raw::COSMETIC_OCIO_ERR_MISSING_FILE => Error::MissingFile(message),
        raw::COSMETIC_OCIO_ERR_NOT_FOUND => Error::UnknownColourSpace(message),
        raw::COSMETIC_OCIO_ERR_INVALID_ARGUMENT => Error::InvalidArgument(message),
        raw::COSMETIC_OCIO_ERR_OCIO => Error::Ocio(message),
        _ => Error::Cpp(message),
    })
}

fn cstring(s: &str) -> Result<CString> {
    CString::new(s).map_err(|_| Error::InvalidArgument(format!("string with a NUL byte: {s:?}")))
}

/// Copies a C string owned by a shim object. Safety: `p` is NULL or points to a
/// NUL-terminated string that lives at least until this returns.
unsafe fn owned(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // Safety: non-null and NUL-terminated per this function's contract.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// OCIO's version string, e.g. `"2.1.2"`.
pub fn version() -> String {
    let mut p: *const c_char = ptr::null();
    // Safety: `p` is a valid out-pointer; on success it points to OCIO's static
    // version string.
    match check(unsafe { raw::cosmetic_ocio_version(&mut p) }) {
        // Safety: static storage, NUL-terminated.
        Ok(()) => unsafe { owned(p) },
        Err(_) => String::new(),
    }
}

/// How hard OCIO may optimise a CPU processor (OCIO's `OptimizationFlags`).
///
/// `None` and `Lossless` reproduce the config's maths to float rounding. OCIO's own
/// default (`Default` = `OPTIMIZATION_VERY_GOOD`) also enables
/// `OPTIMIZATION_FAST_LOG_EXP_POW`, an approximate `pow` that is measurably less
/// exact (see README.md "Accuracy"), so this crate's `Default::default()` is
/// `Lossless`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Optimization {
    /// `OPTIMIZATION_NONE`: the ops as the config lists them.
    None,
    /// `OPTIMIZATION_LOSSLESS`: identities removed, matrices composed, nothing approximated.
    #[default]
    Lossless,
    /// `OPTIMIZATION_DEFAULT` (= `VERY_GOOD`): OCIO's default, with fast pow/log/exp.
    Default,
    /// `OPTIMIZATION_GOOD`.
    Good,
    /// `OPTIMIZATION_DRAFT`: everything, including lossy LUT baking.
    Draft,
}

impl Optimization {
    fn code(self) -> c_int {
        match self {
            Optimization::None => raw::COSMETIC_OCIO_OPT_NONE,
            Optimization::Lossless => raw::COSMETIC_OCIO_OPT_LOSSLESS,
            Optimization::Default => raw::COSMETIC_OCIO_OPT_DEFAULT,
            Optimization::Good => raw::COSMETIC_OCIO_OPT_GOOD,
            Optimization::Draft => raw::COSMETIC_OCIO_OPT_DRAFT,
        }
    }

    /// Parses `none`, `lossless`, `default`, `good`, `draft` (case-insensitive).
    pub fn from_name(name: &str) -> Result<Self> {
        Ok(match name.trim().to_ascii_lowercase().as_str() {
            "none" => Optimization::None,
            "lossless" => Optimization::Lossless,
            "default" | "very_good" | "verygood" => Optimization::Default,
            "good" => Optimization::Good,
            "draft" => Optimization::Draft,
            _ => {
                return Err(Error::InvalidArgument(format!(
                    "unknown optimisation level '{name}' (none, lossless, default, good, draft)"
                )))
            }
        })
    }
}

/// The owned C++ config handle (`OCIO::ConstConfigRcPtr` inside the shim).
struct RawConfig(NonNull<raw::cosmetic_ocio_config>);

impl Drop for RawConfig {
    fn drop(&mut self) {
        // Safety: the pointer came from a `cosmetic_ocio_config_from_*` success and is
        // freed exactly once, here. The free function cannot fail.
        unsafe { raw::cosmetic_ocio_config_free(self.0.as_ptr()) };
    }
}

// Safety (Send): the handle owns a `std::shared_ptr<const OCIO::Config>`, which has no
// thread affinity (no thread-local state, freed from any thread). Not `Sync` on its
// own: some const `Config` methods fill `mutable` caches without a lock (e.g. the
// validation text, the active displays string), so [`Config`] serialises every call
// through a `Mutex<RawConfig>`.
unsafe impl Send for RawConfig {}

/// A loaded OCIO config.
///
/// `Send + Sync` because every call into the C++ object holds the inner mutex (config
/// calls are rare: lookups and making processors; pixels go through [`CpuProcessor`],
/// which needs no lock).
pub struct Config {
    raw: Mutex<RawConfig>,
    origin: String,
}

impl std::fmt::Debug for Config {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Config").field("origin", &self.origin).finish_non_exhaustive()
    }
}

/// A colour space found by name, alias or role.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColourSpaceInfo {
    /// The colour space's own name in the config.
    pub name: String,
    /// `isdata: true`: values are not colour and never converted.
    pub is_data: bool,
}

impl Config {
    fn wrap(status: c_int, p: *mut raw::cosmetic_ocio_config, origin: String) -> Result<Config> {
        check(status).map_err(|e| match e {
            Error::Ocio(message) | Error::Cpp(message) => Error::Config { origin: origin.clone(), message },
            other => other,
        })?;
        let p = NonNull::new(p).ok_or_else(|| Error::Config {
            origin: origin.clone(),
            message: "the shim returned no config".into(),
        })?;
        Ok(Config { raw: Mutex::new(RawConfig(p)), origin })
    }

    /// Loads a config file (`config.ocio`). Relative LUT paths resolve against its folder.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Config> {
        let path = path.as_ref();
        let c = cstring(&path.to_string_lossy())?;
        let mut p = ptr::null_mut();
        // Safety: `c` is a valid C string for the call; `p` a valid out-pointer.
        let status = unsafe { raw::cosmetic_ocio_config_from_file(c.as_ptr(), &mut p) };
        Config::wrap(status, p, path.display().to_string())
    }

    /// Loads a config from YAML text. Relative file paths in it resolve against the
    /// current directory.
    pub fn from_yaml(yaml: &str) -> Result<Config> {
        let c = cstring(yaml)?;
        let mut p = ptr::null_mut();
        // Safety: `c` is a valid C string for the call; `p` a valid out-pointer.
        let status = unsafe { raw::cosmetic_ocio_config_from_string(c.as_ptr(), &mut p) };
        Config::wrap(status, p, "(YAML text)".into())
    }

    /// Loads the config named by `$OCIO` (OCIO's `Config::CreateFromEnv`).
    ///
    /// Unlike OCIO, which falls back to its "raw" config when `$OCIO` is unset, this
    /// returns [`Error::EnvNotSet`]: silently converting nothing is worse than an error.
    pub fn from_env() -> Result<Config> {
        let value = std::env::var_os("OCIO").filter(|v| !v.is_empty()).ok_or(Error::EnvNotSet)?;
        let mut p = ptr::null_mut();
        // Safety: `p` is a valid out-pointer.
        let status = unsafe { raw::cosmetic_ocio_config_from_env(&mut p) };
        Config::wrap(status, p, format!("$OCIO={}", PathBuf::from(value).display()))
    }

    /// The project's own config ([`COSMETIC_CONFIG`], `configs/cosmetic.ocio`),
    /// embedded in the binary.
    pub fn cosmetic() -> Result<Config> {
        let mut c = Config::from_yaml(COSMETIC_CONFIG)?;
        c.origin = "cosmetic.ocio (built in)".into();
        Ok(c)
    }

    /// Where the config came from (a path, `$OCIO=...`, or a description).
    pub fn origin(&self) -> &str {
        &self.origin
    }

    fn lock(&self) -> MutexGuard<'_, RawConfig> {
        // A panic while holding the lock cannot leave the C++ object half-changed (it
        // is const), so a poisoned lock is still usable.
        self.raw.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Runs OCIO's `Config::validate()`.
    pub fn validate(&self) -> Result<()> {
        let g = self.lock();
        // Safety: `g.0` is a live config, kept alive and exclusive by the guard.
        check(unsafe { raw::cosmetic_ocio_config_validate(g.0.as_ptr()) })
            .map_err(|e| Error::Config { origin: self.origin.clone(), message: e.to_string() })
    }

    /// The config's `name:` (may be empty).
    pub fn name(&self) -> Result<String> {
        let g = self.lock();
        let mut p = ptr::null();
        // Safety: live config under the guard; `p` a valid out-pointer.
        check(unsafe { raw::cosmetic_ocio_config_name(g.0.as_ptr(), &mut p) })?;
        // Safety: `p` points into the config, alive while `g` is held.
        Ok(unsafe { owned(p) })
    }

    /// Names of the active colour spaces, in config order.
    pub fn colour_spaces(&self) -> Result<Vec<String>> {
        let g = self.lock();
        let mut n: c_int = 0;
        // Safety: live config under the guard; `n` a valid out-pointer.
        check(unsafe { raw::cosmetic_ocio_config_num_colorspaces(g.0.as_ptr(), &mut n) })?;
        (0..n)
            .map(|i| {
                let mut p = ptr::null();
                // Safety: live config; `i` in range; `p` a valid out-pointer.
                check(unsafe { raw::cosmetic_ocio_config_colorspace_name(g.0.as_ptr(), i, &mut p) })?;
                // Safety: `p` points into the config, alive while `g` is held.
                Ok(unsafe { owned(p) })
            })
            .collect()
    }

    /// `(role, colour space)` pairs, e.g. `("scene_linear", "lin_rec709")`.
    pub fn roles(&self) -> Result<Vec<(String, String)>> {
        let g = self.lock();
        let mut n: c_int = 0;
        // Safety: live config under the guard; `n` a valid out-pointer.
        check(unsafe { raw::cosmetic_ocio_config_num_roles(g.0.as_ptr(), &mut n) })?;
        (0..n)
            .map(|i| {
                let (mut role, mut space) = (ptr::null(), ptr::null());
                // Safety: live config; `i` in range; both out-pointers valid.
                check(unsafe { raw::cosmetic_ocio_config_role(g.0.as_ptr(), i, &mut role, &mut space) })?;
                // Safety: both point into the config, alive while `g` is held.
                Ok(unsafe { (owned(role), owned(space)) })
            })
            .collect()
    }

    /// Looks up a colour space by name, alias or role (`scene_linear`, `data`, ...).
    pub fn resolve(&self, name: &str) -> Result<ColourSpaceInfo> {
        let c = cstring(name)?;
        let g = self.lock();
        let (mut p, mut is_data) = (ptr::null(), 0);
        // Safety: live config under the guard; `c` valid for the call; out-pointers valid.
        check(unsafe { raw::cosmetic_ocio_config_resolve(g.0.as_ptr(), c.as_ptr(), &mut p, &mut is_data) })?;
        // Safety: `p` is the name of a ColorSpace owned by the config, alive under `g`.
        Ok(ColourSpaceInfo { name: unsafe { owned(p) }, is_data: is_data != 0 })
    }

    /// The processor from `src` to `dst` (names, aliases or roles).
    pub fn processor(&self, src: &str, dst: &str) -> Result<Processor> {
        let (cs, cd) = (cstring(src)?, cstring(dst)?);
        let g = self.lock();
        let mut p = ptr::null_mut();
        // Safety: live config under the guard; C strings valid for the call; `p` valid.
        check(unsafe {
            raw::cosmetic_ocio_processor_create(g.0.as_ptr(), cs.as_ptr(), cd.as_ptr(), &mut p)
        })?;
        let p = NonNull::new(p).ok_or_else(|| Error::Ocio("the shim returned no processor".into()))?;
        Ok(Processor { raw: p, src: src.to_owned(), dst: dst.to_owned() })
    }

    /// Shorthand for `processor(src, dst)?.cpu(level)`.
    pub fn cpu_processor(&self, src: &str, dst: &str, level: Optimization) -> Result<CpuProcessor> {
        self.processor(src, dst)?.cpu(level)
    }
}

/// A conversion between two colour spaces of a config (`OCIO::ConstProcessorRcPtr`);
/// make a [`CpuProcessor`] from it to process pixels. It keeps what it needs of the
/// config alive by itself, so the [`Config`] may be dropped first.
pub struct Processor {
    raw: NonNull<raw::cosmetic_ocio_processor>,
    src: String,
    dst: String,
}

// Safety (Send + Sync): an `OCIO::Processor` is immutable once built (`Const...RcPtr`)
// and OCIO documents `getOptimizedCPUProcessor` as callable from several threads (it
// guards its CPU-processor cache with a mutex). The shim exposes only const calls.
unsafe impl Send for Processor {}
unsafe impl Sync for Processor {}

impl Drop for Processor {
    fn drop(&mut self) {
        // Safety: from a successful `cosmetic_ocio_processor_create`, freed once here.
        unsafe { raw::cosmetic_ocio_processor_free(self.raw.as_ptr()) };
    }
}

impl std::fmt::Debug for Processor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Processor").field("src", &self.src).field("dst", &self.dst).finish()
    }
}

impl Processor {
    /// Source colour space as asked for.
    pub fn src(&self) -> &str {
        &self.src
    }

    /// Destination colour space as asked for.
    pub fn dst(&self) -> &str {
        &self.dst
    }

    /// An F32 → F32 CPU processor at the given optimisation level.
    pub fn cpu(&self, level: Optimization) -> Result<CpuProcessor> {
        let mut p = ptr::null_mut();
        // Safety: `self.raw` is live; `p` a valid out-pointer.
        check(unsafe { raw::cosmetic_ocio_processor_cpu(self.raw.as_ptr(), level.code(), &mut p) })?;
        let p = NonNull::new(p).ok_or_else(|| Error::Ocio("the shim returned no CPU processor".into()))?;
        Ok(CpuProcessor { raw: p, level })
    }
}

/// An optimised F32 CPU processor (`OCIO::ConstCPUProcessorRcPtr`).
///
/// **Thread safety**: OCIO's `CPUProcessor::apply` is a const method that keeps no
/// per-call state; the only mutable part of a CPU processor is its dynamic properties,
/// which this API never exposes. So one `CpuProcessor` can be shared by reference
/// across threads and applied to disjoint chunks at the same time:
///
/// ```no_run
/// # use cosmetic_ocio::{Config, Optimization};
/// use rayon::prelude::*;
/// let cpu = Config::cosmetic()?.cpu_processor("srgb", "lin_rec709", Optimization::Lossless)?;
/// let mut pixels = vec![[0.5f32; 3]; 1 << 20];
/// pixels.par_chunks_mut(16 * 1024).try_for_each(|chunk| cpu.apply_rgb(chunk))?;
/// # Ok::<(), cosmetic_ocio::Error>(())
/// ```
pub struct CpuProcessor {
    raw: NonNull<raw::cosmetic_ocio_cpu_processor>,
    level: Optimization,
}

// Safety (Send + Sync): see the type's documentation. The C++ object is immutable after
// creation (a `shared_ptr<const CPUProcessor>`), `apply` is const and re-entrant, and
// the handle has no thread affinity; the shim's error slot is thread-local, and every
// wrapper reads it on the thread that made the call.
unsafe impl Send for CpuProcessor {}
unsafe impl Sync for CpuProcessor {}

impl Drop for CpuProcessor {
    fn drop(&mut self) {
        // Safety: from a successful `cosmetic_ocio_processor_cpu`, freed once here.
        unsafe { raw::cosmetic_ocio_cpu_free(self.raw.as_ptr()) };
    }
}

impl std::fmt::Debug for CpuProcessor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CpuProcessor").field("level", &self.level).finish_non_exhaustive()
    }
}

impl CpuProcessor {
    /// The optimisation level it was made with.
    pub fn optimization(&self) -> Optimization {
        self.level
    }

    /// Whether it changes nothing (same space, or `isdata` on either side).
    pub fn is_noop(&self) -> Result<bool> {
        let mut v = 0;
        // Safety: `self.raw` is live; `v` a valid out-pointer.
        check(unsafe { raw::cosmetic_ocio_cpu_is_noop(self.raw.as_ptr(), &mut v) })?;
        Ok(v != 0)
    }

    /// OCIO's cache id of the optimised op list.
    pub fn cache_id(&self) -> Result<String> {
        let mut p = ptr::null();
        // Safety: `self.raw` is live; `p` a valid out-pointer.
        check(unsafe { raw::cosmetic_ocio_cpu_cache_id(self.raw.as_ptr(), &mut p) })?;
        // Safety: `p` points into the CPU processor, alive as long as `self`.
        Ok(unsafe { owned(p) })
    }

    /// Converts RGB pixels in place. Thread-safe (see the type's documentation).
    pub fn apply_rgb(&self, pixels: &mut [[f32; 3]]) -> Result<()> {
        // Safety: `[[f32; 3]]` is `pixels.len() * 3` contiguous f32s; the shim writes
        // exactly that many, and `&mut` guarantees no one else reads them meanwhile.
        check(unsafe {
            raw::cosmetic_ocio_cpu_apply_rgb(self.raw.as_ptr(), pixels.as_mut_ptr().cast(), pixels.len())
        })
    }

    /// Converts RGBA pixels in place (alpha passes through unless the config says
    /// otherwise). Thread-safe.
    pub fn apply_rgba(&self, pixels: &mut [[f32; 4]]) -> Result<()> {
        // Safety: as in `apply_rgb`, with 4 floats a pixel.
        check(unsafe {
            raw::cosmetic_ocio_cpu_apply_rgba(self.raw.as_ptr(), pixels.as_mut_ptr().cast(), pixels.len())
        })
    }

    /// Converts interleaved RGB floats (`len % 3 == 0`) in place.
    #[allow(clippy::manual_is_multiple_of)] // `is_multiple_of` is newer than rust-version 1.80
    pub fn apply_rgb_interleaved(&self, data: &mut [f32]) -> Result<()> {
        if data.len() % 3 != 0 {
            return Err(Error::InvalidArgument(format!(
                "{} floats is not a whole number of RGB pixels",
                data.len()
            )));
        }
        // Safety: `data.len() / 3` whole pixels of 3 contiguous f32s, exclusively borrowed.
        check(unsafe {
            raw::cosmetic_ocio_cpu_apply_rgb(self.raw.as_ptr(), data.as_mut_ptr(), data.len() / 3)
        })
    }

    /// Converts one pixel.
    pub fn apply_pixel(&self, p: [f32; 3]) -> Result<[f32; 3]> {
        let mut px = [p];
        self.apply_rgb(&mut px)?;
        Ok(px[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn types_are_thread_safe() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<Config>();
        assert_send_sync::<Processor>();
        assert_send_sync::<CpuProcessor>();
    }

    #[test]
    fn version_is_2x() {
        assert!(version().starts_with("2."), "{}", version());
    }

    #[test]
    fn error_slot_is_cleared_after_reading() {
        assert!(Config::from_yaml("not: [a config").is_err());
        // Safety: no arguments; returns NULL or the thread's message.
        assert!(unsafe { raw::cosmetic_ocio_last_error() }.is_null());
    }
}

/// With `--features regen-bindings`, the freshly generated bindings must equal the
/// committed `src/sys.rs`; `scripts/regen-bindings.sh ocio` updates it.
#[cfg(all(test, feature = "regen-bindings"))]
mod bindings_fresh {
    #[test]
    fn committed_bindings_match_the_header() {
        let generated = include_str!(concat!(env!("OUT_DIR"), "/sys.rs"));
        let committed = include_str!("sys.rs");
        assert!(
            generated == committed,
            "src/sys.rs is stale: run scripts/regen-bindings.sh ocio and commit it"
        );
    }
}
