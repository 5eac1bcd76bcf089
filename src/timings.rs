//! Per-stage wall-clock timings of a run, for `cosmetic --timings`: where the time of a
//! transfer goes (reading, B's masks and pre-processing, the warps, the map, the solve,
//! writing), so that a slow frame on a farm can be explained without a profiler.
//!
//! Off by default, and then a [`stage`] call is one relaxed atomic load. When on, each
//! stage records its wall time, nested stages (on the same thread) one level deeper; a
//! batch's frames run on several threads, so [`report`] sums equal stages and counts
//! them.

use std::cell::Cell;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

static ENABLED: AtomicBool = AtomicBool::new(false);
static RECORDS: Mutex<Vec<Record>> = Mutex::new(Vec::new());

thread_local! {
    static DEPTH: Cell<usize> = const { Cell::new(0) };
}

/// One finished stage.
#[derive(Clone, Debug)]
pub struct Record {
    /// The stage's name, e.g. `"warp A, A*"`.
    pub stage: &'static str,
    /// How many stages enclosed it on its thread.
    pub depth: usize,
    /// When it started.
    pub start: Instant,
    /// Its wall time.
    pub elapsed: Duration,
}

/// Turns recording on or off (process-wide).
pub fn enable(on: bool) {
    ENABLED.store(on, Ordering::Relaxed);
}

/// Whether stages are being recorded.
pub fn enabled() -> bool {
    ENABLED.load(Ordering::Relaxed)
}

/// Runs `f` as the stage `name`, recording its wall time when recording is on.
pub fn stage<T>(name: &'static str, f: impl FnOnce() -> T) -> T {
    if !enabled() {
        return f();
    }
    let depth = DEPTH.with(|d| d.replace(d.get() + 1));
    let start = Instant::now();
    let out = f();
    let elapsed = start.elapsed();
    DEPTH.with(|d| d.set(depth));
    records().push(Record { stage: name, depth, start, elapsed });
    out
}

/// The records so far, in order of their start, and clears them.
pub fn take() -> Vec<Record> {
    let mut r = std::mem::take(&mut *records());
    r.sort_by_key(|r| r.start);
    r
}

fn records() -> std::sync::MutexGuard<'static, Vec<Record>> {
    // A panic while holding the lock leaves only whole records behind: keep them.
    RECORDS.lock().unwrap_or_else(|e| e.into_inner())
}

/// A table of `records`: one line per stage name and depth, in order of first start,
/// with the summed wall time, the count when above one, and the share of `total`.
pub fn report(records: &[Record], total: Duration) -> String {
    let mut rows: Vec<(usize, &'static str, Duration, usize)> = Vec::new();
    for r in records {
        match rows.iter_mut().find(|(d, s, _, _)| *d == r.depth && *s == r.stage) {
            Some(row) => {
                row.2 += r.elapsed;
                row.3 += 1;
            }
            None => rows.push((r.depth, r.stage, r.elapsed, 1)),
        }
    }
    let mut out = String::from("timings (wall; nested stages indented; summed over threads and frames)\n");
    for (depth, stage, time, count) in rows {
        let label = format!("{}{}", "  ".repeat(depth), stage);
        let times = if count > 1 { format!(" ×{count}") } else { String::new() };
        let share = 100.0 * time.as_secs_f64() / total.as_secs_f64().max(1e-9);
        let _ = writeln!(out, "  {label:<40} {:>9.1} ms {share:>5.1} %{times}", time.as_secs_f64() * 1e3);
    }
    let _ = writeln!(out, "  {:<40} {:>9.1} ms", "total", total.as_secs_f64() * 1e3);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    // One test touches the process-wide switch, so recording is not raced by another.
    #[test]
    fn stages_nest_sum_and_stay_silent_when_off() {
        assert_eq!(stage("off", || 7), 7);
        assert!(take().iter().all(|r| r.stage != "off"));
        enable(true);
        let v = stage("outer", || {
            stage("inner", || std::thread::sleep(Duration::from_millis(2)));
            stage("inner", || 1) + 1
        });
        enable(false);
        assert_eq!(v, 2);
        let r: Vec<Record> = take().into_iter().filter(|r| ["outer", "inner"].contains(&r.stage)).collect();
        assert_eq!(r.len(), 3);
        assert_eq!((r[0].stage, r[0].depth), ("outer", 0));
        assert!(r[1..].iter().all(|r| r.stage == "inner" && r.depth == 1));
        assert!(r[0].elapsed >= r[1].elapsed + r[2].elapsed);
        let table = report(&r, r[0].elapsed);
        assert!(table.contains("  inner") && table.contains("×2"), "{table}");
        assert!(table.lines().any(|l| l.contains("outer") && l.contains("100.0 %")), "{table}");
    }
}
