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

/// Centred moving average of landmark sets over a sequence: frame `i` becomes the
/// mean of the available frames in `[i − radius, i + radius]`, the window clipped at
/// the sequence ends (never padded) and missing frames (`None`) left out. A frame
/// without its own landmarks stays `None`.
pub fn smooth_landmarks(frames: &[Option<Landmarks>], radius: usize) -> Vec<Option<Landmarks>> {
    (0..frames.len())
        .map(|i| {
            // Issue 5: centred moving average, clipped (not padded) at the ends.
            frames[i].as_ref()?;
            let lo = i.saturating_sub(radius);
            let hi = (i + radius).min(frames.len() - 1);
            let mut sum = vec![Vec2::ZERO; crate::landmarks::N_POINTS];
            let mut n = 0usize;
            for lm in frames[lo..=hi].iter().flatten() {
                for (s, p) in sum.iter_mut().zip(lm.points()) {
                    *s += *p;
                }
                n += 1;
            }
            Landmarks::new(sum.into_iter().map(|s| s / n as f32).collect())
        })
        .collect()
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

    #[test]
    fn smoothing_is_a_clipped_centred_mean() {
        let lm = |v: f32| Some(Landmarks::new(vec![Vec2::splat(v); 68]).unwrap());
        let s = smooth_landmarks(&[lm(0.0), lm(3.0), lm(6.0), None, lm(12.0)], 1);
        let x = |i: usize| s[i].as_ref().map(|l| l.points()[0].x);
        assert_eq!(x(0), Some(1.5)); // clipped: (0 + 3) / 2
        assert_eq!(x(1), Some(3.0));
        assert_eq!(x(2), Some(4.5)); // the missing neighbour is left out
        assert_eq!(x(3), None);
        assert_eq!(x(4), Some(12.0));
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
