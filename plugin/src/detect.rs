//! Landmarks for a clip whose landmark file parameter is empty: detected on the clip's
//! image by the core's face detector (issue 8; feature `detect`, models found as the
//! CLI finds them: `$COSMETIC_MODELS`, else `$XDG_CACHE_HOME/cosmetic/models`, else
//! `~/.cache/cosmetic/models`, see `cosmetic::detect::models::models_dir`).
//!
//! Detection costs tens of milliseconds a face, more than a slider re-render, so the
//! result is kept per instance, keyed on the digest of the image as the host gave it
//! ([`crate::pixels::digest_image`]): re-renders of an unchanged frame (a slider drag)
//! find it; a new frame or an upstream change is detected again. Detection failures
//! (no face, a face too small) are kept too; a missing or corrupt model is not (so
//! models fetched later are used without reloading the plugin). The largest face is
//! used; a landmark file chooses another.
//!
//! Without the feature, an empty landmark parameter is an error that asks for the file.

use crate::cache::Digest;
use crate::host::{Failure, HostImage, HostResult};
use cosmetic::landmarks::Landmarks;
use std::sync::{Mutex, PoisonError};

/// Detections kept per instance (most recent first).
const KEPT: usize = 16;

type Detected = Result<Landmarks, String>;

/// The detections of one instance, by image digest.
#[derive(Default)]
pub struct DetectCache {
    entries: Mutex<Vec<(u64, Detected)>>,
}

impl DetectCache {
    /// The 68 points of the largest face in `img`, in the top-down pixel grid of its
    /// bounds (what [`crate::pixels::read_image`] of `img.bounds` gives). `clip` and
    /// `param_id` name the clip and its landmark parameter in messages.
    pub fn landmarks(
        &self,
        img: &HostImage,
        clip: &str,
        param_id: &str,
        frame: i64,
        abort: &dyn Fn() -> bool,
    ) -> HostResult<Landmarks> {
        let mut d = Digest::default();
        crate::pixels::digest_image(&mut d, img, img.bounds);
        let key = d.finish();
        let found = {
            let mut entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
            entries.iter().position(|(k, _)| *k == key).map(|i| {
                let e = entries.remove(i);
                entries.insert(0, e.clone());
                e.1
            })
        };
        let result = match found {
            Some(r) => r,
            None => {
                let r = detect(img, clip, param_id, frame, abort)?;
                let mut entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
                entries.insert(0, (key, r.clone()));
                entries.truncate(KEPT);
                r
            }
        };
        result.map_err(Failure::user)
    }

    /// Number of detections kept.
    pub fn len(&self) -> usize {
        self.entries.lock().unwrap_or_else(PoisonError::into_inner).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The message for a clip without a landmark file, before `why`.
fn set_file(clip: &str, param_id: &str) -> String {
    format!(
        "set {clip} Landmarks ({param_id}): a 68-point .pts/.json file for the {clip} face (#### = frame \
         number), or tick Pre-aligned"
    )
}

/// Runs the detector: `Ok(Err(message))` for what detection found wrong with the
/// image (kept), `Err` for what is wrong with the set-up or an abort (not kept).
#[cfg(feature = "detect")]
fn detect(
    img: &HostImage,
    clip: &str,
    param_id: &str,
    frame: i64,
    abort: &dyn Fn() -> bool,
) -> HostResult<Detected> {
    let what = format!("{clip} clip, frame {frame}");
    let detector = cosmetic::detect::shared(None).map_err(|e| {
        Failure::user(format!("{}; face detection for the {what} cannot run: {e}", set_file(clip, param_id)))
    })?;
    let image = crate::pixels::read_image(img, img.bounds, abort).ok_or_else(crate::effect::aborted)?;
    // The largest face (only it fitted). What the image has wrong (no face, too small:
    // a landmarks error) is a result kept for the image; a failure of the nets is a
    // render error.
    Ok(match detector.face(&image, Some(0), std::path::Path::new(&what)) {
        Ok(f) => Ok(f.landmarks()),
        Err(e @ cosmetic::error::Error::Landmarks { .. }) => {
            Err(format!("{e}; or {}", set_file(clip, param_id)))
        }
        Err(e) => return Err(Failure::user(format!("face detection on the {what} failed: {e}"))),
    })
}

#[cfg(not(feature = "detect"))]
fn detect(
    _img: &HostImage,
    clip: &str,
    param_id: &str,
    _frame: i64,
    _abort: &dyn Fn() -> bool,
) -> HostResult<Detected> {
    Err(Failure::user(set_file(clip, param_id)))
}
