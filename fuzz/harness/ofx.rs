// What the `ofx_params` fuzz target does with its input, shared by
// `fuzz/fuzz_targets/ofx_params.rs` and `plugin/tests/regression.rs` (which replays
// `tests/regression/ofx_params/`): the pure functions behind the parameter and
// property paths the plugin reads from the host (`cosmetic_ofx::params`,
// `cosmetic_ofx::pixels`). None returns an error: the only failure is a panic.

use cosmetic_ofx::ffi::{OfxRectD, OfxRectI};
use cosmetic_ofx::params::{frame_path, Kind, Values, PARAMS};
use cosmetic_ofx::pixels::{intersect, map_landmarks, rect_size};

/// Reads little-endian values off the front of the input.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        let n = N.min(self.0.len());
        out[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        out
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take())
    }
    fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.take())
    }
}

/// Layout: frame (i64), one f64 per double parameter, a flags byte, two rectangles
/// (4 × i32) and a rectangle of doubles (4 × f64), render scale (2 × f64), then the
/// rest is the path template (UTF-8, lossy) given to every string parameter.
pub fn ofx_params(data: &[u8]) {
    let mut b = Bytes(data);
    let frame = b.i64();
    let doubles: Vec<f64> =
        PARAMS.iter().filter(|p| matches!(p.kind, Kind::Double { .. })).map(|_| b.f64()).collect();
    let [flags] = b.take::<1>();
    let ra = OfxRectI { x1: b.i32(), y1: b.i32(), x2: b.i32(), y2: b.i32() };
    let rb = OfxRectI { x1: b.i32(), y1: b.i32(), x2: b.i32(), y2: b.i32() };
    let rod = OfxRectD { x1: b.f64(), y1: b.f64(), x2: b.f64(), y2: b.f64() };
    let scale = (b.f64(), b.f64());
    let template = String::from_utf8_lossy(b.0).into_owned();

    let index = |id: &std::ffi::CStr| {
        PARAMS.iter().filter(|p| matches!(p.kind, Kind::Double { .. })).position(|p| p.id == id)
    };
    let values = Values::from_lookup(
        |p| index(p.id).map(|i| doubles[i]).filter(|_| flags & 1 == 0),
        |_| (flags & 2 != 0).then_some(flags & 4 != 0),
        |_| (flags & 8 == 0).then(|| template.clone()),
    );
    let in_range = |v: f32| v.is_finite();
    for r in [values.skin, values.eyes, values.lips] {
        assert!(in_range(r.amount) && in_range(r.texture) && in_range(r.cover), "{values:?}");
    }
    let _ = values.is_identity();
    // The time → frame conversion of `effect::render`, then the landmark path.
    let _ = frame_path(&values.source_landmarks, frame);
    let _ = frame_path(&template, (f64::from_bits(frame as u64)).round() as i64);

    let r = intersect(ra, rb);
    let (w, h) = rect_size(r);
    assert!(w as u64 <= (ra.x2 as i64 - ra.x1 as i64).unsigned_abs(), "{ra:?} {rb:?} -> {r:?}");
    let _ = h;
    let lm = cosmetic::landmarks::Landmarks::new(vec![glam::Vec2::new(3.0, 4.0); 68]).expect("68 points");
    let _ = map_landmarks(&lm, rod, scale, ra);
}
