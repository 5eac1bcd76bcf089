//! A memory budget for work done in parallel over whole images (issue 5: "rayon across
//! frames with a bounded memory budget"; DESIGN.md "Interfaces": `batch` parallel with
//! rayon).
//!
//! A frame in flight holds a few dozen full-frame f32 buffers (the plate, B in the
//! working space, its pre-processed copy, warped A and A*, C, S, the region masks, the
//! solver's grids, the output and its encoded copy). [`BYTES_PER_PIXEL`] is that
//! footprint per plate pixel, measured (peak RSS at two plate sizes, the slope), so
//! [`frames_in_flight`] can bound how many frames
//! run at once: `min(jobs, budget / frame bytes)`, at least one. The threads of the
//! pool still all work: a frame's own per-pixel loops are parallel too.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Peak memory of one frame in flight, bytes per plate pixel. Measured (README
/// "Performance", `benches/styles_report.sh`): peak RSS 351 MiB for a 1920×1080 batch
/// at `--jobs 1` and 1084 MiB for a 4096×2160 `style apply`, the same framing: a slope
/// of 113 B per plate pixel, the face's box ([`crate::face_box`]) being ~60 % of those
/// plates, so ~190 B per box pixel; rounded up to cover a face that fills the frame.
pub const BYTES_PER_PIXEL: u64 = 256;

/// Fraction of the memory the system reports available that a batch uses by default.
pub const DEFAULT_SHARE: f64 = 0.5;

/// When the system does not say how much memory is available: 4 GiB.
pub const FALLBACK_BUDGET: u64 = 4 << 30;

/// Estimated peak bytes of one `width`×`height` frame in flight.
pub fn frame_bytes(width: usize, height: usize) -> u64 {
    (width as u64).saturating_mul(height as u64).saturating_mul(BYTES_PER_PIXEL)
}

/// `MemAvailable` of `/proc/meminfo` (Linux), bytes.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_meminfo(&text)
}

fn parse_meminfo(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

/// The default budget: [`DEFAULT_SHARE`] of the available memory, else [`FALLBACK_BUDGET`].
pub fn default_budget() -> u64 {
    available_memory().map_or(FALLBACK_BUDGET, |m| (m as f64 * DEFAULT_SHARE) as u64)
}

/// How many frames of `frame_bytes` each may be in flight at once with `jobs` threads
/// and `budget` bytes: `min(jobs, budget / frame_bytes)`, never less than one.
pub fn frames_in_flight(jobs: usize, frame_bytes: u64, budget: u64) -> usize {
    let by_memory = budget.checked_div(frame_bytes).unwrap_or(u64::MAX);
    (by_memory.min(jobs as u64) as usize).max(1)
}

/// Width and height of an image file from its header alone (EXR, PNG, JPEG, TIFF);
/// `None` when the header cannot be read (the frame's own read reports why).
pub fn image_dimensions(path: &Path) -> Option<(usize, usize)> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    if ext == "exr" {
        let meta = exr::meta::MetaData::read_from_file(path, false).ok()?;
        // The largest part: what the reader allocates.
        return meta
            .headers
            .iter()
            .map(|h| (h.layer_size.width(), h.layer_size.height()))
            .max_by_key(|(w, h)| w * h);
    }
    let (w, h) = image::image_dimensions(path).ok()?;
    Some((w as usize, h as usize))
}

/// Runs `work(k)` for every `k` in `0..n` on the current rayon pool with at most
/// `workers` items in flight: `workers` tasks each take the next index when done with
/// one, so a worker waiting on its own inner parallel loops cannot start another item
/// (rayon work stealing would otherwise let items pile up).
pub fn for_each_bounded(n: usize, workers: usize, work: impl Fn(usize) + Sync) {
    use rayon::prelude::*;
    let next = AtomicUsize::new(0);
    (0..workers.clamp(1, n.max(1))).into_par_iter().for_each(|_| loop {
        let k = next.fetch_add(1, Ordering::Relaxed);
        if k >= n {
            break;
        }
        work(k);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;
    use std::sync::Mutex;

    #[test]
    fn frames_in_flight_follow_the_budget() {
        let hd = frame_bytes(1920, 1080);
        assert_eq!(frames_in_flight(2, hd, 10 * hd), 2);
        assert_eq!(frames_in_flight(8, hd, 3 * hd + 1), 3);
        assert_eq!(frames_in_flight(8, hd, hd / 2), 1);
        assert_eq!(frames_in_flight(4, 0, 0), 4);
        assert_eq!(parse_meminfo("MemTotal: 100 kB\nMemAvailable:   2048 kB\n"), Some(2 << 20));
        assert_eq!(parse_meminfo("MemTotal: 100 kB\n"), None);
    }

    #[test]
    fn bounded_work_visits_every_item_once_with_at_most_workers_in_flight() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        let (busy, peak) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let seen = Mutex::new(Vec::new());
        pool.install(|| {
            for_each_bounded(40, 2, |k| {
                let now = busy.fetch_add(1, Ordering::SeqCst) + 1;
                peak.fetch_max(now, Ordering::SeqCst);
                // Inner parallel work, as a frame's pixel loops: stealing must not
                // start a third item.
                let s: u64 = (0..20_000u64).into_par_iter().map(|v| v % 7).sum();
                assert!(s > 0);
                seen.lock().unwrap().push(k);
                busy.fetch_sub(1, Ordering::SeqCst);
            })
        });
        let mut seen = seen.into_inner().unwrap();
        seen.sort();
        assert_eq!(seen, (0..40).collect::<Vec<_>>());
        assert!(peak.load(Ordering::SeqCst) <= 2);
    }
}
