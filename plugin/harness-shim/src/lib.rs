//! Test-only: the C-variadic members of the OpenFX parameter and message suites
//! (`paramGetValue`, `paramGetValueAtTime`, `message`, `setPersistentMessage`),
//! implemented in C (`src/shim.c`, built with `cc`) because stable Rust cannot define
//! variadic functions. The C functions read their arguments with `<stdarg.h>` and call
//! the fixed-arity callbacks registered with [`register`], so the host-loader harness
//! is ABI-correct on every target, not only where variadic and fixed calls agree.
#![allow(non_snake_case)]

use std::ffi::{c_char, c_double, c_int, c_void};

pub type OfxStatus = c_int;
pub type OfxParamHandle = *mut c_void;

/// How many pointer arguments a `paramGetValue*` call on this parameter passes.
pub type ArityFn = unsafe extern "C" fn(OfxParamHandle) -> c_int;
/// Writes the parameter's value (at `time` when `has_time` is 1) through `outs[..n]`.
pub type GetFn = unsafe extern "C" fn(
    OfxParamHandle,
    has_time: c_int,
    time: c_double,
    outs: *mut *mut c_void,
    n: c_int,
) -> OfxStatus;
/// Receives a formatted message (`persistent` 1 for `setPersistentMessage`).
pub type MessageFn = unsafe extern "C" fn(
    handle: *mut c_void,
    kind: *const c_char,
    id: *const c_char,
    text: *const c_char,
    persistent: c_int,
) -> OfxStatus;

extern "C" {
    fn ofxshim_register(arity: ArityFn, get: GetFn, message: MessageFn);
    pub fn ofxshim_paramGetValue(h: OfxParamHandle, ...) -> OfxStatus;
    pub fn ofxshim_paramGetValueAtTime(h: OfxParamHandle, time: c_double, ...) -> OfxStatus;
    pub fn ofxshim_message(
        handle: *mut c_void,
        kind: *const c_char,
        id: *const c_char,
        format: *const c_char,
        ...
    ) -> OfxStatus;
    pub fn ofxshim_setPersistentMessage(
        handle: *mut c_void,
        kind: *const c_char,
        id: *const c_char,
        format: *const c_char,
        ...
    ) -> OfxStatus;
}

/// Installs the callbacks the variadic functions forward to (process-wide; the last
/// call wins).
pub fn register(arity: ArityFn, get: GetFn, message: MessageFn) {
    // Safety: stores three function pointers in C globals; no other effect.
    unsafe { ofxshim_register(arity, get, message) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;
    use std::sync::Mutex;

    static SEEN: Mutex<Vec<(String, i32)>> = Mutex::new(Vec::new());
    static GOT: Mutex<Vec<(i32, f64, usize)>> = Mutex::new(Vec::new());

    unsafe extern "C" fn arity(h: OfxParamHandle) -> c_int {
        h as usize as c_int
    }
    unsafe extern "C" fn get(
        _h: OfxParamHandle,
        has_time: c_int,
        t: c_double,
        outs: *mut *mut c_void,
        n: c_int,
    ) -> OfxStatus {
        for i in 0..n as usize {
            // Safety: the shim passes `n` pointers the caller gave, here `*mut f64`s.
            unsafe { *(*outs.add(i) as *mut f64) = i as f64 + 0.5 };
        }
        GOT.lock().unwrap().push((has_time, t, n as usize));
        0
    }
    unsafe extern "C" fn message(
        _h: *mut c_void,
        _k: *const c_char,
        _id: *const c_char,
        text: *const c_char,
        persistent: c_int,
    ) -> OfxStatus {
        // Safety: the shim passes a NUL-terminated buffer alive for the call.
        let t = unsafe { CStr::from_ptr(text) }.to_string_lossy().into_owned();
        SEEN.lock().unwrap().push((t, persistent));
        0
    }

    #[test]
    fn variadic_calls_reach_the_callbacks() {
        register(arity, get, message);
        let (mut a, mut b, mut c) = (0.0f64, 0.0f64, 0.0f64);
        // Safety: variadic calls as ofxParam.h defines them (here the "handle" is the arity).
        unsafe {
            assert_eq!(ofxshim_paramGetValue(1usize as OfxParamHandle, &mut a as *mut f64), 0);
            assert_eq!(
                ofxshim_paramGetValueAtTime(
                    3usize as OfxParamHandle,
                    1004.0,
                    &mut a as *mut f64,
                    &mut b as *mut f64,
                    &mut c as *mut f64
                ),
                0
            );
            assert_eq!(ofxshim_paramGetValue(9usize as OfxParamHandle, &mut a as *mut f64), 9);
        }
        assert_eq!((a, b, c), (0.5, 1.5, 2.5));
        assert_eq!(*GOT.lock().unwrap(), vec![(0, 0.0, 1), (1, 1004.0, 3)]);
        // Safety: printf-style format with matching arguments.
        unsafe {
            ofxshim_message(
                std::ptr::null_mut(),
                c"OfxMessageError".as_ptr(),
                std::ptr::null(),
                c"%s for frame %d (%.1f)".as_ptr(),
                c"missing landmarks".as_ptr(),
                1004 as c_int,
                0.25f64,
            );
            ofxshim_setPersistentMessage(
                std::ptr::null_mut(),
                c"OfxMessageError".as_ptr(),
                std::ptr::null(),
                c"%s".as_ptr(),
                c"plain".as_ptr(),
            );
        }
        assert_eq!(
            *SEEN.lock().unwrap(),
            vec![("missing landmarks for frame 1004 (0.2)".to_string(), 0), ("plain".to_string(), 1)]
        );
    }
}
