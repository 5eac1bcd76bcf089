//! Per-instance cache of staged transfers ([`cosmetic::pipeline::Staged`]): the warps,
//! masks, mattes and pre-processing of one frame's inputs, so that dragging an amount,
//! texture or cover slider re-renders with only the per-pixel steps and (when texture
//! is not 1) the Poisson solve (issue 6 "Speed").
//!
//! Keyed on what the staging depends on: a digest of the pixels of Source, Before and
//! After as read (so an upstream change at the same frame is seen), the landmarks as
//! mapped into the render's pixel grid (covers the landmark files and the render
//! scale), the mode (pre-aligned, warped, style file with its size and mtime), and
//! the core parameters outside amount/texture/cover ([`staging_params`]).
//!
//! Thread-safe: a mutex guards the list; each entry has its own mutex, so concurrent
//! renders of one key stage it once (the others wait), while renders of other keys run
//! in parallel. Bounded: entries are dropped oldest-first while the cache holds more
//! than its byte budget (`COSMETIC_OFX_CACHE_MB`, default 1024 MiB per instance), but
//! the newest entry is always kept.

use cosmetic::landmarks::Landmarks;
use cosmetic::pipeline::{staging_params, Params, Staged};
use cosmetic::style::Style;
use cosmetic::Image;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::SystemTime;

/// Default byte budget of one instance's cache.
pub const DEFAULT_BUDGET_MB: usize = 1024;

/// What a staged transfer was made from.
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    digest: u64,
    staging: Params,
}

impl Key {
    /// A key from the digest of the inputs ([`Digest`]) and the parameters.
    pub fn new(digest: u64, params: &Params) -> Key {
        Key { digest, staging: staging_params(params) }
    }
}

type Slot = Arc<Mutex<Option<Arc<Staged>>>>;

/// The cache of one instance.
pub struct StageCache {
    entries: Mutex<Vec<(Key, Slot)>>,
    budget: usize,
}

impl Default for StageCache {
    fn default() -> Self {
        let mb = std::env::var("COSMETIC_OFX_CACHE_MB")
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .unwrap_or(DEFAULT_BUDGET_MB);
        StageCache::with_budget(mb.saturating_mul(1 << 20))
    }
}

impl StageCache {
    pub fn with_budget(bytes: usize) -> StageCache {
        StageCache { entries: Mutex::new(Vec::new()), budget: bytes }
    }

    /// The staged transfer for `key`, made by `stage` when not cached. A failed staging
    /// is not cached (the next render tries again).
    pub fn get_or_stage<E>(
        &self,
        key: Key,
        stage: impl FnOnce() -> Result<Staged, E>,
    ) -> Result<Arc<Staged>, E> {
        let slot = {
            let mut entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
            let slot = match entries.iter().position(|(k, _)| *k == key) {
                // Most recently used last.
                Some(i) => entries.remove(i).1,
                None => Arc::new(Mutex::new(None)),
            };
            entries.push((key, slot.clone()));
            slot
        };
        let staged = {
            // A panic while staging leaves the slot empty: staging again is safe.
            let mut s = slot.lock().unwrap_or_else(PoisonError::into_inner);
            match &*s {
                Some(staged) => staged.clone(),
                None => {
                    let staged = Arc::new(stage()?);
                    *s = Some(staged.clone());
                    staged
                }
            }
        };
        self.evict();
        Ok(staged)
    }

    /// Drops the oldest filled entries while over budget, keeping the newest.
    fn evict(&self) {
        let mut entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        let size = |slot: &Slot| {
            // An entry being staged right now holds nothing yet (and is not waited for).
            slot.try_lock().ok().and_then(|s| s.as_ref().map(|s| s.approx_bytes())).unwrap_or(0)
        };
        let mut total: usize = entries.iter().map(|(_, s)| size(s)).sum();
        while total > self.budget && entries.len() > 1 {
            let (_, oldest) = entries.remove(0);
            total = total.saturating_sub(size(&oldest));
        }
    }

    /// Number of entries (staged or being staged).
    pub fn len(&self) -> usize {
        self.entries.lock().unwrap_or_else(PoisonError::into_inner).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A fast 64-bit digest of the staging inputs (not cryptographic: it tells frames
/// apart, it does not defend against crafted collisions). Four independent
/// multiply-rotate lanes over the `f32` bit patterns, folded at the end.
pub struct Digest {
    lanes: [u64; 4],
    n: u64,
}

const K: [u64; 4] =
    [0x9E37_79B9_7F4A_7C15, 0xC2B2_AE3D_27D4_EB4F, 0x1656_67B1_9E37_79F9, 0x85EB_CA77_C2B2_AE63];

impl Default for Digest {
    fn default() -> Self {
        Digest { lanes: K, n: 0 }
    }
}

impl Digest {
    fn mix(lane: u64, v: u64, k: u64) -> u64 {
        (lane ^ v).wrapping_mul(k).rotate_left(29)
    }

    /// Adds a run of 32-bit words.
    pub fn words(&mut self, w: impl Iterator<Item = u32>) -> &mut Self {
        let mut buf = [0u64; 4];
        let mut i = 0;
        for (j, v) in w.enumerate() {
            buf[(j / 2) % 4] |= (v as u64) << (32 * (j % 2));
            i = j + 1;
            if i % 8 == 0 {
                for l in 0..4 {
                    self.lanes[l] = Self::mix(self.lanes[l], buf[l], K[l]);
                }
                buf = [0; 4];
            }
        }
        if i % 8 != 0 {
            for l in 0..4 {
                self.lanes[l] = Self::mix(self.lanes[l], buf[l], K[l]);
            }
        }
        self.n = self.n.wrapping_add(i as u64);
        self.u64(i as u64)
    }

    /// Adds a run of floats (their bit patterns), eight at a time.
    pub fn floats(&mut self, v: &[f32]) -> &mut Self {
        let mut chunks = v.chunks_exact(8);
        let mut lanes = self.lanes;
        for c in &mut chunks {
            for k in 0..4 {
                let w = (c[2 * k].to_bits() as u64) | ((c[2 * k + 1].to_bits() as u64) << 32);
                lanes[k] = Self::mix(lanes[k], w, K[k]);
            }
        }
        self.lanes = lanes;
        self.n = self.n.wrapping_add((v.len() - chunks.remainder().len()) as u64);
        self.words(chunks.remainder().iter().map(|x| x.to_bits()))
    }

    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.lanes[0] = Self::mix(self.lanes[0], v, K[1]);
        self.lanes[1] = Self::mix(self.lanes[1], v.rotate_left(17), K[2]);
        self
    }

    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.words(b.chunks(4).map(|c| c.iter().rev().fold(0u32, |a, x| (a << 8) | *x as u32)));
        self.u64(b.len() as u64)
    }

    /// An image: size, colour space, pixels and alpha.
    pub fn image(&mut self, img: &Image) -> &mut Self {
        self.u64(img.width() as u64).u64(img.height() as u64).bytes(img.space.to_string().as_bytes());
        self.floats(img.pixels().as_flattened());
        match img.alpha() {
            Some(a) => self.u64(1).floats(a),
            None => self.u64(0),
        }
    }

    pub fn landmarks(&mut self, lm: Option<&Landmarks>) -> &mut Self {
        match lm {
            Some(l) => self.u64(1).words(l.points().iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits()])),
            None => self.u64(0),
        }
    }

    pub fn finish(&self) -> u64 {
        let mut h = self.n;
        for (l, k) in self.lanes.iter().zip(K) {
            h = (h ^ l.rotate_left(31)).wrapping_mul(k);
        }
        h ^ (h >> 32)
    }
}

/// The style file last read by one instance, so a render does not re-read it: kept
/// while its path, size and modification time stay the same.
#[derive(Default)]
pub struct StyleCache {
    last: Mutex<Option<(StyleId, Arc<Style>)>>,
}

/// A style file as seen on disk.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct StyleId {
    pub path: PathBuf,
    pub len: u64,
    pub modified: Option<SystemTime>,
}

impl StyleId {
    /// The file's identity, or the reason it cannot be read.
    pub fn of(path: &Path) -> std::io::Result<StyleId> {
        let m = std::fs::metadata(path)?;
        Ok(StyleId { path: path.to_path_buf(), len: m.len(), modified: m.modified().ok() })
    }

    /// A digest of the identity (part of a [`Key`]).
    pub fn digest(&self) -> u64 {
        let t = self.modified.and_then(|t| t.duration_since(SystemTime::UNIX_EPOCH).ok()).unwrap_or_default();
        Digest::default()
            .bytes(self.path.as_os_str().as_encoded_bytes())
            .u64(self.len)
            .u64(t.as_secs())
            .u64(t.subsec_nanos() as u64)
            .finish()
    }
}

impl StyleCache {
    /// The style at `id`, read with `read` unless it is the one read last.
    pub fn get_or_read(
        &self,
        id: &StyleId,
        read: impl FnOnce() -> cosmetic::Result<Style>,
    ) -> cosmetic::Result<Arc<Style>> {
        let mut last = self.last.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((k, s)) = &*last {
            if k == id {
                return Ok(s.clone());
            }
        }
        let s = Arc::new(read()?);
        *last = Some((id.clone(), s.clone()));
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cosmetic::Error;
    use std::sync::atomic::{AtomicUsize, Ordering};

    type R = cosmetic::Result<Staged>;

    #[test]
    fn digest_tells_inputs_apart() {
        let d = |w: &[u32]| Digest::default().words(w.iter().copied()).finish();
        assert_eq!(d(&[1, 2, 3]), d(&[1, 2, 3]));
        assert_ne!(d(&[1, 2, 3]), d(&[1, 2, 4]));
        assert_ne!(d(&[1, 2, 3]), d(&[1, 2, 3, 0]));
        assert_ne!(d(&[0; 9]), d(&[0; 8]));
        let mut big: Vec<u32> = (0..1000).collect();
        let before = d(&big);
        big[777] ^= 1;
        assert_ne!(before, d(&big));
        assert_ne!(Digest::default().bytes(b"a.pts").finish(), Digest::default().bytes(b"b.pts").finish());
        let f = |v: &[f32]| Digest::default().floats(v).finish();
        let mut big: Vec<f32> = (0..1001).map(|i| i as f32 * 0.25).collect();
        let before = f(&big);
        for i in [0, 7, 8, 999, 1000] {
            big[i] += 1.0;
            assert_ne!(before, f(&big), "change at {i}");
            big[i] -= 1.0;
        }
        assert_eq!(before, f(&big));
        assert_ne!(f(&[0.0; 16]), f(&[0.0; 17]));
    }

    fn tiny() -> Staged {
        let img = Image::from_fn(4, 4, cosmetic::colour::ColourSpace::LinRec709, |x, y| {
            [0.2 + 0.01 * x as f32, 0.3, 0.1 + 0.01 * y as f32]
        });
        Staged::aligned(&img, &img, &img, None, &Params::default()).unwrap()
    }

    #[test]
    fn stages_once_per_key_and_not_on_failure() {
        let cache = StageCache::with_budget(usize::MAX);
        let calls = AtomicUsize::new(0);
        let stage = || -> R {
            calls.fetch_add(1, Ordering::SeqCst);
            Ok(tiny())
        };
        let p = Params::default();
        let a = cache.get_or_stage(Key::new(1, &p), stage).unwrap();
        let b = cache.get_or_stage(Key::new(1, &p), || -> R { unreachable!("cached") }).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(calls.load(Ordering::SeqCst), 1);
        // Another amount is the same staging; another pre-processing is not.
        let mut q = p.clone();
        q.skin.amount = 0.3;
        assert!(cache.get_or_stage(Key::new(1, &q), || -> R { unreachable!("same staging") }).is_ok());
        q.prep.specular = None;
        assert!(cache.get_or_stage(Key::new(1, &q), || -> R { Err(Error::parameter("nope")) }).is_err());
        cache.get_or_stage(Key::new(1, &q), stage).unwrap();
        assert_eq!(calls.load(Ordering::SeqCst), 2);
    }

    #[test]
    fn bounded_keeps_the_newest() {
        let one = tiny().approx_bytes();
        let cache = StageCache::with_budget(2 * one);
        let p = Params::default();
        for k in 0..5 {
            cache.get_or_stage(Key::new(k, &p), || -> R { Ok(tiny()) }).unwrap();
        }
        assert_eq!(cache.len(), 2);
        // The two newest (3, 4) are the ones kept.
        cache.get_or_stage(Key::new(4, &p), || -> R { unreachable!("kept") }).unwrap();
        cache.get_or_stage(Key::new(3, &p), || -> R { unreachable!("kept") }).unwrap();
        let zero = StageCache::with_budget(0);
        zero.get_or_stage(Key::new(0, &p), || -> R { Ok(tiny()) }).unwrap();
        zero.get_or_stage(Key::new(1, &p), || -> R { Ok(tiny()) }).unwrap();
        assert_eq!(zero.len(), 1, "the newest always stays");
    }

    #[test]
    fn concurrent_renders_of_one_key_stage_once() {
        let cache = StageCache::with_budget(usize::MAX);
        let calls = AtomicUsize::new(0);
        let p = Params::default();
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| {
                    cache
                        .get_or_stage(Key::new(9, &p), || -> R {
                            calls.fetch_add(1, Ordering::SeqCst);
                            std::thread::sleep(std::time::Duration::from_millis(20));
                            Ok(tiny())
                        })
                        .unwrap()
                });
            }
        });
        assert_eq!(calls.load(Ordering::SeqCst), 1);
    }
}
