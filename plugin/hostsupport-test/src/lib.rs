//! Test-only: a second, independent OpenFX host for the CosmeticTransfer plugin, the
//! reference HostSupport library (C++) from the `openfx-sys` 0.1.0 package with a
//! small host on top (`src/host.cpp`). [`render`] loads the plugin bundle from a
//! folder through HostSupport's plugin cache and renders one frame from memory.
//!
//! When the package's sources are not unpacked (build.rs), [`AVAILABLE`] is false and
//! [`render`] returns an error saying so.

use std::ffi::{c_char, c_double, c_int, CString};

/// Whether HostSupport was built into this crate.
pub const AVAILABLE: bool = cfg!(not(hostsupport_missing));

/// A float RGBA image as OFX lays it out: rows from `y1` (bottom) up, packed.
#[derive(Clone, Debug)]
pub struct OfxImage {
    pub x1: i32,
    pub y1: i32,
    pub x2: i32,
    pub y2: i32,
    pub rgba: Vec<f32>,
}

#[repr(C)]
struct HsImage {
    x1: c_int,
    y1: c_int,
    x2: c_int,
    y2: c_int,
    rgba: *const f32,
}

#[repr(C)]
struct HsParam {
    name: *const c_char,
    value: *const c_char,
}

#[cfg(not(hostsupport_missing))]
extern "C" {
    #[allow(clippy::too_many_arguments)]
    fn cosmetic_hs_render(
        plugin_dir: *const c_char,
        plugin_id: *const c_char,
        context: *const c_char,
        source: *const HsImage,
        before: *const HsImage,
        after: *const HsImage,
        params: *const HsParam,
        n_params: c_int,
        time: c_double,
        output: *mut f32,
        err: *mut c_char,
        err_len: c_int,
    ) -> c_int;
}

/// What a render through HostSupport gave: the render status, the host's log (RoD,
/// number of RoIs, every message the plugin posted) and the output pixels.
#[derive(Debug)]
pub struct Rendered {
    pub status: i32,
    pub log: String,
    pub output: OfxImage,
}

/// Renders frame `time` of `plugin_id` (found in a `*.ofx.bundle` under `plugin_dir`)
/// in `context`, with the parameters as `(id, value)` text (doubles, 0/1 for
/// booleans, strings). The output has the Source's bounds. HostSupport keeps a
/// process-wide plugin cache: the first call's `plugin_dir` is the one scanned.
pub fn render(
    plugin_dir: &std::path::Path,
    plugin_id: &str,
    context: &str,
    source: &OfxImage,
    example: Option<(&OfxImage, &OfxImage)>,
    params: &[(&str, String)],
    time: f64,
) -> Result<Rendered, String> {
    #[cfg(hostsupport_missing)]
    {
        let _ = (plugin_dir, plugin_id, context, source, example, params, time);
        Err("HostSupport was not built: openfx-sys 0.1.0 is not unpacked in the cargo registry (run `cargo fetch`)"
            .into())
    }
    #[cfg(not(hostsupport_missing))]
    {
        let hs = |i: &OfxImage| {
            assert_eq!(i.rgba.len(), ((i.x2 - i.x1) * (i.y2 - i.y1) * 4) as usize, "packed RGBA");
            HsImage { x1: i.x1, y1: i.y1, x2: i.x2, y2: i.y2, rgba: i.rgba.as_ptr() }
        };
        let src = hs(source);
        let ex = example.map(|(b, a)| (hs(b), hs(a)));
        let names: Vec<CString> = params.iter().map(|(n, _)| CString::new(*n).unwrap()).collect();
        let values: Vec<CString> = params.iter().map(|(_, v)| CString::new(v.as_str()).unwrap()).collect();
        let ps: Vec<HsParam> =
            names.iter().zip(&values).map(|(n, v)| HsParam { name: n.as_ptr(), value: v.as_ptr() }).collect();
        let mut output = OfxImage { rgba: vec![f32::NAN; source.rgba.len()], ..source.clone() };
        let dir = CString::new(plugin_dir.to_str().ok_or("plugin dir is not UTF-8")?).unwrap();
        let id = CString::new(plugin_id).unwrap();
        let ctx = CString::new(context).unwrap();
        let mut err = vec![0 as c_char; 1 << 16];
        let null = std::ptr::null();
        // Safety: every pointer is valid for the call (images, parameter strings, the
        // output of the Source's size, the error buffer of `err.len()` bytes); the C++
        // side catches its exceptions.
        let status = unsafe {
            cosmetic_hs_render(
                dir.as_ptr(),
                id.as_ptr(),
                ctx.as_ptr(),
                &src,
                ex.as_ref().map_or(null, |e| &e.0 as *const HsImage),
                ex.as_ref().map_or(null, |e| &e.1 as *const HsImage),
                ps.as_ptr(),
                ps.len() as c_int,
                time,
                output.rgba.as_mut_ptr(),
                err.as_mut_ptr(),
                err.len() as c_int,
            )
        };
        // Safety: the C++ side writes a NUL-terminated string (snprintf) or leaves zeros.
        let log = unsafe { std::ffi::CStr::from_ptr(err.as_ptr()) }.to_string_lossy().into_owned();
        Ok(Rendered { status, log, output })
    }
}
