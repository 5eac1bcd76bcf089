//! Hand-written `#[repr(C)]` mirror of the parts of the OpenFX 1.4 C API this plugin
//! uses (`ofxCore.h`, `ofxProperty.h`, `ofxImageEffect.h`, `ofxParam.h`,
//! `ofxMemory.h`, `ofxMultiThread.h`, `ofxMessage.h`).
//!
//! Names keep the header's spelling so the two can be read side by side. Layout is
//! pinned by the `const` size/offset asserts at the end of this file: every suite
//! is a struct of function pointers in header order, so a missing or reordered
//! member changes its size or an offset and the crate stops compiling.
//!
//! Every function pointer is an `Option<...>`: a host may leave a member NULL, and
//! the safe wrappers in [`crate::host`] turn a NULL into an error instead of a call.
#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals, dead_code)]

use std::ffi::{c_char, c_double, c_int, c_uint, c_void, CStr};

// ---------------------------------------------------------------------------
// ofxCore.h
// ---------------------------------------------------------------------------

pub type OfxStatus = c_int;
pub type OfxTime = c_double;

/// Opaque handles (blind pointers in the header).
pub type OfxPropertySetHandle = *mut c_void;
pub type OfxImageEffectHandle = *mut c_void;
pub type OfxImageClipHandle = *mut c_void;
pub type OfxParamSetHandle = *mut c_void;
pub type OfxParamHandle = *mut c_void;
pub type OfxImageMemoryHandle = *mut c_void;
pub type OfxMutexHandle = *mut c_void;

#[repr(C)]
pub struct OfxHost {
    pub host: OfxPropertySetHandle,
    pub fetchSuite: Option<
        unsafe extern "C" fn(
            host: OfxPropertySetHandle,
            suiteName: *const c_char,
            suiteVersion: c_int,
        ) -> *const c_void,
    >,
}

pub type OfxPluginEntryPoint = unsafe extern "C" fn(
    action: *const c_char,
    handle: *const c_void,
    inArgs: OfxPropertySetHandle,
    outArgs: OfxPropertySetHandle,
) -> OfxStatus;

#[repr(C)]
pub struct OfxPlugin {
    pub pluginApi: *const c_char,
    pub apiVersion: c_int,
    pub pluginIdentifier: *const c_char,
    pub pluginVersionMajor: c_uint,
    pub pluginVersionMinor: c_uint,
    pub setHost: Option<unsafe extern "C" fn(host: *mut OfxHost)>,
    pub mainEntry: Option<OfxPluginEntryPoint>,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OfxPointD {
    pub x: c_double,
    pub y: c_double,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OfxRectI {
    pub x1: c_int,
    pub y1: c_int,
    pub x2: c_int,
    pub y2: c_int,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OfxRectD {
    pub x1: c_double,
    pub y1: c_double,
    pub x2: c_double,
    pub y2: c_double,
}

pub const kOfxStatOK: OfxStatus = 0;
pub const kOfxStatFailed: OfxStatus = 1;
pub const kOfxStatErrFatal: OfxStatus = 2;
pub const kOfxStatErrUnknown: OfxStatus = 3;
pub const kOfxStatErrMissingHostFeature: OfxStatus = 4;
pub const kOfxStatErrUnsupported: OfxStatus = 5;
pub const kOfxStatErrExists: OfxStatus = 6;
pub const kOfxStatErrFormat: OfxStatus = 7;
pub const kOfxStatErrMemory: OfxStatus = 8;
pub const kOfxStatErrBadHandle: OfxStatus = 9;
pub const kOfxStatErrBadIndex: OfxStatus = 10;
pub const kOfxStatErrValue: OfxStatus = 11;
pub const kOfxStatReplyYes: OfxStatus = 12;
pub const kOfxStatReplyNo: OfxStatus = 13;
pub const kOfxStatReplyDefault: OfxStatus = 14;
/// `ofxImageEffect.h`: an image of a depth or layout the effect cannot handle.
pub const kOfxStatErrImageFormat: OfxStatus = 1000;

// Actions (ofxCore.h, ofxImageEffect.h).
pub const kOfxActionLoad: &CStr = c"OfxActionLoad";
pub const kOfxActionDescribe: &CStr = c"OfxActionDescribe";
pub const kOfxActionUnload: &CStr = c"OfxActionUnload";
pub const kOfxActionPurgeCaches: &CStr = c"OfxActionPurgeCaches";
pub const kOfxActionSyncPrivateData: &CStr = c"OfxActionSyncPrivateData";
pub const kOfxActionCreateInstance: &CStr = c"OfxActionCreateInstance";
pub const kOfxActionDestroyInstance: &CStr = c"OfxActionDestroyInstance";
pub const kOfxActionInstanceChanged: &CStr = c"OfxActionInstanceChanged";
pub const kOfxActionBeginInstanceChanged: &CStr = c"OfxActionBeginInstanceChanged";
pub const kOfxActionEndInstanceChanged: &CStr = c"OfxActionEndInstanceChanged";
pub const kOfxImageEffectActionDescribeInContext: &CStr = c"OfxImageEffectActionDescribeInContext";
pub const kOfxImageEffectActionGetRegionOfDefinition: &CStr = c"OfxImageEffectActionGetRegionOfDefinition";
pub const kOfxImageEffectActionGetRegionsOfInterest: &CStr = c"OfxImageEffectActionGetRegionsOfInterest";
pub const kOfxImageEffectActionIsIdentity: &CStr = c"OfxImageEffectActionIsIdentity";
pub const kOfxImageEffectActionRender: &CStr = c"OfxImageEffectActionRender";
pub const kOfxImageEffectActionBeginSequenceRender: &CStr = c"OfxImageEffectActionBeginSequenceRender";
pub const kOfxImageEffectActionEndSequenceRender: &CStr = c"OfxImageEffectActionEndSequenceRender";
pub const kOfxImageEffectActionGetClipPreferences: &CStr = c"OfxImageEffectActionGetClipPreferences";

// Generic properties (ofxCore.h).
pub const kOfxPropType: &CStr = c"OfxPropType";
pub const kOfxPropName: &CStr = c"OfxPropName";
pub const kOfxPropTime: &CStr = c"OfxPropTime";
pub const kOfxPropLabel: &CStr = c"OfxPropLabel";
pub const kOfxPropShortLabel: &CStr = c"OfxPropShortLabel";
pub const kOfxPropLongLabel: &CStr = c"OfxPropLongLabel";
pub const kOfxPropPluginDescription: &CStr = c"OfxPropPluginDescription";
pub const kOfxPropVersion: &CStr = c"OfxPropVersion";
pub const kOfxPropVersionLabel: &CStr = c"OfxPropVersionLabel";
pub const kOfxPropInstanceData: &CStr = c"OfxPropInstanceData";
pub const kOfxPropIcon: &CStr = c"OfxPropIcon";

pub const kOfxTypeImageEffectHost: &CStr = c"OfxTypeImageEffectHost";
pub const kOfxTypeImageEffect: &CStr = c"OfxTypeImageEffect";
pub const kOfxTypeImageEffectInstance: &CStr = c"OfxTypeImageEffectInstance";
pub const kOfxTypeClip: &CStr = c"OfxTypeClip";
pub const kOfxTypeImage: &CStr = c"OfxTypeImage";
pub const kOfxTypeParameter: &CStr = c"OfxTypeParameter";

// ---------------------------------------------------------------------------
// ofxProperty.h
// ---------------------------------------------------------------------------

pub const kOfxPropertySuite: &CStr = c"OfxPropertySuite";

#[repr(C)]
pub struct OfxPropertySuiteV1 {
    pub propSetPointer:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *mut c_void) -> OfxStatus>,
    pub propSetString:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *const c_char) -> OfxStatus>,
    pub propSetDouble:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, c_double) -> OfxStatus>,
    pub propSetInt:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, c_int) -> OfxStatus>,
    pub propSetPointerN: Option<
        unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *const *mut c_void) -> OfxStatus,
    >,
    pub propSetStringN: Option<
        unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *const *const c_char) -> OfxStatus,
    >,
    pub propSetDoubleN: Option<
        unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *const c_double) -> OfxStatus,
    >,
    pub propSetIntN:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *const c_int) -> OfxStatus>,
    pub propGetPointer: Option<
        unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *mut *mut c_void) -> OfxStatus,
    >,
    pub propGetString: Option<
        unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *mut *mut c_char) -> OfxStatus,
    >,
    pub propGetDouble:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *mut c_double) -> OfxStatus>,
    pub propGetInt:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *mut c_int) -> OfxStatus>,
    pub propGetPointerN: Option<
        unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *mut *mut c_void) -> OfxStatus,
    >,
    pub propGetStringN: Option<
        unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *mut *mut c_char) -> OfxStatus,
    >,
    pub propGetDoubleN:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *mut c_double) -> OfxStatus>,
    pub propGetIntN:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, c_int, *mut c_int) -> OfxStatus>,
    pub propReset: Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char) -> OfxStatus>,
    pub propGetDimension:
        Option<unsafe extern "C" fn(OfxPropertySetHandle, *const c_char, *mut c_int) -> OfxStatus>,
}

// ---------------------------------------------------------------------------
// ofxImageEffect.h
// ---------------------------------------------------------------------------

pub const kOfxImageEffectPluginApi: &CStr = c"OfxImageEffectPluginAPI";
pub const kOfxImageEffectPluginApiVersion: c_int = 1;
pub const kOfxImageEffectSuite: &CStr = c"OfxImageEffectSuite";

pub const kOfxImageEffectContextGeneral: &CStr = c"OfxImageEffectContextGeneral";
pub const kOfxImageEffectContextFilter: &CStr = c"OfxImageEffectContextFilter";

pub const kOfxImageEffectOutputClipName: &CStr = c"Output";
pub const kOfxImageEffectSimpleSourceClipName: &CStr = c"Source";

pub const kOfxImageEffectPropSupportedContexts: &CStr = c"OfxImageEffectPropSupportedContexts";
pub const kOfxImageEffectPropContext: &CStr = c"OfxImageEffectPropContext";
pub const kOfxImageEffectPluginPropGrouping: &CStr = c"OfxImageEffectPluginPropGrouping";
pub const kOfxImageEffectPluginPropSingleInstance: &CStr = c"OfxImageEffectPluginPropSingleInstance";
pub const kOfxImageEffectPluginRenderThreadSafety: &CStr = c"OfxImageEffectPluginRenderThreadSafety";
pub const kOfxImageEffectRenderFullySafe: &CStr = c"OfxImageEffectRenderFullySafe";
pub const kOfxImageEffectPluginPropHostFrameThreading: &CStr = c"OfxImageEffectPluginPropHostFrameThreading";
pub const kOfxImageEffectPropSupportsMultiResolution: &CStr = c"OfxImageEffectPropSupportsMultiResolution";
pub const kOfxImageEffectPropSupportsTiles: &CStr = c"OfxImageEffectPropSupportsTiles";
pub const kOfxImageEffectPropTemporalClipAccess: &CStr = c"OfxImageEffectPropTemporalClipAccess";
pub const kOfxImageEffectPropSupportsMultipleClipDepths: &CStr =
    c"OfxImageEffectPropSupportsMultipleClipDepths";
pub const kOfxImageEffectPropSupportsMultipleClipPARs: &CStr = c"OfxImageEffectPropSupportsMultipleClipPARs";
pub const kOfxImageEffectPluginPropFieldRenderTwiceAlways: &CStr =
    c"OfxImageEffectPluginPropFieldRenderTwiceAlways";
pub const kOfxImageEffectPropSupportedPixelDepths: &CStr = c"OfxImageEffectPropSupportedPixelDepths";
pub const kOfxImageEffectPropSupportedComponents: &CStr = c"OfxImageEffectPropSupportedComponents";

pub const kOfxImageClipPropOptional: &CStr = c"OfxImageClipPropOptional";
pub const kOfxImageClipPropIsMask: &CStr = c"OfxImageClipPropIsMask";
pub const kOfxImageClipPropConnected: &CStr = c"OfxImageClipPropConnected";

pub const kOfxBitDepthNone: &CStr = c"OfxBitDepthNone";
pub const kOfxBitDepthByte: &CStr = c"OfxBitDepthByte";
pub const kOfxBitDepthShort: &CStr = c"OfxBitDepthShort";
pub const kOfxBitDepthHalf: &CStr = c"OfxBitDepthHalf";
pub const kOfxBitDepthFloat: &CStr = c"OfxBitDepthFloat";

pub const kOfxImageComponentNone: &CStr = c"OfxImageComponentNone";
pub const kOfxImageComponentRGBA: &CStr = c"OfxImageComponentRGBA";
pub const kOfxImageComponentRGB: &CStr = c"OfxImageComponentRGB";
pub const kOfxImageComponentAlpha: &CStr = c"OfxImageComponentAlpha";

pub const kOfxImageEffectPropPreMultiplication: &CStr = c"OfxImageEffectPropPreMultiplication";
pub const kOfxImageOpaque: &CStr = c"OfxImageOpaque";
pub const kOfxImagePreMultiplied: &CStr = c"OfxImageAlphaPremultiplied";
pub const kOfxImageUnPreMultiplied: &CStr = c"OfxImageAlphaUnPremultiplied";

pub const kOfxImageEffectPropPixelDepth: &CStr = c"OfxImageEffectPropPixelDepth";
pub const kOfxImageEffectPropComponents: &CStr = c"OfxImageEffectPropComponents";
pub const kOfxImagePropData: &CStr = c"OfxImagePropData";
pub const kOfxImagePropBounds: &CStr = c"OfxImagePropBounds";
pub const kOfxImagePropRegionOfDefinition: &CStr = c"OfxImagePropRegionOfDefinition";
pub const kOfxImagePropRowBytes: &CStr = c"OfxImagePropRowBytes";
pub const kOfxImagePropPixelAspectRatio: &CStr = c"OfxImagePropPixelAspectRatio";
pub const kOfxImageEffectPropRenderScale: &CStr = c"OfxImageEffectPropRenderScale";

pub const kOfxImageEffectPropRenderWindow: &CStr = c"OfxImageEffectPropRenderWindow";
pub const kOfxImageEffectPropSequentialRenderStatus: &CStr = c"OfxImageEffectPropSequentialRenderStatus";
pub const kOfxImageEffectHostPropIsBackground: &CStr = c"OfxImageEffectHostPropIsBackground";
pub const kOfxImageEffectPropFieldToRender: &CStr = c"OfxImageEffectPropFieldToRender";
pub const kOfxImageEffectPropRegionOfDefinition: &CStr = c"OfxImageEffectPropRegionOfDefinition";
pub const kOfxImageEffectPropRegionOfInterest: &CStr = c"OfxImageEffectPropRegionOfInterest";
/// Prefix of the per-clip outArgs of the regions-of-interest action.
pub const kOfxImageClipPropRoI_: &str = "OfxImageClipPropRoI_";

#[repr(C)]
pub struct OfxImageEffectSuiteV1 {
    pub getPropertySet:
        Option<unsafe extern "C" fn(OfxImageEffectHandle, *mut OfxPropertySetHandle) -> OfxStatus>,
    pub getParamSet: Option<unsafe extern "C" fn(OfxImageEffectHandle, *mut OfxParamSetHandle) -> OfxStatus>,
    pub clipDefine: Option<
        unsafe extern "C" fn(OfxImageEffectHandle, *const c_char, *mut OfxPropertySetHandle) -> OfxStatus,
    >,
    pub clipGetHandle: Option<
        unsafe extern "C" fn(
            OfxImageEffectHandle,
            *const c_char,
            *mut OfxImageClipHandle,
            *mut OfxPropertySetHandle,
        ) -> OfxStatus,
    >,
    pub clipGetPropertySet:
        Option<unsafe extern "C" fn(OfxImageClipHandle, *mut OfxPropertySetHandle) -> OfxStatus>,
    pub clipGetImage: Option<
        unsafe extern "C" fn(
            OfxImageClipHandle,
            OfxTime,
            *const OfxRectD,
            *mut OfxPropertySetHandle,
        ) -> OfxStatus,
    >,
    pub clipReleaseImage: Option<unsafe extern "C" fn(OfxPropertySetHandle) -> OfxStatus>,
    pub clipGetRegionOfDefinition:
        Option<unsafe extern "C" fn(OfxImageClipHandle, OfxTime, *mut OfxRectD) -> OfxStatus>,
    pub abort: Option<unsafe extern "C" fn(OfxImageEffectHandle) -> c_int>,
    pub imageMemoryAlloc:
        Option<unsafe extern "C" fn(OfxImageEffectHandle, usize, *mut OfxImageMemoryHandle) -> OfxStatus>,
    pub imageMemoryFree: Option<unsafe extern "C" fn(OfxImageMemoryHandle) -> OfxStatus>,
    pub imageMemoryLock: Option<unsafe extern "C" fn(OfxImageMemoryHandle, *mut *mut c_void) -> OfxStatus>,
    pub imageMemoryUnlock: Option<unsafe extern "C" fn(OfxImageMemoryHandle) -> OfxStatus>,
}

// ---------------------------------------------------------------------------
// ofxParam.h
// ---------------------------------------------------------------------------

pub const kOfxParameterSuite: &CStr = c"OfxParameterSuite";

pub const kOfxParamTypeDouble: &CStr = c"OfxParamTypeDouble";
pub const kOfxParamTypeBoolean: &CStr = c"OfxParamTypeBoolean";
pub const kOfxParamTypeString: &CStr = c"OfxParamTypeString";

pub const kOfxParamPropScriptName: &CStr = c"OfxParamPropScriptName";
pub const kOfxParamPropHint: &CStr = c"OfxParamPropHint";
pub const kOfxParamPropDefault: &CStr = c"OfxParamPropDefault";
pub const kOfxParamPropMin: &CStr = c"OfxParamPropMin";
pub const kOfxParamPropMax: &CStr = c"OfxParamPropMax";
pub const kOfxParamPropDisplayMin: &CStr = c"OfxParamPropDisplayMin";
pub const kOfxParamPropDisplayMax: &CStr = c"OfxParamPropDisplayMax";
pub const kOfxParamPropIncrement: &CStr = c"OfxParamPropIncrement";
pub const kOfxParamPropDigits: &CStr = c"OfxParamPropDigits";
pub const kOfxParamPropAnimates: &CStr = c"OfxParamPropAnimates";
pub const kOfxParamPropDoubleType: &CStr = c"OfxParamPropDoubleType";
pub const kOfxParamDoubleTypePlain: &CStr = c"OfxParamDoubleTypePlain";
pub const kOfxParamPropStringMode: &CStr = c"OfxParamPropStringMode";
pub const kOfxParamStringIsFilePath: &CStr = c"OfxParamStringIsFilePath";
pub const kOfxParamPropStringFilePathExists: &CStr = c"OfxParamPropStringFilePathExists";

/// `paramGetValue` and friends are C-variadic in the header; the value pointers are
/// passed after the fixed arguments. Calling a variadic function pointer is stable
/// Rust; only *defining* one is not (see the harness).
#[repr(C)]
pub struct OfxParameterSuiteV1 {
    pub paramDefine: Option<
        unsafe extern "C" fn(
            OfxParamSetHandle,
            *const c_char,
            *const c_char,
            *mut OfxPropertySetHandle,
        ) -> OfxStatus,
    >,
    pub paramGetHandle: Option<
        unsafe extern "C" fn(
            OfxParamSetHandle,
            *const c_char,
            *mut OfxParamHandle,
            *mut OfxPropertySetHandle,
        ) -> OfxStatus,
    >,
    pub paramSetGetPropertySet:
        Option<unsafe extern "C" fn(OfxParamSetHandle, *mut OfxPropertySetHandle) -> OfxStatus>,
    pub paramGetPropertySet:
        Option<unsafe extern "C" fn(OfxParamHandle, *mut OfxPropertySetHandle) -> OfxStatus>,
    pub paramGetValue: Option<unsafe extern "C" fn(OfxParamHandle, ...) -> OfxStatus>,
    pub paramGetValueAtTime: Option<unsafe extern "C" fn(OfxParamHandle, OfxTime, ...) -> OfxStatus>,
    pub paramGetDerivative: Option<unsafe extern "C" fn(OfxParamHandle, OfxTime, ...) -> OfxStatus>,
    pub paramGetIntegral: Option<unsafe extern "C" fn(OfxParamHandle, OfxTime, OfxTime, ...) -> OfxStatus>,
    pub paramSetValue: Option<unsafe extern "C" fn(OfxParamHandle, ...) -> OfxStatus>,
    pub paramSetValueAtTime: Option<unsafe extern "C" fn(OfxParamHandle, OfxTime, ...) -> OfxStatus>,
    pub paramGetNumKeys: Option<unsafe extern "C" fn(OfxParamHandle, *mut c_uint) -> OfxStatus>,
    pub paramGetKeyTime: Option<unsafe extern "C" fn(OfxParamHandle, c_uint, *mut OfxTime) -> OfxStatus>,
    pub paramGetKeyIndex:
        Option<unsafe extern "C" fn(OfxParamHandle, OfxTime, c_int, *mut c_int) -> OfxStatus>,
    pub paramDeleteKey: Option<unsafe extern "C" fn(OfxParamHandle, OfxTime) -> OfxStatus>,
    pub paramDeleteAllKeys: Option<unsafe extern "C" fn(OfxParamHandle) -> OfxStatus>,
    pub paramCopy:
        Option<unsafe extern "C" fn(OfxParamHandle, OfxParamHandle, OfxTime, *const c_void) -> OfxStatus>,
    pub paramEditBegin: Option<unsafe extern "C" fn(OfxParamSetHandle, *const c_char) -> OfxStatus>,
    pub paramEditEnd: Option<unsafe extern "C" fn(OfxParamSetHandle) -> OfxStatus>,
}

// ---------------------------------------------------------------------------
// ofxMemory.h, ofxMultiThread.h, ofxMessage.h
// ---------------------------------------------------------------------------

pub const kOfxMemorySuite: &CStr = c"OfxMemorySuite";
pub const kOfxMultiThreadSuite: &CStr = c"OfxMultiThreadSuite";
pub const kOfxMessageSuite: &CStr = c"OfxMessageSuite";

#[repr(C)]
pub struct OfxMemorySuiteV1 {
    pub memoryAlloc: Option<unsafe extern "C" fn(*mut c_void, usize, *mut *mut c_void) -> OfxStatus>,
    pub memoryFree: Option<unsafe extern "C" fn(*mut c_void) -> OfxStatus>,
}

pub type OfxThreadFunctionV1 =
    unsafe extern "C" fn(threadIndex: c_uint, threadMax: c_uint, customArg: *mut c_void);

#[repr(C)]
pub struct OfxMultiThreadSuiteV1 {
    pub multiThread: Option<unsafe extern "C" fn(OfxThreadFunctionV1, c_uint, *mut c_void) -> OfxStatus>,
    pub multiThreadNumCPUs: Option<unsafe extern "C" fn(*mut c_uint) -> OfxStatus>,
    pub multiThreadIndex: Option<unsafe extern "C" fn(*mut c_uint) -> OfxStatus>,
    pub multiThreadIsSpawnedThread: Option<unsafe extern "C" fn() -> c_int>,
    pub mutexCreate: Option<unsafe extern "C" fn(*mut OfxMutexHandle, c_int) -> OfxStatus>,
    pub mutexDestroy: Option<unsafe extern "C" fn(OfxMutexHandle) -> OfxStatus>,
    pub mutexLock: Option<unsafe extern "C" fn(OfxMutexHandle) -> OfxStatus>,
    pub mutexUnLock: Option<unsafe extern "C" fn(OfxMutexHandle) -> OfxStatus>,
    pub mutexTryLock: Option<unsafe extern "C" fn(OfxMutexHandle) -> OfxStatus>,
}

pub const kOfxMessageFatal: &CStr = c"OfxMessageFatal";
pub const kOfxMessageError: &CStr = c"OfxMessageError";
pub const kOfxMessageWarning: &CStr = c"OfxMessageWarning";
pub const kOfxMessageMessage: &CStr = c"OfxMessageMessage";
pub const kOfxMessageLog: &CStr = c"OfxMessageLog";

pub type OfxMessageFn = unsafe extern "C" fn(
    handle: *mut c_void,
    messageType: *const c_char,
    messageId: *const c_char,
    format: *const c_char,
    ...
) -> OfxStatus;

#[repr(C)]
pub struct OfxMessageSuiteV1 {
    pub message: Option<OfxMessageFn>,
}

#[repr(C)]
pub struct OfxMessageSuiteV2 {
    pub message: Option<OfxMessageFn>,
    pub setPersistentMessage: Option<OfxMessageFn>,
    pub clearPersistentMessage: Option<unsafe extern "C" fn(handle: *mut c_void) -> OfxStatus>,
}

// ---------------------------------------------------------------------------
// Layout checks against the C headers (LP64 / LLP64: 8-byte pointers, 4-byte int).
// ---------------------------------------------------------------------------

#[cfg(target_pointer_width = "64")]
const _: () = {
    use std::mem::{offset_of, size_of};
    const P: usize = size_of::<*const c_void>();
    assert!(size_of::<OfxStatus>() == 4);
    assert!(size_of::<OfxHost>() == 2 * P);
    assert!(offset_of!(OfxHost, fetchSuite) == P);
    // pluginApi, apiVersion (+4 padding), pluginIdentifier, major, minor, setHost, mainEntry.
    assert!(size_of::<OfxPlugin>() == 48);
    assert!(offset_of!(OfxPlugin, apiVersion) == 8);
    assert!(offset_of!(OfxPlugin, pluginIdentifier) == 16);
    assert!(offset_of!(OfxPlugin, pluginVersionMajor) == 24);
    assert!(offset_of!(OfxPlugin, pluginVersionMinor) == 28);
    assert!(offset_of!(OfxPlugin, setHost) == 32);
    assert!(offset_of!(OfxPlugin, mainEntry) == 40);
    assert!(size_of::<OfxRectI>() == 16);
    assert!(size_of::<OfxRectD>() == 32);
    assert!(size_of::<OfxPointD>() == 16);
    assert!(size_of::<OfxPropertySuiteV1>() == 18 * P);
    assert!(offset_of!(OfxPropertySuiteV1, propGetPointer) == 8 * P);
    assert!(offset_of!(OfxPropertySuiteV1, propGetDimension) == 17 * P);
    assert!(size_of::<OfxImageEffectSuiteV1>() == 13 * P);
    assert!(offset_of!(OfxImageEffectSuiteV1, clipGetImage) == 5 * P);
    assert!(offset_of!(OfxImageEffectSuiteV1, abort) == 8 * P);
    assert!(size_of::<OfxParameterSuiteV1>() == 18 * P);
    assert!(offset_of!(OfxParameterSuiteV1, paramGetValueAtTime) == 5 * P);
    assert!(offset_of!(OfxParameterSuiteV1, paramEditEnd) == 17 * P);
    assert!(size_of::<OfxMemorySuiteV1>() == 2 * P);
    assert!(size_of::<OfxMultiThreadSuiteV1>() == 9 * P);
    assert!(size_of::<OfxMessageSuiteV1>() == P);
    assert!(size_of::<OfxMessageSuiteV2>() == 3 * P);
    // `Option<extern fn>` is a nullable pointer, exactly the C function pointer.
    assert!(size_of::<Option<OfxPluginEntryPoint>>() == P);
};
