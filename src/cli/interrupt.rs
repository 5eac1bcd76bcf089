//! Stopping a batch cleanly (issue 7, "Faults"). On SIGINT or SIGTERM, [`Interrupt`]
//! is set: the batch starts no new frame, lets the frames in flight finish (each is
//! written atomically, temporary file + rename, so a frame is either complete or
//! absent), says what finished and exits non-zero ([`Error::Interrupted`]). A second
//! signal exits at once (status 130), as a user pressing Ctrl-C twice expects; its
//! temporary files, like those of a batch killed by SIGKILL, are hidden dot-files that
//! the next run in the same folder removes ([`remove_stale_temporaries`]).

use crate::error::{Error, Result};
use std::path::Path;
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

/// Removes the temporary files that earlier runs left in `dir` when they were killed:
/// names `.{file}.{pid}-{n}.tmp.{ext}` ([`crate::io::write_image`]'s temporaries)
/// whose `{file}` starts with `prefix` and whose process `{pid}` is gone. Returns how
/// many were removed. Files of live processes (another batch writing the same folder)
/// are left alone.
pub fn remove_stale_temporaries(dir: &Path, prefix: &str) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else { return 0 };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = temporary_owner(&name, prefix) else { continue };
        let alive = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        if !alive && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// The pid in a temporary file name `.{file}.{pid}-{n}.tmp.{ext}` whose `{file}`
/// starts with `prefix`; `None` for any other name.
fn temporary_owner(name: &str, prefix: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let (stem, _ext) = rest.rsplit_once(".tmp.")?;
    let (file, owner) = stem.rsplit_once('.')?;
    let (pid, n) = owner.split_once('-')?;
    if !file.starts_with(prefix) || n.parse::<u64>().is_err() {
        return None;
    }
    pid.parse().ok()
}

/// The folder of an output pattern and the file-name text before its frame token
/// (`out/b.####.exr` → `out`, `b.`): the common start of the names of frames 0 and −1
/// (`b.0000.exr`, `b.-0001.exr`).
pub fn output_folder_and_prefix(output: &crate::sequence::FramePattern) -> (std::path::PathBuf, String) {
    let (zero, minus) = (output.path(0), output.path(-1));
    let dir = match zero.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let (a, b) = (name(&zero), name(&minus));
    let common = a.chars().zip(b.chars()).take_while(|(x, y)| x == y).map(|(x, _)| x).collect();
    (dir, common)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folder_and_prefix_of_a_pattern() {
        let p = crate::sequence::FramePattern::parse("out/b.####.exr").unwrap();
        assert_eq!(output_folder_and_prefix(&p), (std::path::PathBuf::from("out"), "b.".to_string()));
        let p = crate::sequence::FramePattern::parse("b_%04d.exr").unwrap();
        assert_eq!(output_folder_and_prefix(&p), (std::path::PathBuf::from("."), "b_".to_string()));
    }

    #[test]
    fn temporary_names() {
        assert_eq!(temporary_owner(".b.1001.exr.4242-7.tmp.exr", "b."), Some(4242));
        assert_eq!(temporary_owner(".b.1001.exr.4242-7.tmp.exr", "c."), None);
        assert_eq!(temporary_owner("b.1001.exr", "b."), None);
        assert_eq!(temporary_owner(".b.1001.exr.x-7.tmp.exr", "b."), None);
        assert_eq!(temporary_owner(".hidden", ""), None);
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        // pid 0 is never a process we could have been; our own pid is alive.
        let stale = dir.path().join(".b.0001.exr.0-1.tmp.exr");
        let ours = dir.path().join(format!(".b.0002.exr.{}-1.tmp.exr", std::process::id()));
        let other = dir.path().join(".c.0001.exr.0-1.tmp.exr");
        for p in [&stale, &ours, &other] {
            std::fs::write(p, b"partial").unwrap();
        }
        // /proc/0 does not exist on Linux.
        assert_eq!(remove_stale_temporaries(dir.path(), "b."), 1);
        assert!(!stale.exists() && ours.exists() && other.exists());
    }
}
