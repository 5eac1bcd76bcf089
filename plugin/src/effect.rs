//! The image effect itself: describe, instances, and the actions. Safe code over the
//! wrappers of [`crate::host`]; the only host-pointer work here is storing the
//! instance's `Box` in `kOfxPropInstanceData`.

use crate::background::{Background, Learn};
use crate::cache::{Digest, Key, StageCache, StyleCache, StyleId};
use crate::detect::DetectCache;
use crate::ffi::*;
use crate::host::{Clip, Effect, Failure, HostImage, HostResult, Param, Props};
use crate::params::{frame_path, Kind, Values, PARAMS};
use crate::pixels::{self, PixelSource};
use crate::process::{self, Example, Face, Inputs};
use cosmetic::landmarks::{read_landmarks, Landmarks, Origin};
use cosmetic::pipeline::Staged;
use std::ffi::{c_void, CStr, CString};
use std::path::Path;

pub const PLUGIN_ID: &CStr = c"org.cosmetic.CosmeticTransfer";
pub const VERSION: (u32, u32) = (1, 0);
pub const LABEL: &CStr = c"CosmeticTransfer";
pub const GROUPING: &CStr = c"Cosmetic";

pub const CLIP_SOURCE: &CStr = kOfxImageEffectSimpleSourceClipName;
pub const CLIP_BEFORE: &CStr = c"Before";
pub const CLIP_AFTER: &CStr = c"After";
pub const CLIP_MASK: &CStr = c"Mask";
pub const CLIP_OUTPUT: &CStr = kOfxImageEffectOutputClipName;

const DESCRIPTION: &CStr =
    c"Example-based cosmetic transfer (Tong et al. 2007): puts the make-up of an example \
pair (Before = face without, After = the same face with make-up) onto the Source face, per region \
(skin, eyes, lips) with amount, texture and cover. Float RGBA/RGB, scene-linear.";

/// What an action returns when it went through.
pub type ActionResult = HostResult<OfxStatus>;

// ---------------------------------------------------------------------------
// Describe.
// ---------------------------------------------------------------------------

pub fn describe(effect: Effect) -> ActionResult {
    let p = effect.props()?;
    p.set_string(kOfxPropLabel, 0, LABEL)?;
    // Optional properties: tolerate hosts that do not know them.
    let _ = p.set_string(kOfxPropShortLabel, 0, LABEL);
    let _ = p.set_string(kOfxPropLongLabel, 0, LABEL);
    let _ = p.set_string(kOfxPropPluginDescription, 0, DESCRIPTION);
    let _ = p.set_int(kOfxPropVersion, 0, VERSION.0 as i32);
    let _ = p.set_int(kOfxPropVersion, 1, VERSION.1 as i32);
    let _ = p.set_string(kOfxPropVersionLabel, 0, c"1.0");
    p.set_string(kOfxImageEffectPluginPropGrouping, 0, GROUPING)?;
    p.set_strings(
        kOfxImageEffectPropSupportedContexts,
        &[kOfxImageEffectContextGeneral, kOfxImageEffectContextFilter],
    )?;
    p.set_strings(kOfxImageEffectPropSupportedPixelDepths, &[kOfxBitDepthFloat])?;
    p.set_string(kOfxImageEffectPluginRenderThreadSafety, 0, kOfxImageEffectRenderFullySafe)?;
    let _ = p.set_int(kOfxImageEffectPluginPropHostFrameThreading, 0, 0);
    let _ = p.set_int(kOfxImageEffectPluginPropSingleInstance, 0, 0);
    // Render scale is honoured: landmarks are mapped by it (pixels::map_landmarks).
    p.set_int(kOfxImageEffectPropSupportsMultiResolution, 0, 1)?;
    // The transfer (warp, Poisson) is global over the face: no tiles; we still write
    // only the render window a host asks for.
    let _ = p.set_int(kOfxImageEffectPropSupportsTiles, 0, 0);
    let _ = p.set_int(kOfxImageEffectPropTemporalClipAccess, 0, 0);
    let _ = p.set_int(kOfxImageEffectPropSupportsMultipleClipDepths, 0, 0);
    let _ = p.set_int(kOfxImageEffectPropSupportsMultipleClipPARs, 0, 0);
    let _ = p.set_int(kOfxImageEffectPluginPropFieldRenderTwiceAlways, 0, 0);
    Ok(kOfxStatOK)
}

pub fn describe_in_context(effect: Effect, in_args: Option<Props>) -> ActionResult {
    let context = in_args
        .and_then(|a| a.get_string(kOfxImageEffectPropContext, 0).ok())
        .unwrap_or_else(|| "OfxImageEffectContextGeneral".into());
    let general = match context.as_str() {
        "OfxImageEffectContextGeneral" => true,
        "OfxImageEffectContextFilter" => false,
        _ => return Ok(kOfxStatErrUnsupported),
    };
    let rgba_rgb = [kOfxImageComponentRGBA, kOfxImageComponentRGB];
    let clip = |name: &CStr, label: &CStr, optional: bool, mask: bool| -> HostResult<()> {
        let c = effect.define_clip(name)?;
        if mask {
            c.set_strings(
                kOfxImageEffectPropSupportedComponents,
                &[kOfxImageComponentAlpha, kOfxImageComponentRGBA],
            )?;
        } else {
            c.set_strings(kOfxImageEffectPropSupportedComponents, &rgba_rgb)?;
        }
        let _ = c.set_string(kOfxPropLabel, 0, label);
        let _ = c.set_int(kOfxImageClipPropOptional, 0, optional as i32);
        let _ = c.set_int(kOfxImageClipPropIsMask, 0, mask as i32);
        let _ = c.set_int(kOfxImageEffectPropSupportsTiles, 0, 0);
        let _ = c.set_int(kOfxImageEffectPropTemporalClipAccess, 0, 0);
        Ok(())
    };
    clip(CLIP_SOURCE, c"Source (B)", false, false)?;
    if general {
        clip(CLIP_BEFORE, c"Before (A)", false, false)?;
        clip(CLIP_AFTER, c"After (A*)", false, false)?;
    }
    clip(CLIP_MASK, c"Mask", true, true)?;
    clip(CLIP_OUTPUT, c"Output", false, false)?;

    for d in PARAMS {
        let kind = match d.kind {
            Kind::Double { .. } => kOfxParamTypeDouble,
            Kind::Bool { .. } => kOfxParamTypeBoolean,
            Kind::Path { .. } => kOfxParamTypeString,
        };
        let p = effect.define_param(kind, d.id)?;
        p.set_string(kOfxPropLabel, 0, d.label)?;
        let _ = p.set_string(kOfxParamPropHint, 0, d.hint);
        let _ = p.set_string(kOfxParamPropScriptName, 0, d.id);
        match d.kind {
            Kind::Double { default, range, display } => {
                p.set_double(kOfxParamPropDefault, 0, default)?;
                p.set_double(kOfxParamPropMin, 0, range.0)?;
                p.set_double(kOfxParamPropMax, 0, range.1)?;
                p.set_double(kOfxParamPropDisplayMin, 0, display.0)?;
                p.set_double(kOfxParamPropDisplayMax, 0, display.1)?;
                let _ = p.set_double(kOfxParamPropIncrement, 0, 0.01);
                let _ = p.set_int(kOfxParamPropDigits, 0, 3);
                let _ = p.set_string(kOfxParamPropDoubleType, 0, kOfxParamDoubleTypePlain);
                let _ = p.set_int(kOfxParamPropAnimates, 0, 1);
            }
            Kind::Bool { default } => {
                p.set_int(kOfxParamPropDefault, 0, default as i32)?;
                let _ = p.set_int(kOfxParamPropAnimates, 0, 0);
            }
            Kind::Path { must_exist } => {
                let _ = p.set_string(kOfxParamPropDefault, 0, c"");
                let _ = p.set_string(kOfxParamPropStringMode, 0, kOfxParamStringIsFilePath);
                let _ = p.set_int(kOfxParamPropStringFilePathExists, 0, must_exist as i32);
                let _ = p.set_int(kOfxParamPropAnimates, 0, 0);
            }
        }
    }
    Ok(kOfxStatOK)
}

// ---------------------------------------------------------------------------
// Instances.
// ---------------------------------------------------------------------------

/// Per-instance data: the clip and parameter handles, looked up once, and the caches
/// of staged transfers and of the style file. The handles never change after
/// creation; the caches are internally locked ([`crate::cache`]), so concurrent
/// renders share an instance freely.
pub struct Instance {
    pub general: bool,
    source: Clip,
    output: Clip,
    before: Option<Clip>,
    after: Option<Clip>,
    mask: Option<Clip>,
    params: Vec<Param>,
    pub cache: StageCache,
    styles: StyleCache,
    /// Landmarks detected for clips without a landmark file ([`crate::detect`]).
    pub detected: DetectCache,
    /// Texture directions solved ahead of a drag ([`crate::background`]); only for
    /// instances the host created (not the stand-in of [`with_instance`]).
    pub background: Background,
    learn: Learn,
}

// Safety: besides the caches (which are `Sync` themselves) `Instance` holds only host
// handles, which OFX allows any render thread of a FullySafe effect to use, and which
// are never changed after `create`.
unsafe impl Send for Instance {}
// Safety: as for `Send`: shared, read-only use from several render threads.
unsafe impl Sync for Instance {}

impl Instance {
    fn new(effect: Effect) -> HostResult<Instance> {
        let p = effect.props()?;
        let context = p.get_string(kOfxImageEffectPropContext, 0).unwrap_or_default();
        let general = context != "OfxImageEffectContextFilter";
        let opt = |name: &CStr| effect.clip(name).ok();
        let params = PARAMS.iter().map(|d| effect.param(d.id)).collect::<HostResult<Vec<_>>>()?;
        Ok(Instance {
            general,
            source: effect.clip(CLIP_SOURCE)?,
            output: effect.clip(CLIP_OUTPUT)?,
            before: if general { opt(CLIP_BEFORE) } else { None },
            after: if general { opt(CLIP_AFTER) } else { None },
            mask: opt(CLIP_MASK),
            params,
            cache: StageCache::default(),
            styles: StyleCache::default(),
            detected: DetectCache::default(),
            background: Background::default(),
            learn: Learn::Off,
        })
    }

    /// Parameter values at `time`, validated.
    pub fn values(&self, time: f64) -> Values {
        let idx =
            |d: &crate::params::ParamDesc| PARAMS.iter().position(|q| q.id == d.id).map(|i| self.params[i]);
        Values::from_lookup(
            |d| idx(d)?.double_at(time).ok(),
            |d| idx(d)?.bool_at(time).ok(),
            |d| idx(d)?.string_at(time).ok(),
        )
    }
}

pub fn create_instance(effect: Effect) -> ActionResult {
    let mut inst = Box::new(Instance::new(effect)?);
    inst.learn = crate::background::mode();
    // A background (batch) host never drags a slider: no learning, decided once here
    // (a missing property means an interactive host).
    if matches!(inst.learn, Learn::Background) {
        let host = crate::host::suites().ok().and_then(|s| Props::new(s.host_props, s));
        if host.and_then(|p| p.get_int(kOfxImageEffectHostPropIsBackground, 0).ok()) == Some(1) {
            inst.learn = Learn::Off;
        }
    }
    let raw = Box::into_raw(inst);
    if let Err(e) = effect.props().and_then(|p| p.set_pointer(kOfxPropInstanceData, 0, raw as *mut c_void)) {
        // Safety: `raw` came from `Box::into_raw` just above and was not stored.
        drop(unsafe { Box::from_raw(raw) });
        return Err(e);
    }
    Ok(kOfxStatOK)
}

pub fn destroy_instance(effect: Effect) -> ActionResult {
    let p = effect.props()?;
    let raw = p.get_pointer(kOfxPropInstanceData, 0).unwrap_or(std::ptr::null_mut()) as *mut Instance;
    let _ = p.set_pointer(kOfxPropInstanceData, 0, std::ptr::null_mut());
    if !raw.is_null() {
        // Safety: the only non-NULL value we ever store there is a `Box::into_raw` of an
        // `Instance` (create_instance); it is cleared above, so it is freed once. The
        // host calls destroy after every other action on the instance has returned.
        drop(unsafe { Box::from_raw(raw) });
    }
    Ok(kOfxStatOK)
}

/// Runs `f` with the instance data of `effect`. When a host lost it (or never called
/// create), a temporary instance is built from the handles.
pub fn with_instance<R>(effect: Effect, f: impl FnOnce(&Instance) -> HostResult<R>) -> HostResult<R> {
    let raw = effect.props()?.get_pointer(kOfxPropInstanceData, 0).unwrap_or(std::ptr::null_mut())
        as *const Instance;
    if raw.is_null() {
        let tmp = Instance::new(effect)?;
        return f(&tmp);
    }
    // Safety: non-NULL instance data is our `Box<Instance>` (see create_instance),
    // alive until destroy_instance, which the host does not run concurrently with
    // other actions on the same instance; only shared references are made.
    f(unsafe { &*raw })
}

// ---------------------------------------------------------------------------
// Geometry actions.
// ---------------------------------------------------------------------------

fn time_of(args: Option<Props>) -> f64 {
    args.and_then(|a| a.get_double(kOfxPropTime, 0).ok()).filter(|t| t.is_finite()).unwrap_or(0.0)
}

pub fn region_of_definition(
    inst: &Instance,
    in_args: Option<Props>,
    out_args: Option<Props>,
) -> ActionResult {
    let out = out_args.ok_or(Failure::status(kOfxStatErrBadHandle))?;
    let r = inst.source.rod(time_of(in_args))?;
    out.set_doubles(kOfxImageEffectPropRegionOfDefinition, &[r.x1, r.y1, r.x2, r.y2])?;
    Ok(kOfxStatOK)
}

pub fn regions_of_interest(inst: &Instance, in_args: Option<Props>, out_args: Option<Props>) -> ActionResult {
    let out = out_args.ok_or(Failure::status(kOfxStatErrBadHandle))?;
    let time = time_of(in_args);
    let set = |name: &CStr, r: OfxRectD| -> HostResult<()> {
        let prop =
            CString::new(format!("{}{}", kOfxImageClipPropRoI_, name.to_string_lossy())).expect("no NUL");
        out.set_doubles(&prop, &[r.x1, r.y1, r.x2, r.y2])
    };
    // The whole of Source, Before and After: warp and Poisson solve are global.
    let whole = [
        (CLIP_SOURCE, Some(&inst.source)),
        (CLIP_BEFORE, inst.before.as_ref()),
        (CLIP_AFTER, inst.after.as_ref()),
    ];
    for (name, clip) in whole {
        if let Some(clip) = clip.filter(|c| c.connected()) {
            if let Ok(r) = clip.rod(time) {
                set(name, r)?;
            }
        }
    }
    // The mask is only read where we write.
    if let (Some(_), Some(a)) = (&inst.mask, in_args) {
        if let Ok(roi) = a.get_doubles::<4>(kOfxImageEffectPropRegionOfInterest) {
            set(CLIP_MASK, OfxRectD { x1: roi[0], y1: roi[1], x2: roi[2], y2: roi[3] })?;
        }
    }
    Ok(kOfxStatOK)
}

pub fn is_identity(inst: &Instance, in_args: Option<Props>, out_args: Option<Props>) -> ActionResult {
    let time = time_of(in_args);
    if !inst.values(time).is_identity() {
        return Ok(kOfxStatReplyDefault);
    }
    let out = out_args.ok_or(Failure::status(kOfxStatErrBadHandle))?;
    out.set_string(kOfxPropName, 0, CLIP_SOURCE)?;
    let _ = out.set_double(kOfxPropTime, 0, time);
    Ok(kOfxStatOK)
}

// ---------------------------------------------------------------------------
// Render.
// ---------------------------------------------------------------------------

/// What a render returns when the host asked it to stop: nothing to report, and the
/// host throws the frame away.
pub(crate) fn aborted() -> Failure {
    Failure::status(kOfxStatOK)
}

pub fn render(effect: Effect, inst: &Instance, in_args: Option<Props>) -> ActionResult {
    let args = in_args.ok_or(Failure::status(kOfxStatErrBadHandle))?;
    let time = time_of(Some(args));
    let window = args
        .get_ints::<4>(kOfxImageEffectPropRenderWindow)
        .map(|[x1, y1, x2, y2]| OfxRectI { x1, y1, x2, y2 })
        .map_err(|_| Failure::user("the host gave no render window"))?;
    let scale = args
        .get_doubles::<2>(kOfxImageEffectPropRenderScale)
        .ok()
        .filter(|s| s.iter().all(|v| v.is_finite() && *v > 0.0))
        .map(|s| (s[0], s[1]))
        .unwrap_or((1.0, 1.0));
    let values = inst.values(time);
    let abort = || effect.aborted();

    let mut output = inst
        .output
        .image(time)?
        .ok_or_else(|| Failure::user("the host gave no Output image to render into"))?;
    let source = inst.source.image(time)?.ok_or_else(|| {
        Failure::user(format!("connect the Source clip (B, the face to make up): no image at frame {time}"))
    })?;
    if source.components == crate::host::Components::Alpha {
        return Err(Failure::with(
            kOfxStatErrImageFormat,
            "the Source clip must be RGBA or RGB, not alpha only",
        ));
    }
    // No Mask clip: the effect applies everywhere. A connected Mask is 0 outside its
    // image, and a connected Mask without an image is "black and transparent" (spec).
    let masked = inst.mask.as_ref().is_some_and(|m| m.connected());
    let mask = if masked { inst.mask.as_ref().map(|m| m.image(time)).transpose()?.flatten() } else { None };
    // The Mask clip's alpha along a row, into `m` (one value per pixel from `x0`).
    let mask_row = |y: i32, x0: i32, m: &mut Vec<[f32; 4]>, len: usize| {
        m.resize(len, [0.0; 4]);
        match &mask {
            Some(img) => img.rgba_row(y, x0, m),
            None => m.fill([if masked { 0.0 } else { 1.0 }; 4]),
        }
    };

    if values.is_identity() {
        let ok = pixels::write_window(&mut output, window, &abort, |y, x0, px| source.rgba_row(y, x0, px));
        return if ok { Ok(kOfxStatOK) } else { Err(aborted()) };
    }

    let grid = source.bounds;
    let frame = time.round() as i64;
    let example = gather_example(inst, &values, time, frame, scale, &source, &abort)?;
    if abort() {
        return Err(aborted());
    }
    // The staging is cached on a digest of the pixels as the host gave them (no
    // conversion needed to find it), the landmarks and the mode.
    let params = process::core_params(&values);
    let mut digest = Digest::default();
    pixels::digest_image(&mut digest, &source, grid);
    example.digest(&mut digest, grid);
    let staged = inst.cache.get_or_stage(Key::new(digest.finish(), &params), || -> HostResult<Staged> {
        let b = pixels::read_image(&source, grid, &abort).ok_or_else(aborted)?;
        let inputs = Inputs { source: b, example: example.read(grid, &abort)?, params: values.clone() };
        process::stage(&inputs, &params).map_err(|e| Failure::user(format!("frame {frame}: {e}")))
    })?;
    if abort() {
        return Err(aborted());
    }
    let result = staged.finish(&params).map_err(|e| Failure::user(format!("frame {frame}: {e}")))?;
    // The texture sliders' solves at these amounts, ahead of a drag.
    match inst.learn {
        Learn::Off => {}
        Learn::Background => {
            // A sequence render moves on to the next frame, which re-stages: nothing to
            // learn for (a background host was turned to `Off` at create).
            let sequence = args.get_int(kOfxImageEffectPropSequentialRenderStatus, 0).ok() == Some(1);
            if !sequence {
                inst.background.learn_texture_directions(staged.clone(), params.clone());
            }
        }
        Learn::Inline => {
            // A failure costs only the head start, as in the background.
            let _ = staged.learn_texture_directions(&params, &std::sync::atomic::AtomicBool::new(false));
        }
    }
    if result.dimensions() != pixels::rect_size(grid) {
        return Err(Failure::user("internal error: the transfer returned an image of the wrong size"));
    }
    let (w, h) = result.dimensions();
    let premult = source.premultiplied && source.components == crate::host::Components::Rgba;
    let ok = pixels::write_window(&mut output, window, &abort, |y, x0, px| {
        if y < grid.y1 || y >= grid.y2 {
            px.fill([0.0; 4]);
            return;
        }
        let row = (grid.y2 - 1 - y) as usize;
        debug_assert!(row < h);
        let result_row = &result.pixels()[row * w..(row + 1) * w];
        source.rgba_row(y, x0, px);
        let mut m = Vec::new();
        mask_row(y, x0, &mut m, px.len());
        for (i, (p, m)) in px.iter_mut().zip(&m).enumerate() {
            let x = x0 + i as i32;
            *p = if x >= grid.x1 && x < grid.x2 {
                pixels::premult_mask_mix(
                    *p,
                    premult,
                    result_row[(x - grid.x1) as usize],
                    m[3].clamp(0.0, 1.0),
                )
            } else {
                [0.0; 4]
            };
        }
    });
    if ok {
        Ok(kOfxStatOK)
    } else {
        Err(aborted())
    }
}

/// The example of one frame as the host gave it: Before/After images not yet read
/// (reading them is only needed when the staging is not cached), landmarks already
/// mapped into the render's pixel grids.
enum HostExample {
    /// Before/After read on the Source's grid.
    Aligned {
        before: HostImage,
        after: HostImage,
        source_landmarks: Option<Landmarks>,
    },
    Warped {
        before: (HostImage, Landmarks),
        after: (HostImage, Landmarks),
        source_landmarks: Landmarks,
    },
    Styled {
        style: std::sync::Arc<cosmetic::style::Style>,
        id: u64,
        source_landmarks: Landmarks,
    },
}

impl HostExample {
    /// Adds what the staging reads (pixels, landmarks, mode) to `d`.
    fn digest(&self, d: &mut Digest, grid: OfxRectI) {
        match self {
            HostExample::Aligned { before, after, source_landmarks } => {
                d.u64(1);
                pixels::digest_image(d, before, grid);
                pixels::digest_image(d, after, grid);
                d.landmarks(source_landmarks.as_ref());
            }
            HostExample::Warped { before, after, source_landmarks } => {
                d.u64(2);
                for (img, lm) in [before, after] {
                    pixels::digest_image(d, img, img.bounds);
                    d.landmarks(Some(lm));
                }
                d.landmarks(Some(source_landmarks));
            }
            HostExample::Styled { id, source_landmarks, .. } => {
                d.u64(3).u64(*id).landmarks(Some(source_landmarks));
            }
        }
    }

    /// The core's example: Before/After read into core images.
    fn read(&self, grid: OfxRectI, abort: &dyn Fn() -> bool) -> HostResult<Example> {
        let read = |img: &HostImage, grid: OfxRectI| pixels::read_image(img, grid, abort).ok_or_else(aborted);
        Ok(match self {
            HostExample::Aligned { before, after, source_landmarks } => Example::Aligned {
                before: read(before, grid)?,
                after: read(after, grid)?,
                source_landmarks: source_landmarks.clone(),
            },
            HostExample::Warped { before, after, source_landmarks } => Example::Warped {
                before: Face { image: read(&before.0, before.0.bounds)?, landmarks: before.1.clone() },
                after: Face { image: read(&after.0, after.0.bounds)?, landmarks: after.1.clone() },
                source_landmarks: source_landmarks.clone(),
            },
            HostExample::Styled { style, id, source_landmarks } => {
                Example::Styled { style: style.clone(), id: *id, source_landmarks: source_landmarks.clone() }
            }
        })
    }
}

/// The example (Before/After images and landmarks, or the style) for one frame, or a
/// message naming what to fix.
fn gather_example(
    inst: &Instance,
    values: &Values,
    time: f64,
    frame: i64,
    scale: (f64, f64),
    source: &HostImage,
    abort: &dyn Fn() -> bool,
) -> HostResult<HostExample> {
    let source_rod = inst.source.rod(time)?;
    // A clip's landmarks: its file mapped into the image's grid; without a file,
    // detected on the image (already in its grid) when `required`, else none.
    let landmarks_of = |img: &HostImage,
                        rod: OfxRectD,
                        template: &str,
                        what: &str,
                        id: &str,
                        required: bool|
     -> HostResult<Option<Landmarks>> {
        if template.is_empty() && required {
            return inst.detected.landmarks(img, what, id, frame, abort).map(Some);
        }
        let lm = load_landmarks(template, what, id, frame, rod, required)?;
        Ok(lm.map(|l| pixels::map_landmarks(&l, rod, scale, img.bounds)))
    };
    let source_lm = |required: bool| {
        landmarks_of(source, source_rod, &values.source_landmarks, "Source", "sourceLandmarks", required)
    };
    if !values.style_file.is_empty() {
        // A style replaces Before/After (and is the filter context's only example).
        let path = frame_path(&values.style_file, frame);
        let id = StyleId::of(Path::new(&path)).map_err(|e| {
            Failure::user(format!(
                "style file for frame {frame} cannot be read: {path}: {e} (Style File, styleFile)"
            ))
        })?;
        let style = inst
            .styles
            .get_or_read(&id, || cosmetic::style::Style::read(Path::new(&path)))
            .map_err(|e| Failure::user(format!("style file {path} for frame {frame}: {e}")))?;
        let source_landmarks = source_lm(true)?.expect("required");
        return Ok(HostExample::Styled { style, id: id.digest(), source_landmarks });
    }
    if !inst.general {
        return Err(Failure::user(
            "the filter context needs a Style File (styleFile, made with `cosmetic style extract`); none is set",
        ));
    }
    let fetch = |clip: Option<&Clip>, what: &str| -> HostResult<HostImage> {
        let missing = || Failure::user(format!("connect the {what} clip"));
        let c = clip.filter(|c| c.connected()).ok_or_else(missing)?;
        c.image(time)?.ok_or_else(|| Failure::user(format!("the {what} clip has no image at frame {frame}")))
    };
    let before = fetch(inst.before.as_ref(), "Before (A, the example without make-up)")?;
    let after = fetch(inst.after.as_ref(), "After (A*, the example with make-up)")?;
    if values.pre_aligned {
        return Ok(HostExample::Aligned { before, after, source_landmarks: source_lm(false)? });
    }
    let rod_of =
        |clip: Option<&Clip>| HostResult::Ok(clip.map(|c| c.rod(time)).transpose()?.unwrap_or(source_rod));
    let source_landmarks = source_lm(true)?.expect("required");
    let before_rod = rod_of(inst.before.as_ref())?;
    let before_lm =
        landmarks_of(&before, before_rod, &values.before_landmarks, "Before", "beforeLandmarks", true)?
            .expect("required");
    // With detection, After without its own file shares Before's points when it is the
    // same photo size (A and A* are one photo, as `cosmetic transfer` does); otherwise
    // it is detected on its own.
    let after_lm =
        if cfg!(feature = "detect") && values.after_landmarks.is_empty() && after.bounds == before.bounds {
            before_lm.clone()
        } else {
            let rod = rod_of(inst.after.as_ref())?;
            landmarks_of(&after, rod, &values.after_landmarks, "After", "afterLandmarks", true)?
                .expect("required")
        };
    Ok(HostExample::Warped { before: (before, before_lm), after: (after, after_lm), source_landmarks })
}

/// Reads one clip's landmark file for `frame`; `Ok(None)` when not set and not required.
fn load_landmarks(
    template: &str,
    clip: &str,
    param_id: &str,
    frame: i64,
    rod: OfxRectD,
    required: bool,
) -> HostResult<Option<Landmarks>> {
    if template.is_empty() {
        if !required {
            return Ok(None);
        }
        return Err(Failure::user(format!(
            "set {clip} Landmarks ({param_id}): a 68-point .pts/.json file for the {clip} face \
             (#### = frame number), or tick Pre-aligned"
        )));
    }
    let path = frame_path(template, frame);
    let p = Path::new(&path);
    if !p.is_file() {
        return Err(Failure::user(format!(
            "missing {} landmarks for frame {frame}: {path}",
            clip.to_lowercase()
        )));
    }
    let (w, h) = ((rod.x2 - rod.x1).max(0.0) as usize, (rod.y2 - rod.y1).max(0.0) as usize);
    let bounds = (w > 0 && h > 0).then_some((w, h));
    read_landmarks(p, Origin::ZeroBased, bounds)
        .map(Some)
        .map_err(|e| Failure::user(format!("{clip} landmarks for frame {frame}: {e}")))
}
