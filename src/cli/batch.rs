//! `cosmetic batch`: one look over an image sequence (DESIGN.md "Interfaces",
//! "Scale-out").
//!
//! A frame's output is a pure function of (inputs, parameters, frame): frames run in
//! parallel on a rayon pool of `--jobs` threads, each of the workers taking the next
//! frame when it is done with one (so at most `jobs` frames are in memory, fewer when
//! `--memory-budget` divided by a frame's estimated footprint is smaller), and
//! the result does not depend on the thread count or on `--chunk` (landmark smoothing
//! reads neighbours outside the chunk). One bad frame is reported and the batch goes
//! on; the exit code is non-zero when any frame failed. Outputs are written atomically,
//! so `--skip-existing` can resume an interrupted batch; `--verify` (src/cli/verify.rs)
//! checks a finished one.

use super::style::{Resolved, StyleSelect};
use super::transfer::{provenance, IoArgs, LookArgs};
use crate::budget;
use crate::error::{Error, Result};
use crate::image::{AttrValue, Image};
use crate::io::{self, Format};
use crate::landmarks::{read_landmarks, Landmarks};
use crate::mesh::FaceMesh;
use crate::pipeline::{self, Face, Params};
use crate::sequence::{parse_frames, smooth_landmarks, Chunk, FramePattern};
use crate::style::apply_mixed_boxed;
use clap::Args;
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct BatchArgs {
    #[command(flatten)]
    pub styles: StyleSelect,
    /// A (instead of a style): the example before make-up; with --after and
    /// --before-landmarks every frame is a plain `transfer`.
    #[arg(long, conflicts_with_all = ["style", "skin_style", "eyes_style", "lips_style", "preset"])]
    pub before: Option<PathBuf>,
    /// A*: the example after make-up.
    #[arg(long, requires = "before")]
    pub after: Option<PathBuf>,
    /// Landmarks of A.
    #[arg(long, requires = "before")]
    pub before_landmarks: Option<PathBuf>,
    /// Landmarks of A* (default: A's).
    #[arg(long, requires = "before")]
    pub after_landmarks: Option<PathBuf>,
    /// Target frames: a pattern with #### (4 digits, zero-padded) or %04d.
    #[arg(long)]
    pub target: String,
    /// Landmarks of each target frame (pattern; a plain path is the same file every frame).
    /// Default: detected and tracked (the detector runs on the first frame and whenever
    /// the face is lost; every other frame's crop comes from the last frame's points).
    #[arg(long)]
    pub target_landmarks: Option<String>,
    /// Frames: FIRST-LAST[xSTEP], a frame, or a comma-separated list (e.g. 1001-1100x2;
    /// negative frames as written, `--frames -5--3`).
    #[arg(long, allow_hyphen_values = true)]
    pub frames: String,
    /// Only chunk I of N (1-based) of the frame list, cut into N contiguous chunks whose
    /// sizes differ by at most one: for render-farm fan-out (a job array runs 1/N … N/N).
    #[arg(long)]
    pub chunk: Option<String>,
    /// Output frames (pattern with #### or %04d).
    #[arg(short, long)]
    pub output: String,
    /// Frames processed at once (threads; default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Memory for the frames in flight, MiB (default: half of the memory the system has
    /// available): at most this divided by a frame's estimated footprint run at once,
    /// never more than --jobs (README "Batches").
    #[arg(long, value_name = "MIB")]
    pub memory_budget: Option<u64>,
    /// Leave frames whose output already exists and passes --verify's check (it decodes
    /// and carries this batch's provenance): resumes an interrupted batch; a damaged or
    /// foreign file is rendered again.
    #[arg(long)]
    pub skip_existing: bool,
    /// Smooth each frame's landmarks over up to N frames on each side (window clipped at
    /// the sequence ends): the shape averaged with the face's motion removed, the motion
    /// itself fitted by a local quadratic, so nothing lags a moving face; landmark
    /// jitter then does not make the make-up crawl. 0 = off.
    #[arg(long, default_value_t = 0)]
    pub smooth_landmarks: usize,
    /// Render nothing: check that every frame of --frames (or of the --chunk) has its
    /// output, that it reads, and that it carries this batch's provenance (version,
    /// parameters, styles); exit ≠ 0 listing the missing and bad frames.
    #[arg(long)]
    pub verify: bool,
    #[command(flatten)]
    pub look: LookArgs,
    #[command(flatten)]
    pub io: IoArgs,
}

/// Where the make-up comes from.
enum Source {
    Styles(Resolved),
    Pair(Box<Pair>),
}

/// An example pair used directly (every frame a plain `transfer`).
struct Pair {
    before: Face,
    after: Face,
    paths: Vec<PathBuf>,
    /// The pair pre-processed once for every frame (set when the parameters are known).
    prepared: Option<pipeline::PreparedExample>,
}

enum Outcome {
    Written,
    Skipped,
}

pub fn run(args: &BatchArgs) -> Result<()> {
    let target = FramePattern::parse(&args.target)?;
    let target_lm = args.target_landmarks.as_deref().map(FramePattern::parse).transpose()?;
    let output = FramePattern::parse(&args.output)?;
    if !target.has_token() {
        return Err(Error::parameter(format!(
            "--target '{}' has no frame token: write the frame number as #### or %04d",
            args.target
        )));
    }
    if !output.has_token() {
        return Err(Error::parameter(format!(
            "-o '{}' has no frame token: every frame would overwrite the same file; use #### or %04d",
            args.output
        )));
    }
    args.io.output_format(&output.path(0))?;
    let all_frames = parse_frames(&args.frames)?;
    let range = match &args.chunk {
        Some(c) => Chunk::parse(c)?.range(all_frames.len()),
        None => 0..all_frames.len(),
    };
    let frames = &all_frames[range.clone()];
    if frames.is_empty() {
        eprintln!(
            "cosmetic batch: chunk {} has no frames of {}; nothing to do",
            args.chunk.as_deref().unwrap_or(""),
            args.frames
        );
        return Ok(());
    }
    // DESIGN.md "Interfaces": an input is never overwritten; say so before any work.
    for f in frames {
        let (b, lm) = (target.path(*f), target_lm.as_ref().map(|t| t.path(*f)));
        let mut inputs: Vec<&Path> = vec![&b];
        inputs.extend(lm.as_deref());
        io::check_output(&output.path(*f), &inputs)?;
    }
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return Err(Error::parameter("--jobs must be at least 1"));
    }
    let workers = frames_at_once(args, &target, frames, jobs);
    let mut source = load_source(args)?;
    let params = match &source {
        Source::Styles(r) => r.params.clone(),
        Source::Pair(_) => args.look.params()?,
    };
    if args.verify {
        let expected = |f: i64| frame_provenance(args, &source, &params, &target.path(f), f);
        return super::verify::run(frames, &output, jobs, expected);
    }
    // One before/after pair for every frame: checked and pre-processed once, not per frame.
    if let Source::Pair(p) = &mut source {
        params.validate()?;
        let ex = pipeline::PreparedExample::new(&p.before, &p.after, &params, &Default::default())?;
        if params.prep.match_exposure {
            let g = ex.gain();
            eprintln!(
                "cosmetic batch: exposure of A* relative to A: R {:.4} G {:.4} B {:.4} (removed before mapping)",
                g[0], g[1], g[2]
            );
        }
        p.prepared = Some(ex);
    }
    // Issue 7: SIGINT/SIGTERM stop the batch cleanly.
    let interrupt = super::interrupt::Interrupt::install()?;

    // Landmarks smoothed over the whole frame list (not just this chunk), so a chunked
    // run writes the same bytes as a whole one (DESIGN.md "Scale-out": pure function of
    // the frame).
    let r = args.smooth_landmarks;
    let lo = range.start.saturating_sub(r);
    let hi = (range.end + r).min(all_frames.len());
    // Without landmark files: tracked over the chunk and its smoothing margin, in order
    // (a chunk starts its own track, so frames next to a chunk border may differ slightly
    // from an unchunked run).
    let tracked: Option<Vec<std::result::Result<Landmarks, String>>> = match &target_lm {
        Some(_) => None,
        None => {
            let paths: Vec<PathBuf> = all_frames[lo..hi].iter().map(|f| target.path(*f)).collect();
            Some(super::landmarks::track_sequence(&args.io, &paths)?)
        }
    };
    let smoothed: Option<Vec<Option<Landmarks>>> = (r > 0).then(|| {
        let raw: Vec<Option<Landmarks>> = match (&target_lm, &tracked) {
            (Some(t), _) => all_frames[lo..hi]
                .iter()
                .map(|f| read_landmarks(&t.path(*f), args.io.landmark_origin, None).ok())
                .collect(),
            (None, Some(tr)) => tr.iter().map(|l| l.as_ref().ok().cloned()).collect(),
            (None, None) => Vec::new(),
        };
        let s = smooth_landmarks(&raw, r);
        s[range.start - lo..range.end - lo].to_vec()
    });
    let tracked: Option<Vec<std::result::Result<Landmarks, String>>> =
        tracked.map(|t| t[range.start - lo..range.end - lo].to_vec());

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::parameter(format!("cannot start {jobs} threads: {e}")))?;
    let progress = Progress::new(frames.len());
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, Result<Outcome>)>> = Mutex::new(Vec::new());
    pool.install(|| {
        // `workers` (≤ jobs, by the memory budget) each one frame at a time: a bounded
        // number of frames in flight even when a worker steals inner (per-pixel) work
        // while it waits; all `jobs` threads still run the per-pixel loops.
        (0..workers.min(frames.len())).into_par_iter().for_each(|_| loop {
            if interrupt.requested() {
                break;
            }
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= frames.len() {
                break;
            }
            let frame = frames[k];
            let smooth = smoothed.as_ref().map(|s| s[k].clone());
            let own = tracked.as_ref().map(|t| t[k].clone());
            let lm = target_lm.as_ref().map_or(FrameLandmarks::Detected(own), FrameLandmarks::File);
            let result = process(args, &source, &params, &target, lm, &output, frame, smooth);
            progress.done(frame, &result);
            results.lock().expect("results").push((k, result));
        });
    });
    progress.finish();
    let mut results = results.into_inner().expect("results");
    results.sort_by_key(|(k, _)| *k);
    let (mut written, mut skipped) = (0usize, 0usize);
    let mut failed: Vec<(i64, Error)> = Vec::new();
    let done: Vec<i64> = results.iter().filter(|(_, r)| r.is_ok()).map(|(k, _)| frames[*k]).collect();
    for (k, r) in results {
        match r {
            Ok(Outcome::Written) => written += 1,
            Ok(Outcome::Skipped) => skipped += 1,
            Err(e) => failed.push((frames[k], e)),
        }
    }
    eprintln!(
        "cosmetic batch: {} frames: {written} written, {skipped} skipped (existing), {} failed",
        frames.len(),
        failed.len()
    );
    for (f, e) in &failed {
        eprintln!("  failed frame {f}: {e}");
    }
    if interrupt.requested() {
        return Err(super::interrupt::interrupted(frames, &done));
    }
    match failed.into_iter().next() {
        Some((_, e)) => Err(e),
        None => Ok(()),
    }
}

/// Frames in flight: `jobs`, fewer when the memory budget says so (src/budget.rs; the
/// footprint is estimated from the first plate whose header reads).
fn frames_at_once(args: &BatchArgs, target: &FramePattern, frames: &[i64], jobs: usize) -> usize {
    let limit = args.memory_budget.map_or_else(budget::default_budget, |mib| mib.saturating_mul(1 << 20));
    let Some((w, h)) = frames.iter().find_map(|f| budget::image_dimensions(&target.path(*f))) else {
        return jobs;
    };
    let frame = budget::frame_bytes(w, h);
    let n = budget::frames_in_flight(jobs, frame, limit);
    if n < jobs {
        eprintln!(
            "cosmetic batch: {n} frame(s) at once, not {jobs}: a {w}x{h} frame needs about {} MiB and the \
             memory budget is {} MiB (--memory-budget)",
            frame >> 20,
            limit >> 20
        );
    }
    n
}

fn load_source(args: &BatchArgs) -> Result<Source> {
    let Some(before) = &args.before else {
        if !args.styles.any() {
            return Err(Error::parameter(
                "say where the make-up comes from: --style FILE (or a --preset), or --before/--after/--before-landmarks",
            ));
        }
        return Ok(Source::Styles(args.styles.resolve(&args.look)?));
    };
    let (Some(after), Some(before_lm)) = (&args.after, &args.before_landmarks) else {
        return Err(Error::parameter("--before needs --after and --before-landmarks too"));
    };
    let after_lm = args.after_landmarks.clone().unwrap_or_else(|| before_lm.clone());
    let a = args.io.read(before, "before image (A)")?;
    let a_star = args.io.read(after, "after image (A*)")?;
    let la = args.io.read_landmarks(before_lm, &a)?;
    let las = args.io.read_landmarks(&after_lm, &a_star)?;
    FaceMesh::new(&la, before_lm)?;
    FaceMesh::new(&las, &after_lm)?;
    Ok(Source::Pair(Box::new(Pair {
        before: Face { image: a, landmarks: la },
        after: Face { image: a_star, landmarks: las },
        paths: vec![before.clone(), after.clone(), before_lm.clone(), after_lm],
        prepared: None,
    })))
}

/// Where a frame's own landmarks come from: a file pattern, or the tracked detection.
enum FrameLandmarks<'a> {
    File(&'a FramePattern),
    Detected(Option<std::result::Result<Landmarks, String>>),
}

#[allow(clippy::too_many_arguments)]
fn process(
    args: &BatchArgs,
    source: &Source,
    params: &Params,
    target: &FramePattern,
    target_lm: FrameLandmarks,
    output: &FramePattern,
    frame: i64,
    smoothed: Option<Option<Landmarks>>,
) -> Result<Outcome> {
    let out = output.path(frame);
    if args.skip_existing && out.is_file() {
        // Only a frame that `--verify` would pass is kept: it decodes and (EXR) carries
        // this batch's provenance; a damaged or foreign file is rendered again.
        let want = Format::from_path(&out)
            .is_ok_and(super::verify::carries_attributes)
            .then(|| frame_provenance(args, source, params, &target.path(frame), frame));
        match super::verify::check_frame(&out, want.as_deref()) {
            None => return Ok(Outcome::Skipped),
            Some(problem) => eprintln!(
                "cosmetic batch: frame {frame}: {} exists but does not pass --verify ({problem}): rendering it again",
                out.display()
            ),
        }
    }
    let b_path = target.path(frame);
    let lm_path = match &target_lm {
        FrameLandmarks::File(t) => t.path(frame),
        FrameLandmarks::Detected(_) => b_path.clone(),
    };
    let mut inputs: Vec<&Path> = vec![&b_path, &lm_path];
    match source {
        Source::Styles(r) => inputs.extend(r.inputs()),
        Source::Pair(p) => inputs.extend(p.paths.iter().map(PathBuf::as_path)),
    }
    io::check_not_input(&out, &inputs)?;
    let b = args.io.read(&b_path, "target frame")?;
    // The frame's own file is always read with the bounds check, smoothed or not.
    let own = match target_lm {
        FrameLandmarks::File(_) => args.io.read_landmarks(&lm_path, &b)?,
        FrameLandmarks::Detected(Some(Ok(l))) => l,
        FrameLandmarks::Detected(Some(Err(e))) => return Err(Error::landmarks(&b_path, e)),
        FrameLandmarks::Detected(None) => return Err(Error::landmarks(&b_path, "no tracked landmarks")),
    };
    let lb = match smoothed {
        Some(Some(s)) => s,
        _ => own,
    };
    FaceMesh::new(&lb, &lm_path)?;
    let face = Face { image: b, landmarks: lb };
    let image: Image = match source {
        Source::Styles(r) => apply_mixed_boxed(&r.region_styles(), face, params)?,
        Source::Pair(p) => {
            let ex = p.prepared.as_ref().expect("the pair is prepared before the frames");
            let frame = pipeline::TargetFrame::new(&face, params)?;
            pipeline::Staged::from_prepared(ex, frame, &face, params, None)?.finish_detailed(params)?.image
        }
    };
    // A writer killed mid-write (a farm task cancelled or preempted) left its temporary
    // file; this run owns the frame now.
    for t in io::stale_temporaries(&out) {
        if std::fs::remove_file(&t).is_ok() {
            eprintln!("cosmetic batch: frame {frame}: removed {} left by an interrupted write", t.display());
        }
    }
    let prov = frame_provenance(args, source, params, &b_path, frame);
    args.io.write(&out, &image, &inputs, prov)?;
    Ok(Outcome::Written)
}

/// The provenance attributes written on `frame` (README "Batches"); `--verify` expects
/// exactly these.
fn frame_provenance(
    args: &BatchArgs,
    source: &Source,
    params: &Params,
    b_path: &Path,
    frame: i64,
) -> Vec<(String, AttrValue)> {
    let mut prov = match source {
        Source::Styles(r) => {
            let mut p = provenance(params, &[("target", b_path)]);
            p.extend(r.provenance());
            p
        }
        Source::Pair(p) => provenance(
            params,
            &[("before", p.paths[0].as_path()), ("after", p.paths[1].as_path()), ("target", b_path)],
        ),
    };
    prov.push(("cosmetic/frame".to_string(), AttrValue::Int(frame)));
    if args.smooth_landmarks > 0 {
        prov.push(("cosmetic/smoothLandmarks".to_string(), AttrValue::Int(args.smooth_landmarks as i64)));
    }
    prov
}

/// A progress bar (frames/s, ETA) on a terminal, plain lines otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    done: AtomicUsize,
    start: Instant,
}

impl Progress {
    fn new(total: usize) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{wide_bar}] {pos}/{len} frames, {per_sec}, ETA {eta}",
                )
                .expect("template")
                .progress_chars("=> "),
            );
            bar
        });
        Progress { bar, total, done: AtomicUsize::new(0), start: Instant::now() }
    }

    fn done(&self, frame: i64, result: &Result<Outcome>) {
        let n = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let what = match result {
            Ok(Outcome::Written) => "written".to_string(),
            Ok(Outcome::Skipped) => "skipped (output exists)".to_string(),
            Err(e) => format!("FAILED: {e}"),
        };
        match &self.bar {
            Some(bar) => {
                if result.is_err() {
                    bar.println(format!("frame {frame}: {what}"));
                }
                bar.inc(1);
            }
            None => {
                let secs = self.start.elapsed().as_secs_f64().max(1e-9);
                let rate = n as f64 / secs;
                let eta = (self.total - n) as f64 / rate.max(1e-9);
                eprintln!(
                    "cosmetic batch: frame {frame} {what} ({n}/{}, {rate:.2} frames/s, ETA {eta:.0}s)",
                    self.total
                );
            }
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
