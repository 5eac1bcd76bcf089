//! A landmark-driven face scene on the fake host: one loaded plugin, one General
//! instance whose Source/Before/After clips hold core images (top-down, converted to
//! OFX's bottom-up rows here), landmark files in a temp folder, and an Output buffer.
//! Used by the CLI-agreement and speed tests.

use super::*;
use cosmetic::landmarks::Landmarks;
use cosmetic::Image;

/// An OFX buffer (bounds from (x0, y0)) holding a top-down core image as RGBA, alpha 1
/// (or the image's own alpha).
pub fn buffer_of(img: &Image, x0: i32, y0: i32, flip: bool) -> Arc<Buffer> {
    let (w, h) = (img.width() as i32, img.height() as i32);
    let b = Buffer::new(OfxRectI { x1: x0, y1: y0, x2: x0 + w, y2: y0 + h }, 4, 2, flip, 0.0);
    for r in 0..h {
        for c in 0..w {
            let i = (r * w + c) as usize;
            let p = img.pixels()[i];
            let a = img.alpha().map_or(1.0, |a| a[i]);
            b.set(x0 + c, y0 + h - 1 - r, &[p[0], p[1], p[2], a]);
        }
    }
    b
}

/// The RGB of a buffer as a top-down core image (in `space`).
pub fn image_of(buf: &Buffer, space: cosmetic::colour::ColourSpace) -> Image {
    let b = buf.bounds;
    let (w, h) = ((b.x2 - b.x1) as usize, (b.y2 - b.y1) as usize);
    Image::from_fn(w, h, space, |c, r| {
        let p = buf.get(b.x1 + c as i32, b.y2 - 1 - r as i32);
        [p[0], p[1], p[2]]
    })
}

/// Writes 68 points as an iBUG `.pts` file.
pub fn write_pts(path: &Path, lm: &Landmarks) {
    let mut s = String::from("version: 1\nn_points: 68\n{\n");
    for p in lm.points() {
        s.push_str(&format!("{} {}\n", p.x, p.y));
    }
    s.push_str("}\n");
    std::fs::write(path, s).unwrap();
}

pub struct FaceScene {
    pub plugin: Plugin,
    pub desc: Box<EffectObj>,
    pub inst: Box<EffectObj>,
    pub output: Arc<Buffer>,
    pub source: Arc<Buffer>,
    pub dir: TempDir,
}

impl FaceScene {
    /// Source at (x0, y0) with its landmark file; Before/After (when given) at the
    /// origin with theirs; Mask disconnected; instance created.
    pub fn new(
        context: &CStr,
        (source, source_lm): (&Image, &Landmarks),
        example: Option<(&Image, &Image, &Landmarks)>,
        (x0, y0): (i32, i32),
    ) -> FaceScene {
        let plugin = Plugin::load();
        let desc = plugin.described(context);
        let inst = EffectObj::instance_of(&desc, context);
        let dir = temp_dir("scene");
        let src = buffer_of(source, x0, y0, false);
        let mut clips = vec![("Source", src.clone())];
        write_pts(&dir.0.join("source.pts"), source_lm);
        inst.set_param("sourceLandmarks", Value::string(dir.0.join("source.pts").to_str().unwrap()));
        if let Some((a, a_star, lm)) = example {
            clips.push(("Before", buffer_of(a, 0, 0, true)));
            clips.push(("After", buffer_of(a_star, 0, 0, false)));
            write_pts(&dir.0.join("example.pts"), lm);
            let p = Value::string(dir.0.join("example.pts").to_str().unwrap());
            inst.set_param("beforeLandmarks", p.clone());
            inst.set_param("afterLandmarks", p);
        }
        for (name, buf) in &clips {
            let c = inst.clip(name).unwrap();
            c.set_image(None, ClipImage::float(buf.clone(), false));
            *c.rod.lock().unwrap() = OfxRectD {
                x1: buf.bounds.x1 as f64,
                y1: buf.bounds.y1 as f64,
                x2: buf.bounds.x2 as f64,
                y2: buf.bounds.y2 as f64,
            };
        }
        inst.clip("Mask").unwrap().set_connected(false);
        let output = Buffer::new(src.bounds, 4, 0, true, f32::NAN);
        let out = inst.clip("Output").unwrap();
        out.set_image(None, ClipImage::float(output.clone(), false));
        *out.rod.lock().unwrap() = *inst.clip("Source").unwrap().rod.lock().unwrap();
        let st = plugin.action(kOfxActionCreateInstance, inst.handle(), std::ptr::null(), std::ptr::null());
        assert_eq!(st, kOfxStatOK);
        FaceScene { plugin, desc, inst, output, source: src, dir }
    }

    /// Renders the whole Source at frame 1; the status and the standing message.
    pub fn render(&self) -> (OfxStatus, Option<String>) {
        let b = self.source.bounds;
        let args = PropSet::new();
        args.set(kOfxPropTime, vec![Value::Double(1.0)]);
        args.set(
            kOfxImageEffectPropRenderWindow,
            vec![Value::Int(b.x1), Value::Int(b.y1), Value::Int(b.x2), Value::Int(b.y2)],
        );
        args.set(kOfxImageEffectPropRenderScale, vec![Value::Double(1.0), Value::Double(1.0)]);
        let st =
            self.plugin.action(kOfxImageEffectActionRender, self.inst.handle(), &*args, std::ptr::null());
        let msg = messages_for(self.inst.handle()).into_iter().rev().find(|m| m.persistent).map(|m| m.text);
        (st, msg)
    }

    /// Renders and asserts success.
    pub fn render_ok(&self) {
        let (st, msg) = self.render();
        assert_eq!(st, kOfxStatOK, "render failed: {msg:?}");
    }

    pub fn destroy(self) {
        self.plugin.destroy(&self.inst);
        assert_eq!(self.inst.live_images(), 0, "every fetched image released");
    }
}
