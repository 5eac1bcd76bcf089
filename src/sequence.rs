//! Image sequences (DESIGN.md "Interfaces": `batch` over `####`/`%04d` sequences,
//! `--frames`, `--chunk`; "Scale-out": a batch is a pure function of inputs,
//! parameters and frame, so a render-farm scheduler fans frames out).
//!
//! - [`FramePattern`]: a path with one frame token, `#` runs (`####` = 4 digits,
//!   zero-padded) or printf style (`%04d`, `%d`). Negative frames get a leading `-`
//!   before the padded digits (`-001`), as Nuke writes them.
//! - [`parse_frames`]: `1001-1100`, `1001-1100x2`, `1001`, and comma-separated lists of
//!   these; frames in the order given, duplicates dropped.
//! - [`Chunk`]: `i/n`, 1-based; the frame list is cut into `n` contiguous chunks whose
//!   sizes differ by at most one (the first `len % n` chunks get the extra frame).
//! - [`smooth_landmarks`]: a centred moving average of landmarks over frames, window
//!   clipped at the sequence ends, so landmark jitter does not make make-up crawl.

use crate::error::{Error, Result};
use crate::landmarks::Landmarks;
use glam::Vec2;
use std::path::{Path, PathBuf};

/// A path with (at most) one frame-number token.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FramePattern {
    prefix: String,
    suffix: String,
    /// Digits of padding, `None` when the pattern has no token (the same file every frame).
    width: Option<usize>,
}

impl FramePattern {
    /// Parses `b.####.exr`, `b.%04d.exr`, `b.%d.exr`; a plain path (no token) is allowed
    /// and names the same file on every frame.
    pub fn parse(pattern: &str) -> Result<FramePattern> {
        let bad = |m: String| Error::parameter(format!("frame pattern '{pattern}': {m}"));
        let hashes = pattern.find('#');
        let percent = find_printf(pattern).map_err(|m| bad(m.to_string()))?;
        let (start, end, width) = match (hashes, percent) {
            (Some(_), Some(_)) => return Err(bad("use either #### or %0Nd, not both".into())),
            (Some(s), None) => {
                let n = pattern[s..].chars().take_while(|c| *c == '#').count();
                (s, s + n, n)
            }
            (None, Some((s, e, w))) => (s, e, w),
            (None, None) => {
                return Ok(FramePattern { prefix: pattern.to_string(), suffix: String::new(), width: None })
            }
        };
        let suffix = &pattern[end..];
        if suffix.contains('#') || find_printf(suffix).ok().flatten().is_some() {
            return Err(bad("has more than one frame token; use one #### (or %04d)".into()));
        }
        // printf style: `%%` is a literal percent.
        let unescape = |t: &str| if percent.is_some() { t.replace("%%", "%") } else { t.to_string() };
        Ok(FramePattern { prefix: unescape(&pattern[..start]), suffix: unescape(suffix), width: Some(width) })
    }

    /// Whether the pattern has a frame token.
    pub fn has_token(&self) -> bool {
        self.width.is_some()
    }

    /// The path of `frame`.
    pub fn path(&self, frame: i64) -> PathBuf {
        PathBuf::from(self.format(frame))
    }

    /// The file name of `frame` as a string.
    pub fn format(&self, frame: i64) -> String {
        match self.width {
            None => self.prefix.clone(),
            Some(w) => {
                let sign = if frame < 0 { "-" } else { "" };
                format!("{}{sign}{:0w$}{}", self.prefix, frame.unsigned_abs(), self.suffix)
            }
        }
    }
}

/// Finds `%d` / `%0Nd` / `%Nd`: `(start, end, width)`; `%%` is a literal percent.
fn find_printf(s: &str) -> std::result::Result<Option<(usize, usize, usize)>, &'static str> {
    let b = s.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            if b.get(i + 1) == Some(&b'%') {
                i += 2;
                continue;
            }
            let mut j = i + 1;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            if b.get(j) == Some(&b'd') {
                let width =
                    if j > i + 1 { s[i + 1..j].parse::<usize>().map_err(|_| "bad %0Nd width")? } else { 1 };
                if width > 18 {
                    return Err("frame padding wider than 18 digits");
                }
                return Ok(Some((i, j + 1, width.max(1))));
            }
        }
        i += 1;
    }
    Ok(None)
}

/// Most frames a frame list may hold, in all its items together: 11½ hours at 24 fps,
/// far beyond any shot, small enough that expanding the list is instant (fuzz input
/// tests/regression/frames/five_million_frames.txt took > 10 s; a list of several
/// 10-million-frame items was unbounded).
pub const MAX_FRAMES: usize = 1_000_000;

/// Parses a frame list: `A`, `A-B`, `A-BxS`, comma-separated (frames may be negative:
/// `-5--1`). Order kept, duplicates dropped; at most [`MAX_FRAMES`] items in all.
pub fn parse_frames(spec: &str) -> Result<Vec<i64>> {
    let bad = |m: &str| {
        Error::parameter(format!(
            "--frames '{spec}': {m}; write FIRST-LAST[xSTEP] (e.g. 1001-1100 or 1001-1100x2), a frame, or a \
             comma-separated list of these"
        ))
    };
    let mut frames = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for item in spec.split(',') {
        let item = item.trim();
        if item.is_empty() {
            return Err(bad("empty item"));
        }
        let (range, step) = match item.split_once(['x', 'X']) {
            Some((r, s)) => {
                let step: i64 =
                    s.trim().parse().map_err(|_| bad("the step after x is not a whole number"))?;
                if step < 1 {
                    return Err(bad("the step must be at least 1"));
                }
                (r, Some(step))
            }
            None => (item, None),
        };
        let (first, last) = split_range(range).ok_or_else(|| bad("not a frame number or range"))?;
        if step.is_some() && first == last && !range.contains('-') {
            return Err(bad("a step needs a range"));
        }
        if last < first {
            return Err(bad("the last frame is before the first"));
        }
        let step = step.unwrap_or(1);
        // In i128: `last - first` overflows i64 for ranges spanning most of it (fuzz
        // crasher tests/regression/frames/range_spanning_i64.txt).
        let count = (last as i128 - first as i128) / step as i128 + 1;
        if count + frames.len() as i128 > MAX_FRAMES as i128 {
            return Err(bad(&format!("more than {MAX_FRAMES} frames")));
        }
        let mut f = first;
        while f <= last {
            if seen.insert(f) {
                frames.push(f);
            }
            // Stops at the end of i64 instead of overflowing (range_ending_at_i64_max.txt).
            let Some(next) = f.checked_add(step) else { break };
            f = next;
        }
    }
    Ok(frames)
}

/// `"A"` or `"A-B"` with optionally negative numbers.
fn split_range(s: &str) -> Option<(i64, i64)> {
    let s = s.trim();
    // The separator is a '-' that is not at the start and not right after another '-'.
    let sep = s.char_indices().skip(1).find(|&(i, c)| c == '-' && !s[..i].ends_with('-')).map(|(i, _)| i);
    match sep {
        None => {
            let v = s.parse().ok()?;
            Some((v, v))
        }
        Some(i) => Some((s[..i].trim().parse().ok()?, s[i + 1..].trim().parse().ok()?)),
    }
}

/// One of `count` contiguous chunks of a frame list (`--chunk i/n`, 1-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Chunk {
    pub index: usize,
    pub count: usize,
}

impl Chunk {
    pub fn parse(s: &str) -> Result<Chunk> {
        let bad =
            |m: &str| Error::parameter(format!("--chunk '{s}': {m}; write I/N with 1 <= I <= N (e.g. 3/10)"));
        let (i, n) = s.split_once('/').ok_or_else(|| bad("no '/'"))?;
        let index: usize = i.trim().parse().map_err(|_| bad("I is not a whole number"))?;
        let count: usize = n.trim().parse().map_err(|_| bad("N is not a whole number"))?;
        if count == 0 || index == 0 || index > count {
            return Err(bad("out of range"));
        }
        Ok(Chunk { index, count })
    }

    /// The index range of this chunk in a list of `len` frames.
    pub fn range(&self, len: usize) -> std::ops::Range<usize> {
        // DESIGN.md "Scale-out": contiguous, balanced, so a job array covers each frame once.
        let (q, r) = (len / self.count, len % self.count);
        let k = self.index - 1;
        let start = k * q + k.min(r);
        start..start + q + usize::from(k < r)
    }

    /// This chunk's frames.
    pub fn select<'a, T>(&self, frames: &'a [T]) -> &'a [T] {
        &frames[self.range(frames.len())]
    }
}

/// Smooths landmark sets over a sequence without lagging behind the face's motion
/// (issue 8, "tracking + smoothing"). Each set is split into a *pose*, the
/// least-squares similarity (scale, rotation, shift) that maps a reference shape onto
/// it, and a *shape*, the set mapped back through its pose. Over the window
/// `[i − radius, i + radius]` (clipped at the sequence ends, never padded; missing frames
/// `None` left out) the shape is the mean of the window's shapes, motion removed, so the
/// mean does not drag frame `i` towards where the face was or will be; the pose is the
/// local quadratic least-squares fit over the window's frames evaluated at frame `i`
/// (Savitzky–Golay), which follows constant velocity and acceleration exactly. A plain
/// mean of positions lags: on a face moving 24 px over 48 frames it lost 1.7 % (radius
/// 2) to 5.6 % (radius 4) of the motion, and made frame-to-frame jitter worse, not
/// better. A frame without its own landmarks stays `None`.
pub fn smooth_landmarks(frames: &[Option<Landmarks>], radius: usize) -> Vec<Option<Landmarks>> {
    (0..frames.len())
        .map(|i| {
            // The reference shape is frame i's own, centred: the answer depends on the
            // window's frames only (a chunked batch smooths its frames as a whole run).
            let own = frames[i].as_ref()?.points();
            let c = own.iter().copied().sum::<Vec2>() / own.len() as f32;
            let reference: Vec<Vec2> = own.iter().map(|p| *p - c).collect();
            let lo = i.saturating_sub(radius);
            let hi = (i + radius).min(frames.len() - 1);
            let window: Vec<(usize, &Landmarks)> =
                (lo..=hi).filter_map(|s| frames[s].as_ref().map(|l| (s, l))).collect();
            let mut shape = vec![Vec2::ZERO; crate::landmarks::N_POINTS];
            let times: Vec<f32> = window.iter().map(|(s, _)| *s as f32 - i as f32).collect();
            let weights = savitzky_golay_at_zero(&times);
            let mut pose = [0.0f32; 4];
            for ((_, l), w) in window.iter().zip(&weights) {
                let p = Similarity::fit(&reference, l.points());
                // Shape: the mean over the window, motion removed.
                for (m, q) in shape.iter_mut().zip(l.points()) {
                    *m += p.inverse(*q);
                }
                // Pose: the local quadratic fit at frame i.
                for (acc, q) in pose.iter_mut().zip(p.params()) {
                    *acc += w * q;
                }
            }
            let n = window.len() as f32;
            let pose = Similarity::from_params(pose);
            Landmarks::new(shape.into_iter().map(|m| pose.apply(m / n)).collect())
        })
        .collect()
}

/// `p ↦ a·p + b` with `a` a complex number (scale and rotation) and `b` a shift.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Similarity {
    a: Vec2,
    b: Vec2,
}

impl Similarity {
    /// The least-squares similarity taking the centred `reference` onto `points`
    /// (Umeyama 1991 without reflection; in complex form `a = Σ conj(z) w / Σ |z|²` over
    /// the centred points, `b` = the centroid of `points`).
    fn fit(reference: &[Vec2], points: &[Vec2]) -> Self {
        let b = points.iter().copied().sum::<Vec2>() / points.len() as f32;
        let (mut num, mut den) = (Vec2::ZERO, 0.0f32);
        for (z, w) in reference.iter().zip(points) {
            let w = *w - b;
            // conj(z)·w
            num += Vec2::new(z.x * w.x + z.y * w.y, z.x * w.y - z.y * w.x);
            den += z.length_squared();
        }
        let a = if den > 0.0 { num / den } else { Vec2::X };
        Similarity { a, b }
    }

    fn apply(&self, p: Vec2) -> Vec2 {
        Vec2::new(self.a.x * p.x - self.a.y * p.y, self.a.x * p.y + self.a.y * p.x) + self.b
    }

    /// The inverse map (`a` is never 0 for a face: scale > 0).
    fn inverse(&self, q: Vec2) -> Vec2 {
        let d = q - self.b;
        let n = self.a.length_squared().max(f32::MIN_POSITIVE);
        Vec2::new(self.a.x * d.x + self.a.y * d.y, self.a.x * d.y - self.a.y * d.x) / n
    }

    fn params(&self) -> [f32; 4] {
        [self.a.x, self.a.y, self.b.x, self.b.y]
    }

    fn from_params(p: [f32; 4]) -> Self {
        Similarity { a: Vec2::new(p[0], p[1]), b: Vec2::new(p[2], p[3]) }
    }
}

/// Weights `w` with `Σ wₛ yₛ` = the least-squares polynomial through `(tₛ, yₛ)`
/// evaluated at t = 0: degree 2 (Savitzky & Golay 1964) when there are at least three
/// samples, else as high as they allow (1: the line through two, 0: the sample).
fn savitzky_golay_at_zero(t: &[f32]) -> Vec<f32> {
    let degree = t.len().saturating_sub(1).min(2);
    let m = degree + 1;
    // Normal equations (VᵀV) c = Vᵀy with V[s][k] = tₛ^k; w = row 0 of (VᵀV)⁻¹ Vᵀ.
    let mut a = vec![vec![0.0f64; m]; m];
    for &ts in t {
        for r in 0..m {
            for q in 0..m {
                a[r][q] += f64::from(ts).powi((r + q) as i32);
            }
        }
    }
    // e₀ᵀ (VᵀV)⁻¹ by Gauss–Jordan on [A | e₀] (A is symmetric).
    let mut e = vec![0.0f64; m];
    e[0] = 1.0;
    for col in 0..m {
        let piv = (col..m).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs())).unwrap_or(col);
        a.swap(col, piv);
        e.swap(col, piv);
        let d = a[col][col];
        if d.abs() < 1e-12 {
            // Repeated times cannot happen (one sample per frame); a degenerate
            // system falls back to the mean.
            return vec![1.0 / t.len() as f32; t.len()];
        }
        for q in 0..m {
            a[col][q] /= d;
        }
        e[col] /= d;
        for r in 0..m {
            if r != col {
                let f = a[r][col];
                for q in 0..m {
                    a[r][q] -= f * a[col][q];
                }
                e[r] -= f * e[col];
            }
        }
    }
    t.iter().map(|&ts| (0..m).map(|k| e[k] * f64::from(ts).powi(k as i32)).sum::<f64>() as f32).collect()
}

/// Writes a frame list in the `--frames` syntax, runs of consecutive frames as `A-B`
/// (`1001-1003,1007`), so that [`parse_frames`] gives the same list back: the frames a
/// `--verify` found missing, ready to render again.
pub fn format_frames(frames: &[i64]) -> String {
    let mut items: Vec<String> = Vec::new();
    let mut k = 0;
    while k < frames.len() {
        let mut j = k;
        while j + 1 < frames.len() && frames[j + 1] == frames[j] + 1 {
            j += 1;
        }
        items.push(if j == k { frames[k].to_string() } else { format!("{}-{}", frames[k], frames[j]) });
        k = j + 1;
    }
    items.join(",")
}

/// Whether a path exists as a file (for `--skip-existing`).
pub fn exists(path: &Path) -> bool {
    path.is_file()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn frame_lists_hold_at_most_max_frames_in_all() {
        assert_eq!(parse_frames("1-1000000").unwrap().len(), MAX_FRAMES);
        // One item too long (the fuzzer's timeout), or several items too many together.
        for spec in ["11-5141002", "1-1000001", "1-600000,700000-1300000", "1-1000000,0"] {
            let e = parse_frames(spec).unwrap_err().to_string();
            assert!(e.contains("more than 1000000 frames") && e.contains(spec), "{spec}: {e}");
        }
        // Duplicates are counted as written: a list is refused before it is expanded.
        assert!(parse_frames("1-600000,1-600000").is_err());
    }

    #[test]
    fn patterns() {
        let p = FramePattern::parse("plates/b.####.exr").unwrap();
        assert_eq!(p.format(1001), "plates/b.1001.exr");
        assert_eq!(p.format(7), "plates/b.0007.exr");
        assert_eq!(p.format(-3), "plates/b.-0003.exr");
        assert_eq!(p.format(123456), "plates/b.123456.exr");
        assert_eq!(FramePattern::parse("b.%04d.exr").unwrap().format(12), "b.0012.exr");
        assert_eq!(FramePattern::parse("b.%d.exr").unwrap().format(12), "b.12.exr");
        assert_eq!(FramePattern::parse("b_#.pts").unwrap().format(12), "b_12.pts");
        assert_eq!(FramePattern::parse("100%%/b.%03d.exr").unwrap().format(5), "100%/b.005.exr");
        let still = FramePattern::parse("b.pts").unwrap();
        assert!(!still.has_token());
        assert_eq!(still.format(5), "b.pts");
        for bad in ["b.####.####.exr", "b.%04d.#.exr", "a.%04d.%d.exr"] {
            assert!(FramePattern::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn frame_lists() {
        assert_eq!(parse_frames("1001-1005").unwrap(), vec![1001, 1002, 1003, 1004, 1005]);
        assert_eq!(parse_frames("1-10x3").unwrap(), vec![1, 4, 7, 10]);
        assert_eq!(parse_frames("5").unwrap(), vec![5]);
        assert_eq!(parse_frames("1-3,2-5x2,9").unwrap(), vec![1, 2, 3, 4, 9]);
        assert_eq!(parse_frames("-3--1").unwrap(), vec![-3, -2, -1]);
        assert_eq!(parse_frames("-2-1").unwrap(), vec![-2, -1, 0, 1]);
        for bad in ["", "10-1", "1-5x0", "a-b", "1-5x", "1,,2", "1-2-3", "5x2"] {
            let e = parse_frames(bad).unwrap_err().to_string();
            assert!(e.contains("--frames"), "{bad}: {e}");
        }
    }

    #[test]
    fn chunks() {
        let frames: Vec<i64> = (1001..=1010).collect();
        let parts: Vec<&[i64]> = (1..=3).map(|i| Chunk { index: i, count: 3 }.select(&frames)).collect();
        assert_eq!(parts[0], &[1001, 1002, 1003, 1004]);
        assert_eq!(parts[1], &[1005, 1006, 1007]);
        assert_eq!(parts[2], &[1008, 1009, 1010]);
        assert_eq!(Chunk::parse("2/5").unwrap(), Chunk { index: 2, count: 5 });
        for bad in ["0/3", "4/3", "1/0", "3", "a/b"] {
            assert!(Chunk::parse(bad).is_err(), "{bad}");
        }
    }

    /// A face shape (68 points on an ellipse-ish curve, not symmetric, so rotation shows).
    fn shape() -> Vec<Vec2> {
        (0..68)
            .map(|k| {
                let t = k as f32 * 0.37;
                Vec2::new(60.0 * t.cos() + 7.0 * (3.0 * t).sin(), 80.0 * t.sin() + 5.0 * (2.0 * t).cos())
            })
            .collect()
    }

    fn moved(s: &[Vec2], angle: f32, scale: f32, shift: Vec2) -> Landmarks {
        let (sn, c) = angle.sin_cos();
        Landmarks::new(
            s.iter().map(|p| scale * Vec2::new(c * p.x - sn * p.y, sn * p.x + c * p.y) + shift).collect(),
        )
        .unwrap()
    }

    fn worst(a: &Landmarks, b: &Landmarks) -> f32 {
        a.points().iter().zip(b.points()).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max)
    }

    #[test]
    fn smoothing_follows_accelerating_motion_without_lag() {
        // Pose parameters quadratic in time: the fit reproduces them; a plain mean would
        // lag by the acceleration term (here 0.5·0.4·r(r+1)/3 px at radius r).
        let s = shape();
        let frames: Vec<Option<Landmarks>> = (0..12)
            .map(|t| {
                let t = t as f32;
                Some(moved(
                    &s,
                    0.002 * t * t,
                    1.0 + 0.001 * t,
                    Vec2::new(100.0 + 3.0 * t + 0.2 * t * t, 50.0 - t),
                ))
            })
            .collect();
        for r in [1, 2, 4] {
            let out = smooth_landmarks(&frames, r);
            for (i, (o, f)) in out.iter().zip(&frames).enumerate() {
                let d = worst(o.as_ref().unwrap(), f.as_ref().unwrap());
                assert!(d < 0.05, "radius {r} frame {i}: {d} px");
            }
        }
    }

    #[test]
    fn smoothing_averages_shape_noise_and_keeps_gaps() {
        // A static face with independent per-point noise (a detector's jitter).
        let s = shape();
        let mut seed = 12345u32;
        let mut noise = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        let truth = moved(&s, 0.1, 1.2, Vec2::new(200.0, 150.0));
        let frames: Vec<Option<Landmarks>> = (0..30)
            .map(|t| {
                (t != 7).then(|| {
                    Landmarks::new(
                        truth.points().iter().map(|p| *p + 2.0 * Vec2::new(noise(), noise())).collect(),
                    )
                    .unwrap()
                })
            })
            .collect();
        let out = smooth_landmarks(&frames, 4);
        assert!(out[7].is_none());
        let err = |seq: &[Option<Landmarks>]| {
            let all: Vec<f32> = seq[5..25]
                .iter()
                .flatten()
                .flat_map(|l| {
                    l.points().iter().zip(truth.points()).map(|(p, q)| p.distance(*q)).collect::<Vec<_>>()
                })
                .collect();
            all.iter().sum::<f32>() / all.len() as f32
        };
        let (before, after) = (err(&frames), err(&out));
        // Nine frames (eight next to the gap): the mean error drops by about 3.
        assert!(after < 0.45 * before, "{after} vs {before}");
        // Constant input is a fixed point.
        let still = vec![Some(truth.clone()); 5];
        for o in smooth_landmarks(&still, 2) {
            assert!(worst(o.as_ref().unwrap(), &truth) < 1e-3);
        }
        assert_eq!(smooth_landmarks(&[None, None], 2), vec![None, None]);
    }

    #[test]
    fn savitzky_golay_weights_reproduce_quadratics() {
        for t in [vec![-2.0, -1.0, 0.0, 1.0, 2.0], vec![0.0, 1.0, 2.0, 3.0], vec![-1.0, 0.0], vec![0.0]] {
            let w = savitzky_golay_at_zero(&t);
            let f = |x: f32| {
                if t.len() >= 3 {
                    1.5 - 2.0 * x + 0.7 * x * x
                } else if t.len() == 2 {
                    1.5 - 2.0 * x
                } else {
                    1.5
                }
            };
            let v: f32 = t.iter().zip(&w).map(|(x, w)| w * f(*x)).sum();
            assert!((v - 1.5).abs() < 1e-4, "{t:?}: {v}");
        }
        // The centred five-point quadratic: (−3, 12, 17, 12, −3) / 35.
        let w = savitzky_golay_at_zero(&[-2.0, -1.0, 0.0, 1.0, 2.0]);
        for (a, b) in w.iter().zip([-3.0, 12.0, 17.0, 12.0, -3.0]) {
            assert!((a - b / 35.0).abs() < 1e-5, "{w:?}");
        }
    }

    #[test]
    fn frame_lists_are_written_as_runs() {
        assert_eq!(format_frames(&[1001, 1002, 1003, 1007, 1009, 1010]), "1001-1003,1007,1009-1010");
        assert_eq!(format_frames(&[-3, -2, -1, 0]), "-3-0");
        assert_eq!(format_frames(&[-5, -4]), "-5--4");
        assert_eq!(format_frames(&[]), "");
    }

    proptest! {
        #[test]
        fn chunks_partition_in_order(len in 0usize..500, count in 1usize..40) {
            let frames: Vec<usize> = (0..len).collect();
            let mut joined = Vec::new();
            let mut sizes = Vec::new();
            for index in 1..=count {
                let part = Chunk { index, count }.select(&frames);
                sizes.push(part.len());
                joined.extend_from_slice(part);
            }
            prop_assert_eq!(joined, frames);
            prop_assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1);
        }

        #[test]
        fn ranges_match_their_definition(first in -5000i64..5000, len in 0i64..300, step in 1i64..7) {
            let last = first + len;
            let spec = format!("{first}-{last}x{step}");
            let frames = parse_frames(&spec).unwrap();
            let expected: Vec<i64> = (first..=last).step_by(step as usize).collect();
            prop_assert_eq!(frames, expected);
        }

        #[test]
        fn formatted_frame_lists_parse_back(set in proptest::collection::hash_set(-50i64..200, 0..60), sorted in any::<bool>()) {
            let mut frames: Vec<i64> = set.into_iter().collect();
            if sorted {
                frames.sort();
            }
            let spec = format_frames(&frames);
            prop_assume!(!frames.is_empty());
            prop_assert_eq!(parse_frames(&spec).unwrap(), frames);
        }

        #[test]
        fn patterns_format_padded(frame in -99_999i64..99_999, width in 1usize..8, hashes in any::<bool>()) {
            let token = if hashes { "#".repeat(width) } else { format!("%0{width}d") };
            let p = FramePattern::parse(&format!("shot/b.{token}.exr")).unwrap();
            let s = p.format(frame);
            let digits = s.trim_start_matches("shot/b.").trim_end_matches(".exr");
            prop_assert_eq!(digits.parse::<i64>().unwrap(), frame);
            prop_assert!(digits.trim_start_matches('-').len() >= width);
        }
    }
}
