//! Host-loader tests: the built `cosmetic_ofx` cdylib driven through its C ABI by the
//! fake host in `harness/`, as Nuke or Natron would drive it.

mod harness;

use cosmetic::colour::ColourSpace;
use cosmetic::Image;
use cosmetic_ofx::cache::StageCache;
use cosmetic_ofx::ffi::*;
use cosmetic_ofx::params::{Kind, Values, PARAMS};
use cosmetic_ofx::pixels::premult_mask_mix;
use cosmetic_ofx::process::{process, Example, Inputs};
use harness::*;
use std::ffi::CStr;
use std::sync::atomic::Ordering;
use std::sync::Arc;

/// A NaN with its own payload: outside the render window the bits must stay exactly these.
const SENTINEL: f32 = f32::from_bits(0x7fc0_1234);
/// Source/Before/After bounds: not starting at 0.
const GRID: OfxRectI = OfxRectI { x1: 10, y1: 5, x2: 50, y2: 35 };
/// A render window strictly inside the bounds.
const WINDOW: OfxRectI = OfxRectI { x1: 15, y1: 10, x2: 40, y2: 30 };
/// The Mask covers only the left part of the grid.
const MASK_BOUNDS: OfxRectI = OfxRectI { x1: 10, y1: 5, x2: 30, y2: 35 };

fn rod(r: OfxRectI) -> OfxRectD {
    OfxRectD { x1: r.x1 as f64, y1: r.y1 as f64, x2: r.x2 as f64, y2: r.y2 as f64 }
}

fn rect_args(p: &PropSet, name: &CStr, r: [f64; 4]) {
    p.set(name, r.iter().map(|v| Value::Double(*v)).collect());
}

/// Unpremultiplied source colour and alpha at (x, y).
fn source_pixel(x: i32, y: i32) -> ([f32; 3], f32) {
    let fx = (x - GRID.x1) as f32 / 40.0;
    let fy = (y - GRID.y1) as f32 / 30.0;
    let a = if x < 30 { 1.0 } else { 0.5 };
    ([0.1 + 0.6 * fx, 0.2 + 0.5 * fy, 0.3 + 0.2 * fx * fy], a)
}
fn before_pixel(x: i32, y: i32) -> [f32; 3] {
    let f = ((x * 7 + y * 3) % 11) as f32 / 11.0;
    [0.3 + 0.2 * f, 0.25 + 0.1 * f, 0.2 + 0.05 * f]
}
fn after_pixel(x: i32, y: i32) -> [f32; 3] {
    let b = before_pixel(x, y);
    [b[0] * 1.3, b[1] * 0.8, b[2] * 0.9]
}
fn mask_value(x: i32, y: i32) -> f32 {
    if x < MASK_BOUNDS.x2 {
        0.25 + 0.5 * ((y - GRID.y1) as f32 / 30.0)
    } else {
        0.0
    }
}

/// A loaded, described plugin with one instance in the general context, its clips
/// holding the scene's images (Source premultiplied RGBA, padded rows; Before/After
/// RGBA; Mask alpha-only over part of the frame; Output with a negative row stride,
/// filled with a sentinel).
struct Scene {
    plugin: Plugin,
    desc: Box<EffectObj>,
    inst: Box<EffectObj>,
    output: Arc<Buffer>,
}

impl Scene {
    fn new() -> Scene {
        let plugin = Plugin::load();
        let desc = plugin.described(kOfxImageEffectContextGeneral);
        let inst = EffectObj::instance_of(&desc, kOfxImageEffectContextGeneral);
        let src = Buffer::new(GRID, 4, 3, false, 0.0);
        let before = Buffer::new(GRID, 4, 0, true, 0.0);
        let after = Buffer::new(GRID, 4, 1, false, 0.0);
        let mask = Buffer::new(MASK_BOUNDS, 1, 0, false, 0.0);
        for y in GRID.y1..GRID.y2 {
            for x in GRID.x1..GRID.x2 {
                let (c, a) = source_pixel(x, y);
                src.set(x, y, &[c[0] * a, c[1] * a, c[2] * a, a]);
                let b = before_pixel(x, y);
                before.set(x, y, &[b[0], b[1], b[2], 1.0]);
                let s = after_pixel(x, y);
                after.set(x, y, &[s[0], s[1], s[2], 1.0]);
                if x < MASK_BOUNDS.x2 {
                    mask.set(x, y, &[mask_value(x, y)]);
                }
            }
        }
        let output = Buffer::new(GRID, 4, 5, true, SENTINEL);
        for (name, buf, premult) in [
            ("Source", &src, true),
            ("Before", &before, false),
            ("After", &after, false),
            ("Mask", &mask, false),
        ] {
            let c = inst.clip(name).unwrap();
            c.set_image(None, ClipImage::float(buf.clone(), premult));
            *c.rod.lock().unwrap() = rod(buf.bounds);
        }
        let out = inst.clip("Output").unwrap();
        out.set_image(None, ClipImage::float(output.clone(), true));
        *out.rod.lock().unwrap() = rod(GRID);
        let st = plugin.action(kOfxActionCreateInstance, inst.handle(), std::ptr::null(), std::ptr::null());
        assert_eq!(st, kOfxStatOK);
        inst.set_param("preAligned", Value::Int(1));
        inst.set_param("skinAmount", Value::Double(0.8));
        Scene { plugin, desc, inst, output }
    }

    fn render(&self, time: f64, window: OfxRectI) -> OfxStatus {
        render_instance(&self.plugin, &self.inst, time, window)
    }

    /// A further instance of the scene's effect: the same clip images and regions, the
    /// scene's parameters, created.
    fn another_instance(&self) -> Box<EffectObj> {
        let inst = EffectObj::instance_of(&self.desc, kOfxImageEffectContextGeneral);
        for name in self.inst.clip_names() {
            let from = self.inst.clip(&name).unwrap();
            let to = inst.clip(&name).unwrap();
            *to.rod.lock().unwrap() = *from.rod.lock().unwrap();
            for (k, v) in from.images.lock().unwrap().iter() {
                to.images.lock().unwrap().insert(*k, v.clone());
            }
        }
        let st =
            self.plugin.action(kOfxActionCreateInstance, inst.handle(), std::ptr::null(), std::ptr::null());
        assert_eq!(st, kOfxStatOK);
        inst.set_param("preAligned", Value::Int(1));
        inst.set_param("skinAmount", Value::Double(0.8));
        inst
    }

    /// Destroys an instance made by [`Scene::another_instance`], asserting that every
    /// image it fetched was released.
    fn destroy_instance(&self, inst: Box<EffectObj>) {
        assert_eq!(inst.live_images(), 0, "every fetched image released");
        self.plugin.destroy(&inst);
    }

    fn live_images(&self) -> isize {
        self.inst.live_images()
    }

    fn persistent_message(&self) -> Option<String> {
        messages_for(self.inst.handle()).into_iter().rev().find(|m| m.persistent).map(|m| m.text)
    }

    fn destroy(self) {
        self.plugin.destroy(&self.inst);
    }
}

/// Renders `window` of `inst` at `time` at full scale, as a host's render thread does.
fn render_instance(plugin: &Plugin, inst: &EffectObj, time: f64, window: OfxRectI) -> OfxStatus {
    let args = PropSet::new();
    args.set(kOfxPropTime, vec![Value::Double(time)]);
    args.set(
        kOfxImageEffectPropRenderWindow,
        vec![Value::Int(window.x1), Value::Int(window.y1), Value::Int(window.x2), Value::Int(window.y2)],
    );
    args.set(kOfxImageEffectPropRenderScale, vec![Value::Double(1.0), Value::Double(1.0)]);
    args.set(kOfxImageEffectPropFieldToRender, vec![Value::string("OfxFieldNone")]);
    plugin.action(kOfxImageEffectActionRender, inst.handle(), &*args, std::ptr::null())
}

/// Every pixel of `buf` inside `r`, row by row.
fn pixels_in(buf: &Buffer, r: OfxRectI) -> Vec<Vec<f32>> {
    (r.y1..r.y2).flat_map(|y| (r.x1..r.x2).map(move |x| (x, y))).map(|(x, y)| buf.get(x, y)).collect()
}

/// The output the scene should produce, from the core's `process` on the same
/// inputs built independently here (top-down, unpremultiplied), then the documented
/// premultiply → mask mix.
fn expected(values: &Values) -> impl Fn(i32, i32) -> [f32; 4] {
    let (w, h) = (40usize, 30usize);
    let at = |f: &dyn Fn(i32, i32) -> [f32; 3]| {
        Image::from_fn(w, h, ColourSpace::LinRec709, |c, r| f(GRID.x1 + c as i32, GRID.y2 - 1 - r as i32))
    };
    let mut source = at(&|x, y| source_pixel(x, y).0);
    let alpha = (0..h)
        .flat_map(|r| (0..w).map(move |c| (c, r)))
        .map(|(c, r)| source_pixel(GRID.x1 + c as i32, GRID.y2 - 1 - r as i32).1);
    source.set_alpha(Some(alpha.collect())).unwrap();
    let inputs = Inputs {
        source,
        example: Example::Aligned {
            before: at(&before_pixel),
            after: at(&after_pixel),
            source_landmarks: None,
        },
        params: values.clone(),
    };
    let result = process(&inputs, &StageCache::with_budget(0)).expect("interim transfer on aligned inputs");
    move |x, y| {
        let (c, a) = source_pixel(x, y);
        let src = [c[0] * a, c[1] * a, c[2] * a, a];
        let r = result.get((x - GRID.x1) as usize, (GRID.y2 - 1 - y) as usize);
        premult_mask_mix(src, true, r, mask_value(x, y))
    }
}

fn scene_values() -> Values {
    let mut v = Values::defaults();
    v.pre_aligned = true;
    v.skin.amount = 0.8;
    v
}

fn inside(r: OfxRectI, x: i32, y: i32) -> bool {
    x >= r.x1 && x < r.x2 && y >= r.y1 && y < r.y2
}

/// Checks every pixel of the output buffer: `f` inside the window, the sentinel
/// everywhere else.
fn check_output(out: &Buffer, window: OfxRectI, mut f: impl FnMut(i32, i32) -> [f32; 4]) {
    for y in out.bounds.y1..out.bounds.y2 {
        for x in out.bounds.x1..out.bounds.x2 {
            let got = out.get(x, y);
            if inside(window, x, y) {
                let want = f(x, y);
                for c in 0..4 {
                    assert!(
                        (got[c] - want[c]).abs() <= 1e-6,
                        "pixel ({x},{y}) ch {c}: got {got:?}, want {want:?}"
                    );
                }
            } else {
                assert!(
                    got.iter().all(|v| v.to_bits() == SENTINEL.to_bits()),
                    "pixel ({x},{y}) outside the window was written: {got:?}"
                );
            }
        }
    }
}

#[test]
fn exports_symbols_and_plugin_record() {
    let plugin = Plugin::load();
    let rec = plugin.record();
    // Safety: the record's strings are static C strings in the loaded library.
    let api = unsafe { CStr::from_ptr(rec.pluginApi) };
    assert_eq!(api, c"OfxImageEffectPluginAPI");
    assert_eq!(rec.apiVersion, 1);
    // Safety: as above.
    assert_eq!(unsafe { CStr::from_ptr(rec.pluginIdentifier) }, c"org.cosmetic.CosmeticTransfer");
    assert_eq!((rec.pluginVersionMajor, rec.pluginVersionMinor), (1, 0));
    assert!(rec.setHost.is_some() && rec.mainEntry.is_some());
    plugin.unload();
}

#[test]
fn load_fetches_suites_and_unknown_actions_reply_default() {
    let plugin = Plugin::load();
    let desc = plugin.described(kOfxImageEffectContextGeneral);
    let fetched = fetched_suites().lock().unwrap().clone();
    for s in ["OfxPropertySuite", "OfxImageEffectSuite", "OfxParameterSuite"] {
        assert!(fetched.iter().any(|(n, v)| n == s && *v == 1), "{s} fetched");
    }
    assert!(fetched.iter().any(|(n, v)| n == "OfxMessageSuite" && *v == 2));
    let st = plugin.action(c"OfxActionNobodyKnows", desc.handle(), std::ptr::null(), std::ptr::null());
    assert_eq!(st, kOfxStatReplyDefault);
    // NULL handles and arguments are refused, not dereferenced.
    assert_eq!(
        plugin.action(kOfxActionDescribe, std::ptr::null(), std::ptr::null(), std::ptr::null()),
        kOfxStatErrBadHandle
    );
    let inst = EffectObj::instance_of(&desc, kOfxImageEffectContextGeneral);
    assert_eq!(
        plugin.action(kOfxActionCreateInstance, inst.handle(), std::ptr::null(), std::ptr::null()),
        kOfxStatOK
    );
    let st = plugin.action(kOfxImageEffectActionRender, inst.handle(), std::ptr::null(), std::ptr::null());
    assert_eq!(st, kOfxStatErrBadHandle);
    let st = plugin.action(
        kOfxImageEffectActionGetRegionOfDefinition,
        inst.handle(),
        std::ptr::null(),
        std::ptr::null(),
    );
    assert_eq!(st, kOfxStatErrBadHandle);
    plugin.destroy(&inst);
}

#[test]
fn describe_declares_the_table() {
    let plugin = Plugin::load();
    let desc = plugin.described(kOfxImageEffectContextGeneral);
    let p = &desc.props;
    assert_eq!(p.string("OfxPropLabel", 0).as_deref(), Some("CosmeticTransfer"));
    assert_eq!(p.string("OfxImageEffectPluginPropGrouping", 0).as_deref(), Some("Cosmetic"));
    assert_eq!(
        p.strings("OfxImageEffectPropSupportedContexts"),
        ["OfxImageEffectContextGeneral", "OfxImageEffectContextFilter"]
    );
    assert_eq!(p.strings("OfxImageEffectPropSupportedPixelDepths"), ["OfxBitDepthFloat"]);
    assert_eq!(
        p.string("OfxImageEffectPluginRenderThreadSafety", 0).as_deref(),
        Some("OfxImageEffectRenderFullySafe")
    );
    assert_eq!(p.int("OfxImageEffectPropSupportsMultiResolution", 0), Some(1));
    assert_eq!(p.int("OfxPropVersion", 0), Some(1));
    assert_eq!(p.int("OfxPropVersion", 1), Some(0));

    assert_eq!(desc.clip_names(), ["Source", "Before", "After", "Mask", "Output"]);
    let mask = desc.clip("Mask").unwrap();
    assert_eq!(mask.props.int("OfxImageClipPropOptional", 0), Some(1));
    assert_eq!(mask.props.int("OfxImageClipPropIsMask", 0), Some(1));
    assert_eq!(
        desc.clip("Source").unwrap().props.strings("OfxImageEffectPropSupportedComponents"),
        ["OfxImageComponentRGBA", "OfxImageComponentRGB"]
    );

    let ids: Vec<String> = PARAMS.iter().map(|d| d.id.to_string_lossy().into_owned()).collect();
    assert_eq!(desc.param_names(), ids);
    for d in PARAMS {
        let id = d.id.to_str().unwrap();
        let q = desc.param(id).unwrap();
        assert_eq!(q.props.string("OfxPropLabel", 0).as_deref(), d.label.to_str().ok(), "{id}");
        assert_eq!(q.props.string("OfxParamPropHint", 0).as_deref(), d.hint.to_str().ok(), "{id}");
        assert_eq!(q.props.string("OfxParamPropScriptName", 0).as_deref(), Some(id));
        match d.kind {
            Kind::Double { default, range, display } => {
                assert_eq!(q.kind, "OfxParamTypeDouble");
                assert_eq!(q.props.double("OfxParamPropDefault", 0), Some(default), "{id}");
                assert_eq!(q.props.double("OfxParamPropMin", 0), Some(range.0), "{id}");
                assert_eq!(q.props.double("OfxParamPropMax", 0), Some(range.1), "{id}");
                assert_eq!(q.props.double("OfxParamPropDisplayMin", 0), Some(display.0), "{id}");
                assert_eq!(q.props.double("OfxParamPropDisplayMax", 0), Some(display.1), "{id}");
            }
            Kind::Bool { default } => {
                assert_eq!(q.kind, "OfxParamTypeBoolean");
                assert_eq!(q.props.int("OfxParamPropDefault", 0), Some(default as i32));
            }
            Kind::Path { .. } => {
                assert_eq!(q.kind, "OfxParamTypeString");
                assert_eq!(
                    q.props.string("OfxParamPropStringMode", 0).as_deref(),
                    Some("OfxParamStringIsFilePath")
                );
            }
        }
    }
    // β has a display range narrower than its range (hosts clamp to the range).
    let t = desc.param("skinTexture").unwrap();
    assert_eq!(
        (t.props.double("OfxParamPropMax", 0), t.props.double("OfxParamPropDisplayMax", 0)),
        (Some(2.0), Some(1.5))
    );

    // Filter context: no Before/After clips.
    let filter = EffectObj::new();
    assert_eq!(
        plugin.action(kOfxActionDescribe, filter.handle(), std::ptr::null(), std::ptr::null()),
        kOfxStatOK
    );
    let args = PropSet::new();
    args.set(kOfxImageEffectPropContext, vec![Value::s(kOfxImageEffectContextFilter)]);
    let st = plugin.action(kOfxImageEffectActionDescribeInContext, filter.handle(), &*args, std::ptr::null());
    assert_eq!(st, kOfxStatOK);
    assert_eq!(filter.clip_names(), ["Source", "Mask", "Output"]);
}

#[test]
fn full_lifecycle_render_writes_only_the_window() {
    let scene = Scene::new();
    let (plugin, inst) = (&scene.plugin, &scene.inst);

    // Region of definition = Source's.
    let args = PropSet::new();
    args.set(kOfxPropTime, vec![Value::Double(1001.0)]);
    args.set(kOfxImageEffectPropRenderScale, vec![Value::Double(1.0), Value::Double(1.0)]);
    let out = PropSet::new();
    let st = plugin.action(kOfxImageEffectActionGetRegionOfDefinition, inst.handle(), &*args, &*out);
    assert_eq!(st, kOfxStatOK);
    assert_eq!(out.doubles("OfxImageEffectPropRegionOfDefinition"), [10.0, 5.0, 50.0, 35.0]);

    // Regions of interest: whole Before/After/Source, the Mask only where asked.
    rect_args(&args, kOfxImageEffectPropRegionOfInterest, [15.0, 10.0, 40.0, 30.0]);
    let out = PropSet::new();
    let st = plugin.action(kOfxImageEffectActionGetRegionsOfInterest, inst.handle(), &*args, &*out);
    assert_eq!(st, kOfxStatOK);
    for clip in ["Source", "Before", "After"] {
        assert_eq!(out.doubles(&format!("OfxImageClipPropRoI_{clip}")), [10.0, 5.0, 50.0, 35.0], "{clip}");
    }
    assert_eq!(out.doubles("OfxImageClipPropRoI_Mask"), [15.0, 10.0, 40.0, 30.0]);

    // Not an identity while an amount is non-zero.
    let out = PropSet::new();
    assert_eq!(
        plugin.action(kOfxImageEffectActionIsIdentity, inst.handle(), &*args, &*out),
        kOfxStatReplyDefault
    );

    // Render: negative row stride on the Output, padded rows on the inputs, bounds not
    // starting at 0, a window smaller than the bounds.
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatOK);
    assert_eq!(scene.persistent_message(), None);
    check_output(&scene.output, WINDOW, expected(&scene_values()));
    // The transfer did something inside the mask, and nothing where the mask is 0.
    let (c, a) = source_pixel(20, 20);
    assert!((scene.output.get(20, 20)[0] - c[0] * a).abs() > 1e-3, "the effect changed the masked area");
    let (c, a) = source_pixel(35, 20);
    assert_eq!(scene.output.get(35, 20), [c[0] * a, c[1] * a, c[2] * a, a], "mask 0 keeps Source");
    assert_eq!(scene.live_images(), 0, "every fetched image released");
    let fetched: usize = ["Source", "Before", "After", "Mask", "Output"]
        .iter()
        .map(|n| inst.clip(n).unwrap().fetched.load(Ordering::SeqCst))
        .sum();
    assert_eq!(fetched, 5);

    // All amounts 0: identity to Source, and a render copies Source into the window.
    for p in ["skinAmount", "eyesAmount", "lipsAmount"] {
        inst.set_param(p, Value::Double(0.0));
    }
    let out = PropSet::new();
    assert_eq!(plugin.action(kOfxImageEffectActionIsIdentity, inst.handle(), &*args, &*out), kOfxStatOK);
    assert_eq!(out.string("OfxPropName", 0).as_deref(), Some("Source"));
    scene.output.fill(SENTINEL);
    let small = OfxRectI { x1: 11, y1: 6, x2: 13, y2: 34 };
    assert_eq!(scene.render(1001.0, small), kOfxStatOK);
    check_output(&scene.output, small, |x, y| {
        let (c, a) = source_pixel(x, y);
        [c[0] * a, c[1] * a, c[2] * a, a]
    });
    assert_eq!(scene.live_images(), 0);

    // Destroy clears the instance data; unload ends the session.
    let inst_ptr = inst.handle();
    let Scene { plugin, inst, .. } = scene;
    assert_eq!(
        plugin.action(kOfxActionDestroyInstance, inst_ptr, std::ptr::null(), std::ptr::null()),
        kOfxStatOK
    );
    assert_eq!(inst.props.get("OfxPropInstanceData"), Some(vec![Value::Ptr(0)]));
    plugin.unload();
}

#[test]
fn missing_before_clip_is_an_error_with_a_message() {
    let scene = Scene::new();
    scene.inst.clip("Before").unwrap().set_connected(false);
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatFailed);
    let msg = scene.persistent_message().expect("a persistent message");
    assert!(msg.contains("Before"), "{msg}");
    assert_eq!(scene.live_images(), 0, "images released on the error path");
    assert!(scene.output.get(20, 20).iter().all(|v| v.to_bits() == SENTINEL.to_bits()));

    // Reconnected: renders, and the message is cleared.
    scene.inst.clip("Before").unwrap().set_connected(true);
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatOK);
    assert_eq!(scene.persistent_message(), None);
    scene.destroy();
}

#[test]
fn missing_landmarks_name_the_frame_and_path() {
    let scene = Scene::new();
    scene.inst.set_param("preAligned", Value::Int(0));
    assert_eq!(scene.render(1004.0, WINDOW), kOfxStatFailed);
    let msg = scene.persistent_message().unwrap();
    assert!(msg.contains("Source Landmarks") && msg.contains("sourceLandmarks"), "{msg}");

    let dir = temp_dir("lm");
    let template = dir.0.join("face.####.pts");
    scene.inst.set_param("sourceLandmarks", Value::string(template.to_str().unwrap()));
    assert_eq!(scene.render(1004.0, WINDOW), kOfxStatFailed);
    let want = format!("missing source landmarks for frame 1004: {}", dir.0.join("face.1004.pts").display());
    assert_eq!(scene.persistent_message().as_deref(), Some(want.as_str()));
    assert_eq!(scene.live_images(), 0);
    scene.destroy();
}

#[test]
fn unsupported_depth_is_refused_with_a_message() {
    let scene = Scene::new();
    let src = scene.inst.clip("Source").unwrap();
    let mut img = src.images.lock().unwrap().get(&None).unwrap().clone();
    img.depth = kOfxBitDepthByte.to_owned();
    src.set_image(None, img);
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatErrImageFormat);
    let msg = scene.persistent_message().unwrap();
    assert!(msg.contains("32-bit float") && msg.contains("OfxBitDepthByte"), "{msg}");
    assert_eq!(scene.live_images(), 0);
    scene.destroy();
}

#[test]
fn missing_optional_host_properties_are_tolerated() {
    let scene = Scene::new();
    // A sparse host: no "connected" flags, no render scale, no field.
    for n in scene.inst.clip_names() {
        scene.inst.clip(&n).unwrap().props.remove("OfxImageClipPropConnected");
    }
    let args = PropSet::new();
    args.set(kOfxPropTime, vec![Value::Double(1001.0)]);
    args.set(
        kOfxImageEffectPropRenderWindow,
        vec![Value::Int(WINDOW.x1), Value::Int(WINDOW.y1), Value::Int(WINDOW.x2), Value::Int(WINDOW.y2)],
    );
    let st = scene.plugin.action(kOfxImageEffectActionRender, scene.inst.handle(), &*args, std::ptr::null());
    assert_eq!(st, kOfxStatOK, "{:?}", scene.persistent_message());
    check_output(&scene.output, WINDOW, expected(&scene_values()));
    // RoD without a time.
    let out = PropSet::new();
    let st = scene.plugin.action(
        kOfxImageEffectActionGetRegionOfDefinition,
        scene.inst.handle(),
        &*PropSet::new(),
        &*out,
    );
    assert_eq!(st, kOfxStatOK);
    // A Mask clip that says it is connected but has no image is black (spec: "assume
    // black and transparent"), so the output is Source.
    scene.inst.clip("Mask").unwrap().props.set(c"HarnessNoImage", vec![Value::Int(1)]);
    scene.output.fill(SENTINEL);
    let st = scene.plugin.action(kOfxImageEffectActionRender, scene.inst.handle(), &*args, std::ptr::null());
    assert_eq!(st, kOfxStatOK);
    check_output(&scene.output, WINDOW, |x, y| {
        let (c, a) = source_pixel(x, y);
        [c[0] * a, c[1] * a, c[2] * a, a]
    });
    // Disconnected Mask: the effect applies everywhere, so the right half changes too.
    scene.inst.clip("Mask").unwrap().set_connected(false);
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatOK);
    let (c, a) = source_pixel(35, 20);
    assert!((scene.output.get(35, 20)[0] - c[0] * a).abs() > 1e-4);
    assert_eq!(scene.live_images(), 0);
    scene.destroy();
}

#[test]
fn absurd_image_sizes_fail_with_a_message() {
    let scene = Scene::new();
    let src = scene.inst.clip("Source").unwrap();
    let mut img = src.images.lock().unwrap().get(&None).unwrap().clone();
    img.claimed_bounds = Some(OfxRectI { x1: -100_000, y1: -100_000, x2: 100_000, y2: 100_000 });
    src.set_image(None, img);
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatErrMemory);
    let msg = scene.persistent_message().unwrap();
    assert!(msg.contains("200000x200000"), "{msg}");
    assert_eq!(scene.live_images(), 0);
    scene.destroy();
}

#[test]
fn panics_never_escape_into_the_host() {
    if !cfg!(debug_assertions) || std::env::var_os("COSMETIC_OFX_PLUGIN").is_some() {
        eprintln!("the panic hook exists in debug builds of the plugin only; skipped");
        return;
    }
    let scene = Scene::new();
    scene.inst.props.set(c"CosmeticDebugPanicAction", vec![Value::s(kOfxImageEffectActionRender)]);
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatFailed);
    let msg = scene.persistent_message().unwrap();
    assert!(msg.contains("internal error"), "{msg}");
    assert_eq!(scene.live_images(), 0);
    // The plugin keeps working after a caught panic.
    scene.inst.props.set(c"CosmeticDebugPanicAction", vec![Value::string("none")]);
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatOK);
    check_output(&scene.output, WINDOW, expected(&scene_values()));
    scene.destroy();
}

#[test]
fn concurrent_renders_match_single_threaded() {
    let scene = Scene::new();
    let second = scene.another_instance();
    let instances = [&scene.inst, &second];

    // Reference: one thread, the whole frame.
    let full = GRID;
    assert_eq!(scene.render(1001.0, full), kOfxStatOK);
    let reference = pixels_in(&scene.output, full);

    // Eight threads on one instance at once (they share its cache: one of them stages
    // the frame, the others wait and reuse it) and two on a second instance, each into
    // its own output buffer (by time).
    let which = |t: usize| instances[(t >= 8) as usize];
    let outputs: Vec<Arc<Buffer>> = (0..10).map(|_| Buffer::new(GRID, 4, 2, true, SENTINEL)).collect();
    for (t, buf) in outputs.iter().enumerate() {
        which(t)
            .clip("Output")
            .unwrap()
            .set_image(Some(2000.0 + t as f64), ClipImage::float(buf.clone(), true));
    }
    let plugin = &scene.plugin;
    std::thread::scope(|s| {
        for t in 0..10 {
            let inst = which(t);
            s.spawn(move || {
                for _ in 0..3 {
                    assert_eq!(render_instance(plugin, inst, 2000.0 + t as f64, full), kOfxStatOK);
                }
            });
        }
    });
    for (t, buf) in outputs.iter().enumerate() {
        assert!(pixels_in(buf, full) == reference, "thread {t} differs from the single-threaded render");
    }
    assert_eq!(scene.live_images(), 0);
    scene.destroy_instance(second);
    scene.destroy();
}

/// Frames of the load test: `$COSMETIC_LOAD_FRAMES`, default 50 (issue 7 "Load").
fn load_frames() -> usize {
    std::env::var("COSMETIC_LOAD_FRAMES").ok().and_then(|v| v.trim().parse().ok()).unwrap_or(50)
}

/// Load (issue 7): 8 instances × 8 threads × 50 frames of the scene through the
/// loaded binary. Every frame has its own Source (the scene's, brightened per frame),
/// so every instance stages every frame, its eight threads sharing that staging; each
/// thread renders every frame into its own output buffer (the time says which thread
/// and frame) and checks it against the single-threaded render of that frame. At the
/// end every fetched image is released and every instance destroyed, so under
/// `valgrind --leak-check=full` whatever is still allocated is a leak. Heavy, and
/// meant for valgrind (fuzz/README.md "Load"): ignored; `COSMETIC_LOAD_FRAMES=10`
/// gives the short run whose leak totals the 50-frame run's are compared with.
#[test]
#[ignore = "load test, run under valgrind: see fuzz/README.md"]
fn load_8_instances_8_threads_50_frames() {
    const INSTANCES: usize = 8;
    const THREADS: usize = 8;
    let frames = load_frames();
    let time = |frame: usize, thread: usize| 10_000.0 + (frame * THREADS + thread) as f64;
    let scene = Scene::new();
    let sources: Vec<Arc<Buffer>> = (0..frames)
        .map(|f| {
            let gain = 1.0 + 0.01 * f as f32;
            let src = Buffer::new(GRID, 4, 3, false, 0.0);
            for y in GRID.y1..GRID.y2 {
                for x in GRID.x1..GRID.x2 {
                    let (c, a) = source_pixel(x, y);
                    src.set(x, y, &[c[0] * gain * a, c[1] * gain * a, c[2] * gain * a, a]);
                }
            }
            src
        })
        .collect();
    // Reference of every frame: the scene's own instance, one thread.
    let reference: Vec<Vec<Vec<f32>>> = sources
        .iter()
        .enumerate()
        .map(|(f, src)| {
            let t = 1.0 + f as f64;
            scene.inst.clip("Source").unwrap().set_image(Some(t), ClipImage::float(src.clone(), true));
            assert_eq!(scene.render(t, GRID), kOfxStatOK, "{:?}", scene.persistent_message());
            pixels_in(&scene.output, GRID)
        })
        .collect();
    let instances: Vec<Box<EffectObj>> = (0..INSTANCES).map(|_| scene.another_instance()).collect();
    let outputs: Vec<Vec<Arc<Buffer>>> = instances
        .iter()
        .map(|inst| {
            (0..THREADS)
                .map(|t| {
                    let out = Buffer::new(GRID, 4, 2, true, SENTINEL);
                    for (f, src) in sources.iter().enumerate() {
                        inst.clip("Source")
                            .unwrap()
                            .set_image(Some(time(f, t)), ClipImage::float(src.clone(), true));
                        inst.clip("Output")
                            .unwrap()
                            .set_image(Some(time(f, t)), ClipImage::float(out.clone(), true));
                    }
                    out
                })
                .collect()
        })
        .collect();
    let plugin = &scene.plugin;
    std::thread::scope(|s| {
        for (inst, outs) in instances.iter().zip(&outputs) {
            for (t, out) in outs.iter().enumerate() {
                let reference = &reference;
                s.spawn(move || {
                    for (f, want) in reference.iter().enumerate() {
                        assert_eq!(render_instance(plugin, inst, time(f, t), GRID), kOfxStatOK);
                        assert!(pixels_in(out, GRID) == *want, "thread {t}, frame {f} differs");
                    }
                });
            }
        }
    });
    eprintln!("rendered {INSTANCES} instances x {THREADS} threads x {frames} frames");
    for inst in instances {
        scene.destroy_instance(inst);
    }
    assert_eq!(scene.live_images(), 0);
    scene.destroy();
}

#[test]
fn abort_stops_the_render_and_releases_images() {
    let scene = Scene::new();
    scene.inst.abort.store(true, Ordering::SeqCst);
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatOK);
    assert!(
        scene.output.get(20, 20).iter().all(|v| v.to_bits() == SENTINEL.to_bits()),
        "nothing written after abort"
    );
    assert_eq!(scene.live_images(), 0);
    assert_eq!(scene.persistent_message(), None);
    scene.inst.abort.store(false, Ordering::SeqCst);
    scene.destroy();
}

#[test]
fn missing_style_file_names_the_path() {
    let scene = Scene::new();
    scene.inst.set_param("styleFile", Value::string("/styles/red.style.exr"));
    assert_eq!(scene.render(1001.0, WINDOW), kOfxStatFailed);
    let msg = scene.persistent_message().unwrap();
    assert!(msg.contains("/styles/red.style.exr") && msg.contains("Style File"), "{msg}");
    scene.destroy();
}

#[test]
fn rgb_source_and_render_scale_are_accepted() {
    let scene = Scene::new();
    // An RGB Source (no alpha: alpha 1, nothing to unpremultiply) at half render scale.
    let rgb = Buffer::new(GRID, 3, 1, true, 0.0);
    for y in GRID.y1..GRID.y2 {
        for x in GRID.x1..GRID.x2 {
            let (c, _) = source_pixel(x, y);
            rgb.set(x, y, &c);
        }
    }
    scene.inst.clip("Source").unwrap().set_image(None, ClipImage::float(rgb, false));
    let args = PropSet::new();
    args.set(kOfxPropTime, vec![Value::Double(1.0)]);
    args.set(
        kOfxImageEffectPropRenderWindow,
        vec![Value::Int(10), Value::Int(5), Value::Int(50), Value::Int(35)],
    );
    args.set(kOfxImageEffectPropRenderScale, vec![Value::Double(0.5), Value::Double(0.5)]);
    let st = scene.plugin.action(kOfxImageEffectActionRender, scene.inst.handle(), &*args, std::ptr::null());
    assert_eq!(st, kOfxStatOK, "{:?}", scene.persistent_message());
    // Where the mask is 0 the output is the RGB source with alpha 1.
    let (c, _) = source_pixel(45, 12);
    assert_eq!(scene.output.get(45, 12), [c[0], c[1], c[2], 1.0]);
    assert_eq!(scene.live_images(), 0);
    scene.destroy();
}

/// Reads a test face (PNG, sRGB) as scene-linear with its landmarks.
fn test_face(name: &str) -> (Image, cosmetic::landmarks::Landmarks, std::path::PathBuf) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data");
    let img = cosmetic::io::read_image(&dir.join(format!("{name}.png")), &Default::default()).unwrap();
    let img = cosmetic::colour::converted(&img, ColourSpace::LinRec709);
    let pts = dir.join(format!("{name}.pts"));
    let lm = cosmetic::landmarks::read_landmarks(&pts, cosmetic::landmarks::Origin::ZeroBased, None).unwrap();
    (img, lm, pts)
}

/// An OFX buffer (bounds from (x0, y0)) holding a top-down core image as RGBA, alpha 1.
fn buffer_of(img: &Image, x0: i32, y0: i32, flip: bool) -> Arc<Buffer> {
    let (w, h) = (img.width() as i32, img.height() as i32);
    let b = Buffer::new(OfxRectI { x1: x0, y1: y0, x2: x0 + w, y2: y0 + h }, 4, 2, flip, 0.0);
    for r in 0..h {
        for c in 0..w {
            let p = img.get(c as usize, r as usize);
            b.set(x0 + c, y0 + h - 1 - r, &[p[0], p[1], p[2], 1.0]);
        }
    }
    b
}

#[test]
fn landmark_driven_transfer_through_the_host() {
    let (b_img, b_lm, b_pts) = test_face("eileen_collins_nasa");
    let (a_img, a_lm, a_pts) = test_face("obama_official_2012");
    let a_star = cosmetic::synth::paint(&a_img, &a_lm, &cosmetic::synth::Look::EVENING).unwrap();

    let plugin = Plugin::load();
    let desc = plugin.described(kOfxImageEffectContextGeneral);
    let inst = EffectObj::instance_of(&desc, kOfxImageEffectContextGeneral);
    // The Source plate's frame starts at (100, 50); the examples at the origin.
    let (bw, bh) = (b_img.width() as i32, b_img.height() as i32);
    let src = buffer_of(&b_img, 100, 50, false);
    let out = Buffer::new(src.bounds, 4, 0, true, SENTINEL);
    for (name, buf) in [
        ("Source", &src),
        ("Before", &buffer_of(&a_img, 0, 0, true)),
        ("After", &buffer_of(&a_star, 0, 0, false)),
    ] {
        let c = inst.clip(name).unwrap();
        c.set_image(None, ClipImage::float(buf.clone(), false));
        *c.rod.lock().unwrap() = rod(buf.bounds);
    }
    inst.clip("Mask").unwrap().set_connected(false);
    inst.clip("Output").unwrap().set_image(None, ClipImage::float(out.clone(), false));
    assert_eq!(
        plugin.action(kOfxActionCreateInstance, inst.handle(), std::ptr::null(), std::ptr::null()),
        kOfxStatOK
    );

    // Per-frame landmark files: `####` for Source and After, `%04d` for Before.
    let dir = temp_dir("faces");
    std::fs::copy(&b_pts, dir.0.join("source.1007.pts")).unwrap();
    std::fs::copy(&a_pts, dir.0.join("before.1007.pts")).unwrap();
    std::fs::copy(&a_pts, dir.0.join("after.1007.pts")).unwrap();
    let p = |f: &str| Value::string(dir.0.join(f).to_str().unwrap());
    inst.set_param("sourceLandmarks", p("source.####.pts"));
    inst.set_param("beforeLandmarks", p("before.%04d.pts"));
    inst.set_param("afterLandmarks", p("after.####.pts"));

    let args = PropSet::new();
    args.set(kOfxPropTime, vec![Value::Double(1007.0)]);
    let win = OfxRectI { x1: 100, y1: 50 + bh / 4, x2: 100 + bw, y2: 50 + bh / 2 };
    args.set(
        kOfxImageEffectPropRenderWindow,
        vec![Value::Int(win.x1), Value::Int(win.y1), Value::Int(win.x2), Value::Int(win.y2)],
    );
    args.set(kOfxImageEffectPropRenderScale, vec![Value::Double(1.0), Value::Double(1.0)]);
    let st = plugin.action(kOfxImageEffectActionRender, inst.handle(), &*args, std::ptr::null());
    let msg = messages_for(inst.handle()).into_iter().rev().find(|m| m.persistent).map(|m| m.text);
    assert_eq!(st, kOfxStatOK, "{msg:?}");

    // The same transfer in-process, on the same pixels and landmarks (the Source's
    // frame starts at its RoD, so landmarks map unchanged).
    let mut values = Values::defaults();
    values.source_landmarks = "set".into();
    let a_face = cosmetic_ofx::process::Face { image: a_img.clone(), landmarks: a_lm.clone() };
    let as_face = cosmetic_ofx::process::Face { image: a_star.clone(), landmarks: a_lm.clone() };
    let want = process(
        &Inputs {
            source: b_img.clone(),
            example: Example::Warped { before: a_face, after: as_face, source_landmarks: b_lm.clone() },
            params: values,
        },
        &StageCache::with_budget(0),
    )
    .unwrap();
    let mut changed = 0;
    check_output(&out, win, |x, y| {
        let (c, r) = ((x - 100) as usize, (50 + bh - 1 - y) as usize);
        let w = want.get(c, r);
        if (w[0] - b_img.get(c, r)[0]).abs() > 1e-3 {
            changed += 1;
        }
        [w[0], w[1], w[2], 1.0]
    });
    assert!(changed > 100, "the make-up changed the face ({changed} pixels)");
    assert_eq!(inst.live_images(), 0);
    plugin.destroy(&inst);
}

/// 2×2 box downsampling (odd last rows/columns dropped): the image a host hands over
/// at render scale ½.
fn half(img: &Image) -> Image {
    let (w, h) = (img.width() / 2, img.height() / 2);
    Image::from_fn(w, h, img.space, |x, y| {
        let mut s = [0.0f32; 3];
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let p = img.get(2 * x + dx, 2 * y + dy);
            for c in 0..3 {
                s[c] += p[c] / 4.0;
            }
        }
        s
    })
}

#[test]
fn render_scale_maps_landmarks_into_the_scaled_grid() {
    let (b_img, b_lm, b_pts) = test_face("eileen_collins_nasa");
    let (a_img, a_lm, a_pts) = test_face("obama_official_2012");
    let a_star = cosmetic::synth::paint(&a_img, &a_lm, &cosmetic::synth::Look::EVENING).unwrap();
    let (b_half, a_half, as_half) = (half(&b_img), half(&a_img), half(&a_star));

    let plugin = Plugin::load();
    let desc = plugin.described(kOfxImageEffectContextGeneral);
    let inst = EffectObj::instance_of(&desc, kOfxImageEffectContextGeneral);
    // Full-resolution frames: Source at (100, 50), examples at the origin; the images
    // are at scale ½, so their bounds are the frames halved.
    let src_rod =
        OfxRectD { x1: 100.0, y1: 50.0, x2: 100.0 + b_img.width() as f64, y2: 50.0 + b_img.height() as f64 };
    let (bx, by) = (50, 25 + (b_img.height() as i32 / 2 - b_half.height() as i32));
    let src = buffer_of(&b_half, bx, by, true);
    assert_eq!(src.bounds.y2 as f64, src_rod.y2 / 2.0, "top edges line up");
    let out = Buffer::new(src.bounds, 4, 0, false, SENTINEL);
    let a_rod = OfxRectD { x1: 0.0, y1: 0.0, x2: a_img.width() as f64, y2: a_img.height() as f64 };
    let a_y0 = a_img.height() as i32 / 2 - a_half.height() as i32;
    for (name, buf, r) in [
        ("Source", src.clone(), src_rod),
        ("Before", buffer_of(&a_half, 0, a_y0, false), a_rod),
        ("After", buffer_of(&as_half, 0, a_y0, true), a_rod),
    ] {
        let c = inst.clip(name).unwrap();
        c.set_image(None, ClipImage::float(buf, false));
        *c.rod.lock().unwrap() = r;
    }
    inst.clip("Mask").unwrap().set_connected(false);
    inst.clip("Output").unwrap().set_image(None, ClipImage::float(out.clone(), false));
    assert_eq!(
        plugin.action(kOfxActionCreateInstance, inst.handle(), std::ptr::null(), std::ptr::null()),
        kOfxStatOK
    );
    let p = |f: &std::path::Path| Value::string(f.to_str().unwrap());
    inst.set_param("sourceLandmarks", p(&b_pts));
    inst.set_param("beforeLandmarks", p(&a_pts));
    inst.set_param("afterLandmarks", p(&a_pts));

    let args = PropSet::new();
    args.set(kOfxPropTime, vec![Value::Double(1.0)]);
    let win = out.bounds;
    args.set(
        kOfxImageEffectPropRenderWindow,
        vec![Value::Int(win.x1), Value::Int(win.y1), Value::Int(win.x2), Value::Int(win.y2)],
    );
    args.set(kOfxImageEffectPropRenderScale, vec![Value::Double(0.5), Value::Double(0.5)]);
    let st = plugin.action(kOfxImageEffectActionRender, inst.handle(), &*args, std::ptr::null());
    let msg = messages_for(inst.handle()).into_iter().rev().find(|m| m.persistent).map(|m| m.text);
    assert_eq!(st, kOfxStatOK, "{msg:?}");

    // Independent oracle: at scale ½ a full-resolution pixel centre l lands on
    // ½·l − ¼ in the half-resolution grid (both frames' top-left corners map to the
    // grids' top-left corners here).
    let scaled = |lm: &cosmetic::landmarks::Landmarks| lm.map(|q| q * 0.5 - glam::Vec2::splat(0.25));
    let face = |image: &Image| cosmetic_ofx::process::Face { image: image.clone(), landmarks: scaled(&a_lm) };
    let mut values = Values::defaults();
    values.source_landmarks = "set".into();
    let want = process(
        &Inputs {
            source: b_half.clone(),
            example: Example::Warped {
                before: face(&a_half),
                after: face(&as_half),
                source_landmarks: scaled(&b_lm),
            },
            params: values,
        },
        &StageCache::with_budget(0),
    )
    .unwrap();
    let top = src.bounds.y2;
    check_output(&out, win, |x, y| {
        let w = want.get((x - bx) as usize, (top - 1 - y) as usize);
        [w[0], w[1], w[2], 1.0]
    });
    plugin.destroy(&inst);
}

#[test]
fn filter_context_asks_for_a_style_file_and_unknown_contexts_are_refused() {
    let plugin = Plugin::load();
    let desc = plugin.described(kOfxImageEffectContextFilter);
    assert_eq!(desc.clip_names(), ["Source", "Mask", "Output"]);
    let inst = EffectObj::instance_of(&desc, kOfxImageEffectContextFilter);
    let src = Buffer::new(GRID, 4, 0, false, 0.5);
    inst.clip("Source").unwrap().set_image(None, ClipImage::float(src, false));
    inst.clip("Output")
        .unwrap()
        .set_image(None, ClipImage::float(Buffer::new(GRID, 4, 0, false, SENTINEL), false));
    inst.clip("Mask").unwrap().set_connected(false);
    assert_eq!(
        plugin.action(kOfxActionCreateInstance, inst.handle(), std::ptr::null(), std::ptr::null()),
        kOfxStatOK
    );
    let args = PropSet::new();
    args.set(kOfxPropTime, vec![Value::Double(1.0)]);
    args.set(
        kOfxImageEffectPropRenderWindow,
        vec![Value::Int(10), Value::Int(5), Value::Int(50), Value::Int(35)],
    );
    assert_eq!(
        plugin.action(kOfxImageEffectActionRender, inst.handle(), &*args, std::ptr::null()),
        kOfxStatFailed
    );
    let msg = messages_for(inst.handle()).into_iter().rev().find(|m| m.persistent).map(|m| m.text).unwrap();
    assert!(msg.contains("Style File"), "{msg}");
    plugin.destroy(&inst);

    let other = EffectObj::new();
    let args = PropSet::new();
    args.set(kOfxImageEffectPropContext, vec![Value::string("OfxImageEffectContextGenerator")]);
    let st = plugin.action(kOfxImageEffectActionDescribeInContext, other.handle(), &*args, std::ptr::null());
    assert_eq!(st, kOfxStatErrUnsupported);
}
