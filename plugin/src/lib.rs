//! `cosmetic-ofx`: the OpenFX 1.4 image effect `org.cosmetic.CosmeticTransfer`
//! (DESIGN.md "Interfaces" → OFX plugin).
//!
//! Layers, by trust (STYLE.md "The unsafe boundary"):
//! - [`ffi`]: hand-written `#[repr(C)]` mirror of the OFX headers, layout-asserted;
//! - [`host`]: safe wrappers over the host's suites and handles (all host-pointer
//!   dereferences live here), the RAII image guard, persistent messages;
//! - this file: the exported C symbols and the action dispatcher, every entry behind
//!   `catch_unwind` (a panic becomes `kOfxStatFailed` plus a message, never an unwind
//!   into the host);
//! - [`effect`], [`params`], [`pixels`], [`process`], [`cache`]: the effect itself, safe code.
//!
//! Threading: render is `FullySafe`. The only globals are the host pointer and its
//! suites in `OnceLock`s; per-instance data is a `Box<Instance>` stored in
//! `kOfxPropInstanceData`: handles fixed at creation plus internally locked caches
//! ([`cache`]) of staged transfers; everything else lives on the render's stack. Render scale is honoured (`SupportsMultiResolution` = 1): images
//! are processed at the scale the host gives and landmark files, written at full
//! resolution, are mapped by it.

// Every entry point relies on `catch_unwind`; with `panic = "abort"` a bug would take
// the host down instead of failing one action.
#[cfg(panic = "abort")]
compile_error!("cosmetic-ofx must be built with panic = \"unwind\" (see STYLE.md, plugin entry points)");

pub mod background;
pub mod cache;
pub mod detect;
pub mod effect;
pub mod ffi;
pub mod host;
pub mod icon;
pub mod params;
pub mod pixels;
pub mod process;

use effect::{Instance, PLUGIN_ID, VERSION};
use ffi::*;
use host::{Effect, Failure, HostResult, Props};
use std::ffi::{c_char, c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The plugin record handed to the host (read-only for the host).
struct PluginRecord(OfxPlugin);
// Safety: the record holds pointers to `'static` C strings and functions only, is
// never written after initialisation, and the host only reads it.
unsafe impl Sync for PluginRecord {}

static PLUGIN: PluginRecord = PluginRecord(OfxPlugin {
    pluginApi: kOfxImageEffectPluginApi.as_ptr(),
    apiVersion: kOfxImageEffectPluginApiVersion,
    pluginIdentifier: PLUGIN_ID.as_ptr(),
    pluginVersionMajor: VERSION.0,
    pluginVersionMinor: VERSION.1,
    setHost: Some(set_host),
    mainEntry: Some(main_entry),
});

/// OFX entry: how many plugins this binary holds.
#[no_mangle]
pub extern "C" fn OfxGetNumberOfPlugins() -> c_int {
    1
}

/// OFX entry: the `nth` plugin record; NULL for an index out of range.
#[no_mangle]
pub extern "C" fn OfxGetPlugin(nth: c_int) -> *mut OfxPlugin {
    if nth == 0 {
        &PLUGIN.0 as *const OfxPlugin as *mut OfxPlugin
    } else {
        std::ptr::null_mut()
    }
}

unsafe extern "C" fn set_host(host: *mut OfxHost) {
    let _ = catch_unwind(|| host::set_host(host));
}

/// Runs `f`, turning a panic into `kOfxStatFailed` (and the panic's text into a
/// message on `handle`, which may be NULL).
pub fn guard(handle: *mut c_void, f: impl FnOnce() -> OfxStatus) -> OfxStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(status) => status,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            let _ = catch_unwind(AssertUnwindSafe(|| {
                host::post_message(
                    handle,
                    Some(&format!("CosmeticTransfer internal error (please report): {what}")),
                    true,
                )
            }));
            kOfxStatFailed
        }
    }
}

unsafe extern "C" fn main_entry(
    action: *const c_char,
    handle: *const c_void,
    in_args: OfxPropertySetHandle,
    out_args: OfxPropertySetHandle,
) -> OfxStatus {
    guard(handle as *mut c_void, || {
        if action.is_null() {
            return kOfxStatErrBadHandle;
        }
        // Safety: a non-NULL action is a NUL-terminated C string owned by the host for
        // the duration of the call (ofxCore.h).
        let action = unsafe { CStr::from_ptr(action) };
        dispatch(action, handle, in_args, out_args)
    })
}

/// Routes one action. Unknown actions get `kOfxStatReplyDefault`.
fn dispatch(
    action: &CStr,
    handle: *const c_void,
    in_args: OfxPropertySetHandle,
    out_args: OfxPropertySetHandle,
) -> OfxStatus {
    if action == kOfxActionLoad {
        return finish(std::ptr::null_mut(), host::load().map(|_| kOfxStatOK));
    }
    if action == kOfxActionUnload {
        // No background job of a destroyed instance may outlive the binary.
        background::join_retired();
        return kOfxStatOK;
    }
    let suites = match host::suites() {
        Ok(s) => s,
        Err(e) => return e.status,
    };
    let effect = match Effect::new(handle, suites) {
        Ok(e) => e,
        Err(_) => return kOfxStatErrBadHandle,
    };
    let in_args = Props::new(in_args, suites);
    let out_args = Props::new(out_args, suites);
    #[cfg(debug_assertions)]
    debug_panic_hook(effect, action);

    let result: HostResult<OfxStatus> = if action == kOfxActionDescribe {
        effect::describe(effect)
    } else if action == kOfxImageEffectActionDescribeInContext {
        effect::describe_in_context(effect, in_args)
    } else if action == kOfxActionCreateInstance {
        effect::create_instance(effect)
    } else if action == kOfxActionDestroyInstance {
        effect::destroy_instance(effect)
    } else if action == kOfxImageEffectActionGetRegionOfDefinition {
        effect::with_instance(effect, |i| effect::region_of_definition(i, in_args, out_args))
    } else if action == kOfxImageEffectActionGetRegionsOfInterest {
        effect::with_instance(effect, |i| effect::regions_of_interest(i, in_args, out_args))
    } else if action == kOfxImageEffectActionIsIdentity {
        effect::with_instance(effect, |i| effect::is_identity(i, in_args, out_args))
    } else if action == kOfxImageEffectActionRender {
        let r = effect::with_instance(effect, |i: &Instance| effect::render(effect, i, in_args));
        if r.is_ok() {
            // A good frame clears an earlier error.
            effect.persistent_message(None);
        }
        r
    } else if action == kOfxActionInstanceChanged {
        // The user changed something: the old error may no longer hold.
        effect.persistent_message(None);
        Ok(kOfxStatOK)
    } else {
        Ok(kOfxStatReplyDefault)
    };
    finish(effect.h, result)
}

/// The status of an action, posting its message (if any) on `handle`.
fn finish(handle: *mut c_void, result: HostResult<OfxStatus>) -> OfxStatus {
    match result {
        Ok(s) => s,
        Err(Failure { status, message }) => {
            if let Some(m) = message {
                host::post_message(handle, Some(&m), true);
            }
            status
        }
    }
}

/// Debug builds only: panics in `action` when the instance carries the string
/// property `CosmeticDebugPanicAction` naming it, so the host-loader harness can
/// prove that panics never cross into the host. Absent from release builds.
#[cfg(debug_assertions)]
fn debug_panic_hook(effect: Effect, action: &CStr) {
    let Ok(props) = effect.props() else { return };
    if let Ok(name) = props.get_string(c"CosmeticDebugPanicAction", 0) {
        if name.as_bytes() == action.to_bytes() {
            panic!("debug panic hook in {name}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guard_turns_panics_into_failed() {
        assert_eq!(guard(std::ptr::null_mut(), || kOfxStatOK), kOfxStatOK);
        assert_eq!(guard(std::ptr::null_mut(), || panic!("boom")), kOfxStatFailed);
        assert_eq!(guard(std::ptr::null_mut(), || panic!("{}", String::from("boom"))), kOfxStatFailed);
    }

    #[test]
    fn plugin_record() {
        assert_eq!(OfxGetNumberOfPlugins(), 1);
        assert!(OfxGetPlugin(1).is_null());
        assert!(OfxGetPlugin(-1).is_null());
        let p = OfxGetPlugin(0);
        // Safety: non-NULL, points at the static record.
        let p = unsafe { &*p };
        assert_eq!(p.apiVersion, 1);
        // Safety: the record's strings are static C strings.
        assert_eq!(unsafe { CStr::from_ptr(p.pluginIdentifier) }, PLUGIN_ID);
    }

    #[test]
    fn unknown_action_before_load_is_harmless() {
        // Safety: main_entry tolerates NULL handles and arguments.
        let st = unsafe {
            main_entry(c"NoSuchAction".as_ptr(), std::ptr::null(), std::ptr::null_mut(), std::ptr::null_mut())
        };
        assert_ne!(st, kOfxStatOK);
        // Safety: as above; a NULL action is refused.
        let st = unsafe {
            main_entry(std::ptr::null(), std::ptr::null(), std::ptr::null_mut(), std::ptr::null_mut())
        };
        assert_eq!(st, kOfxStatErrBadHandle);
    }
}
