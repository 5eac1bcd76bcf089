//! Stopping a batch cleanly (issue 7, "Faults"). On SIGINT or SIGTERM, [`Interrupt`]
//! is set: the batch starts no new frame, lets the frames in flight finish (each is
//! written atomically, temporary file + rename, so a frame is either complete or
//! absent), says what finished and exits non-zero ([`Error::Interrupted`]). A second
//! signal exits at once (status 130), as a user pressing Ctrl-C twice expects; its
//! temporary files, like those of a batch killed by SIGKILL, are hidden dot-files that
//! the next run removes for each frame it renders (`io::stale_temporaries`; per frame,
//! not folder-wide, because on a farm's shared disk a pid says nothing about a process
//! on another node).

use crate::error::{Error, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Set when the process was asked to stop.
#[derive(Clone, Debug)]
pub struct Interrupt {
    flag: Arc<AtomicBool>,
    #[allow(dead_code)]
    ids: Arc<Vec<signal_hook::SigId>>,
}

impl Interrupt {
    /// Installs the handlers for SIGINT and SIGTERM (for the process's lifetime).
    pub fn install() -> Result<Interrupt> {
        let flag = Arc::new(AtomicBool::new(false));
        let mut ids = Vec::new();
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let err = |e: std::io::Error| Error::parameter(format!("cannot install the signal handler: {e}"));
            // The second signal, with the flag already set, exits at once.
            ids.push(signal_hook::flag::register_conditional_shutdown(sig, 130, flag.clone()).map_err(err)?);
            ids.push(signal_hook::flag::register(sig, flag.clone()).map_err(err)?);
        }
        Ok(Interrupt { flag, ids: Arc::new(ids) })
    }

    /// Whether a stop was asked for.
    pub fn requested(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }
}

/// The error of a batch stopped by a signal: which frames finished (written or
/// skipped as existing), how many were not started, and how to resume.
pub fn interrupted(frames: &[i64], done: &[i64]) -> Error {
    let list = if done.len() <= 20 {
        done.iter().map(|f| f.to_string()).collect::<Vec<_>>().join(", ")
    } else {
        format!("{} … {}", done[0], done[done.len() - 1])
    };
    Error::Interrupted {
        message: format!(
            "interrupted: {} of {} frames finished{}, {} not finished (every finished frame is complete; \
             no partial file is left): rerun the same command with --skip-existing to resume",
            done.len(),
            frames.len(),
            if done.is_empty() { String::new() } else { format!(" ({list})") },
            frames.len() - done.len()
        ),
    }
}
