//! An instance's background work: after a render that staged a transfer, the texture
//! direction of each region is solved ahead of need
//! ([`cosmetic::pipeline::Staged::learn_texture_directions`]), so the first step of a
//! texture slider drag re-renders by linearity instead of waiting for a Poisson solve.
//!
//! Asked for after every render that is not an identity, one job at a time per instance
//! (a render while a job runs leaves the newest request for it). The directions depend
//! on the staged inputs and the amounts only, so a request for what was last learnt (a
//! texture or cover drag) is dropped at once. It runs on its own thread
//! and its parallel work on a pool of low-priority threads (nice 19 on Linux), so the
//! host's renders keep the CPU: a slider drag is not slowed by solving ahead for the
//! next one. It shares the staged transfer (`Arc`) with renders and solves outside
//! the memo's lock, so a render never waits for it. When the instance is destroyed the
//! job is cancelled (it stops after the region it is solving) and its thread retired:
//! DestroyInstance returns at once (a host deleting a node does not wait for a solve),
//! and the Unload action joins every retired thread ([`join_retired`]), so no job of
//! ours runs after Unload returns and the host may unload the binary. A panic in the
//! job ends the job only; nothing reaches the host.

use cosmetic::pipeline::{Params, Staged};

/// When an instance learns its texture directions (`COSMETIC_OFX_LEARN_TEXTURE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Learn {
    /// `0`: never (a host that must not run threads of its plugins); the first step of a
    /// drag solves its direction, later steps reuse it.
    Off,
    /// The default: on this module's thread after an interactive render. Not when the
    /// host is a background (batch) renderer or renders a sequence: the next frame
    /// re-stages, so the work would be thrown away.
    Background,
    /// `sync`: inside the render, before it returns (deterministic: tests, and scripted
    /// hosts that render a frame and then change its sliders).
    Inline,
}

/// The learning mode from the environment (default [`Learn::Background`]).
/// A reused direction differs from a fresh solve by about the solver's tolerance
/// against the correction: at the product's [`cosmetic::poisson::DEFAULT_TOLERANCE`]
/// (1e-6) a few 1e-6 max abs (tests/cli_agreement.rs holds it to 1e-5), where a
/// render that solves equals `cosmetic transfer` to ~1e-8.
pub fn mode() -> Learn {
    match std::env::var("COSMETIC_OFX_LEARN_TEXTURE").as_deref().map(str::trim) {
        Ok("0") => Learn::Off,
        Ok("sync") => Learn::Inline,
        _ => Learn::Background,
    }
}
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock, PoisonError, Weak};
use std::thread::JoinHandle;

/// The low-priority pool of every instance's background solves (None: it could not
/// be made, the jobs then run on rayon's global pool).
fn pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("cosmetic-ofx learn {i}"))
            .start_handler(|_| lower_priority())
            .build()
            .ok()
    })
    .as_ref()
}

/// Lowers the calling thread's scheduling priority to nice 19.
#[cfg(target_os = "linux")]
fn lower_priority() {
    // Safety: setpriority takes no pointers; on Linux, PRIO_PROCESS with who = 0 sets the
    // calling thread's nice value only (threads are tasks). A failure leaves it as it is.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, 19);
    }
}

#[cfg(not(target_os = "linux"))]
fn lower_priority() {}

/// The background job of one instance: the newest request and the thread serving it.
#[derive(Default)]
pub struct Background {
    shared: Arc<Shared>,
    thread: Mutex<Option<JoinHandle<()>>>,
}

#[derive(Default)]
struct Shared {
    inner: Mutex<Inner>,
    /// Set by a newer request (and at teardown): the running job stops between regions.
    superseded: AtomicBool,
    /// Set at teardown: the thread takes no further request.
    closing: AtomicBool,
}

#[derive(Default)]
struct Inner {
    /// The newest request not yet taken by the thread.
    pending: Option<(Arc<Staged>, Params)>,
    /// Whether the thread is alive (it clears this, under the lock, as it leaves).
    running: bool,
    /// What the last finished job learnt: its staging and its [`directions_key`].
    learnt: Option<(Weak<Staged>, Params)>,
}

/// The part of the parameters the texture directions depend on: all but the per-region
/// texture (β) and cover (ζ) (`Staged::learn_texture_directions`).
fn directions_key(params: &Params) -> Params {
    let mut q = params.clone();
    for r in [&mut q.skin, &mut q.eyes, &mut q.lips] {
        r.texture = 1.0;
        r.cover = 0.0;
    }
    q
}

impl Background {
    /// Asks for `staged`'s texture directions at `params`. A job in progress for older
    /// parameters stops at its next region and the thread takes this request; the
    /// thread is started when none is alive. Returns whether a thread was started.
    pub fn learn_texture_directions(&self, staged: Arc<Staged>, params: Params) -> bool {
        let mut inner = self.shared.inner.lock().unwrap_or_else(PoisonError::into_inner);
        let known = inner.learnt.as_ref().is_some_and(|(s, key)| {
            s.upgrade().is_some_and(|s| Arc::ptr_eq(&s, &staged)) && *key == directions_key(&params)
        });
        if known && inner.pending.is_none() {
            return false;
        }
        inner.pending = Some((staged, params));
        self.shared.superseded.store(true, Ordering::Relaxed);
        if inner.running {
            return false;
        }
        let mut thread = self.thread.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(done) = thread.take() {
            // Not running: it has left its loop, so this join returns at once.
            let _ = done.join();
        }
        let shared = self.shared.clone();
        let spawned =
            std::thread::Builder::new().name("cosmetic-ofx learn".into()).spawn(move || serve(&shared));
        match spawned {
            Ok(handle) => {
                inner.running = true;
                *thread = Some(handle);
                true
            }
            // No thread to be had: renders still work, without the head start.
            Err(_) => false,
        }
    }

    /// Waits until every request so far has been served (tests and benchmarks).
    pub fn wait(&self) {
        if let Some(handle) = self.thread.lock().unwrap_or_else(PoisonError::into_inner).take() {
            let _ = handle.join();
        }
    }
}

/// The thread: serves the newest request until there is none.
fn serve(shared: &Shared) {
    LIVE.fetch_add(1, Ordering::SeqCst);
    struct Leaving;
    impl Drop for Leaving {
        fn drop(&mut self) {
            LIVE.fetch_sub(1, Ordering::SeqCst);
        }
    }
    let _leaving = Leaving;
    lower_priority();
    loop {
        let (staged, params) = {
            let mut inner = shared.inner.lock().unwrap_or_else(PoisonError::into_inner);
            match inner.pending.take() {
                Some(request) if !shared.closing.load(Ordering::Relaxed) => {
                    shared.superseded.store(false, Ordering::Relaxed);
                    request
                }
                _ => {
                    inner.running = false;
                    return;
                }
            }
        };
        // A failure here costs only the head start: the render solves as before.
        let learnt = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let learn = || staged.learn_texture_directions(&params, &shared.superseded);
            match pool() {
                Some(p) => p.install(learn),
                None => learn(),
            }
        }));
        if matches!(learnt, Ok(Ok(_))) && !shared.superseded.load(Ordering::Relaxed) {
            let mut inner = shared.inner.lock().unwrap_or_else(PoisonError::into_inner);
            inner.learnt = Some((Arc::downgrade(&staged), directions_key(&params)));
        }
    }
}

/// Job threads of destroyed instances that had not finished (joined at Unload).
static RETIRED: Mutex<Vec<JoinHandle<()>>> = Mutex::new(Vec::new());

/// Job threads alive now (every instance; tests).
static LIVE: AtomicUsize = AtomicUsize::new(0);

/// Waits for the job threads of destroyed instances: the Unload action calls it, so
/// none runs once the host may unload the binary. Each stops after the region it was
/// solving when its instance went.
pub fn join_retired() {
    let retired = std::mem::take(&mut *RETIRED.lock().unwrap_or_else(PoisonError::into_inner));
    for handle in retired {
        let _ = handle.join();
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        self.shared.closing.store(true, Ordering::Relaxed);
        self.shared.superseded.store(true, Ordering::Relaxed);
        if let Some(handle) = self.thread.get_mut().unwrap_or_else(PoisonError::into_inner).take() {
            let mut retired = RETIRED.lock().unwrap_or_else(PoisonError::into_inner);
            // Finished ones (this one, or earlier instances') are joined now.
            retired.push(handle);
            let (done, running): (Vec<_>, Vec<_>) = retired.drain(..).partition(|h| h.is_finished());
            *retired = running;
            drop(retired);
            for h in done {
                let _ = h.join();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cosmetic::colour::ColourSpace;
    use cosmetic::Image;

    #[test]
    fn a_job_runs_once_at_a_time_and_teardown_joins_it() {
        let img = Image::from_fn(64, 48, ColourSpace::LinRec709, |x, y| {
            [0.2 + x as f32 * 0.003, 0.3, 0.25 + y as f32 * 0.002]
        });
        let after = Image::from_fn(64, 48, ColourSpace::LinRec709, |x, _| [0.3, 0.2 + x as f32 * 0.002, 0.2]);
        let mut staged = Staged::aligned(&img, &after, &img, None, &Params::default()).unwrap();
        staged.remember_solves();
        let staged = Arc::new(staged);
        let bg = Background::default();
        assert!(bg.learn_texture_directions(staged.clone(), Params::default()));
        bg.wait();
        // After the job, a skin texture step is a reuse: same pixels as a fresh solve.
        let mut p = Params::default();
        p.skin.texture = 0.6;
        let reused = staged.finish(&p).unwrap();
        let mut fresh = Staged::aligned(&img, &after, &img, None, &Params::default()).unwrap();
        fresh.remember_solves();
        let solved = fresh.finish(&p).unwrap();
        let worst = reused
            .pixels()
            .iter()
            .zip(solved.pixels())
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "{worst}");
        // The job learned the skin direction (eyes and lips have no make-up here).
        let none = AtomicBool::new(false);
        assert_eq!(staged.learn_texture_directions(&Params::default(), &none).unwrap(), 0);
        let mut untouched = Staged::aligned(&img, &after, &img, None, &Params::default()).unwrap();
        untouched.remember_solves();
        assert_eq!(untouched.learn_texture_directions(&Params::default(), &none).unwrap(), 1);
        // The same staging and amounts again (a texture step): nothing to learn, no job.
        let mut texture_step = Params::default();
        texture_step.lips.texture = 0.5;
        texture_step.eyes.cover = 0.3;
        assert!(!bg.learn_texture_directions(staged.clone(), texture_step));
        // Another amount: a job.
        let mut amount_step = Params::default();
        amount_step.skin.amount = 0.7;
        assert!(bg.learn_texture_directions(staged.clone(), amount_step));
        // Destroying the instance retires its running job; Unload joins it.
        drop(bg);
        join_retired();
        assert_eq!(LIVE.load(Ordering::SeqCst), 0);
        assert!(RETIRED.lock().unwrap().is_empty());
    }
}
