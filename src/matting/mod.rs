//! Brow and lash matting (DESIGN.md "Pre-processing" 2): α and the hair colour F
//! from an image and a trimap, by two methods, and trimaps made from the landmarks.
//!
//! * [`closed_form`]: closed-form matting (Levin, Lischinski, Weiss, PAMI 2008), the
//!   matting Laplacian solved on the unknown pixels by preconditioned CG, with F, B
//!   by multi-level foreground estimation ([`foreground`], Germer et al. 2020).
//!   The default ([`MattingMethod`]).
//! * [`bayesian`]: Bayesian matting (Chuang, Curless, Salesin, Szeliski, CVPR 2001).
//! * [`trimap`]: automatic trimaps from the 68 landmarks.
//!
//! Both methods divide colours by the mean known colour ([`TrimapLabels`]), so α
//! does not depend on exposure and F, B scale with the image.
//!
//! # Why closed-form is the default
//! Measured with `cargo run --release --example prep_report -- /tmp/prep-report`
//! (hair-like strokes composited over four real cheek patches, exact α; the peer is
//! pymatting's closed-form, `shared/peers/matting.py`), 2026-12-14, load average 4.5:
//! SAD/1000 summed over the four patches — Bayesian 0.358 (0.44 s), ours closed-form
//! 0.109 (0.055 s), pymatting closed-form 0.111 (0.063 s). Closed-form is the better
//! model for thin dark strokes over textured skin (every 3×3 window holds two colours
//! on a line; Bayesian's clustered Gaussians need enough solved samples nearby and
//! blur thin strokes), and restricting the solve to the unknown band with an
//! incomplete-Cholesky CG makes it cheaper than Bayesian's per-pixel cluster fits.
//! In the 1024² transfer with every stage on, closed-form matting of the three faces
//! (~30 000 unknowns each with the automatic trimaps) takes ~2 s summed over the
//! threads (1.5–2.2 s over runs at load 2.5–5; Bayesian: ~12 s).

pub mod bayesian;
pub mod closed_form;
pub mod foreground;
pub mod trimap;

pub use bayesian::{bayesian_matte, noise_sigma, MattingOptions};
pub use closed_form::{closed_form_alpha, closed_form_matte, ClosedFormOptions};
pub use foreground::estimate_foreground_background;
pub use trimap::{auto_trimap, HairRegion};

use crate::error::{Error, Result};
use crate::image::{Image, Plane};

/// Result of [`matte`], [`bayesian_matte`], [`closed_form_matte`].
#[derive(Clone, Debug, PartialEq)]
pub struct Matte {
    /// Opacity of the foreground (hair) in [0, 1].
    pub alpha: Plane,
    /// Foreground (hair) colour; the pixel's own colour where α is known.
    pub foreground: Image,
    /// Background (skin) colour; the pixel's own colour where α is known.
    pub background: Image,
}

/// Trimap value of known background, unknown, known foreground.
pub const TRIMAP_BG: f32 = 0.0;
pub const TRIMAP_UNKNOWN: f32 = 0.5;
pub const TRIMAP_FG: f32 = 1.0;

/// Which matting method [`matte`] uses (module docs: why closed-form is the default).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MattingMethod {
    /// Closed-form matting (Levin et al. 2008) with multi-level F, B (Germer et al. 2020).
    #[default]
    ClosedForm,
    /// Bayesian matting (Chuang et al. 2001).
    Bayesian,
}

/// Mattes `img` with `trimap` by `method` with that method's default options.
pub fn matte(img: &Image, trimap: &Plane, method: MattingMethod) -> Result<Matte> {
    match method {
        MattingMethod::ClosedForm => closed_form_matte(img, trimap, &ClosedFormOptions::default()),
        MattingMethod::Bayesian => bayesian_matte(img, trimap, &MattingOptions::default()),
    }
}

/// A trimap read against its image: which pixels are known, their α, the colour scale.
pub(crate) struct TrimapLabels {
    /// Known foreground or background (and finite).
    pub known: Vec<bool>,
    /// 1 at known foreground, 0 elsewhere.
    pub alpha: Vec<f32>,
    /// Whether any pixel is unknown.
    pub any_unknown: bool,
    /// Mean over channels of the mean known colour (1 when that is not positive):
    /// colours are divided by it so α does not depend on exposure.
    pub scale: f64,
}

impl TrimapLabels {
    /// Reads `trimap` (`≤ 0.01` background, `≥ 0.99` foreground, anything between
    /// unknown; non-finite image pixels count as unknown) against `img`.
    ///
    /// Errors: size mismatch; unknown pixels but no known foreground or background.
    pub fn new(img: &Image, trimap: &Plane) -> Result<TrimapLabels> {
        let (w, h) = img.dimensions();
        if (trimap.width(), trimap.height()) != (w, h) {
            return Err(Error::parameter(format!(
                "trimap is {}x{} but the image is {w}x{h}",
                trimap.width(),
                trimap.height()
            )));
        }
        let n = w * h;
        let mut alpha = vec![0.0f32; n];
        let mut known = vec![false; n];
        let (mut has_fg, mut has_bg, mut any_unknown) = (false, false, false);
        let (mut sum, mut cnt) = (0.0f64, 0usize);
        for i in 0..n {
            let t = trimap.data()[i];
            let p = img.pixels()[i];
            let finite = p.iter().all(|v| v.is_finite());
            if t >= 0.99 && finite {
                alpha[i] = 1.0;
                has_fg = true;
            } else if t <= 0.01 && finite {
                has_bg = true;
            } else {
                any_unknown = true;
                continue;
            }
            known[i] = true;
            sum += p.iter().map(|v| *v as f64).sum::<f64>() / 3.0;
            cnt += 1;
        }
        if any_unknown && !(has_fg && has_bg) {
            return Err(Error::parameter(format!(
                "trimap needs both known foreground (white) and known background (black) pixels \
                 around its unknown region; it has {} known foreground",
                if has_fg { "some" } else { "no" }
            )));
        }
        let m = sum / cnt.max(1) as f64;
        let scale = if m > 0.0 && m.is_finite() { m } else { 1.0 };
        Ok(TrimapLabels { known, alpha, any_unknown, scale })
    }
}

/// What is wrong with a user trimap (0 skin, 1 hair, grey unknown), if anything:
/// values outside [0, 1], no unknown band (nothing to matte: a hard 0/1 mask would
/// cut the brows out with jagged edges), or no known hair / no known skin (the
/// colour models have nothing to learn from).
pub fn trimap_problem(t: &Plane) -> Option<String> {
    let (mut fg, mut bg, mut unknown) = (0usize, 0usize, 0usize);
    for v in t.data() {
        if !(v.is_finite() && (0.0..=1.0).contains(v)) {
            return Some(format!("has value {v} outside [0, 1]"));
        }
        if *v >= 0.99 {
            fg += 1;
        } else if *v <= 0.01 {
            bg += 1;
        } else {
            unknown += 1;
        }
    }
    if unknown == 0 {
        return Some(
            "has no unknown region: paint the brow/lash edges grey (0.5) between black skin and white hair"
                .into(),
        );
    }
    if fg == 0 || bg == 0 {
        return Some(format!(
            "needs known hair (white) and known skin (black) pixels; it has {fg} hair and {bg} skin pixels"
        ));
    }
    None
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::colour::ColourSpace;
    use crate::landmarks::{groups, Landmarks};
    use glam::Vec2;
    use trimap::polyline_distance;

    pub(crate) fn hash(x: i64, y: i64, s: u32) -> f32 {
        let mut v = (x as u32).wrapping_mul(0x9e37_79b9) ^ (y as u32).wrapping_mul(0x85eb_ca6b) ^ s;
        v ^= v >> 16;
        v = v.wrapping_mul(0x7feb_352d);
        v ^= v >> 15;
        v = v.wrapping_mul(0x846c_a68b);
        v ^= v >> 16;
        v as f32 / u32::MAX as f32
    }

    /// Value noise with `k` cells across `n` px, smooth (bicubic-like Hermite blend).
    fn value_noise(x: usize, y: usize, n: usize, k: usize, s: u32) -> f32 {
        let (fx, fy) = (x as f32 * k as f32 / n as f32, y as f32 * k as f32 / n as f32);
        let (ix, iy) = (fx.floor() as i64, fy.floor() as i64);
        let (tx, ty) = (fx - ix as f32, fy - iy as f32);
        let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
        let v = |a, b| hash(a, b, s) - 0.5;
        let top = v(ix, iy) * (1.0 - sx) + v(ix + 1, iy) * sx;
        let bot = v(ix, iy + 1) * (1.0 - sx) + v(ix + 1, iy + 1) * sx;
        top * (1.0 - sy) + bot * sy
    }

    /// The peers' matting case (shared/peers/gen_data.py): a wobbly soft-edged
    /// skin-coloured disk over bluish noise, exact α, trimap = α's soft edge plus
    /// an erosion of 2·(n/64)+1 px. Our own noise, same recipe.
    pub(crate) fn soft_disk(n: usize) -> (Image, Plane, Plane) {
        let alpha = Plane::from_fn(n, n, |x, y| {
            let (dx, dy) = (x as f32 - n as f32 / 2.0, y as f32 - n as f32 / 2.0);
            let (th, rr) = (dy.atan2(dx), dx.hypot(dy));
            let r = 0.3 * n as f32 * (1.0 + 0.08 * (5.0 * th).sin() + 0.04 * (13.0 * th).sin());
            let e = ((r - rr) / (0.04 * n as f32) + 0.5).clamp(0.0, 1.0);
            e * e * (3.0 - 2.0 * e)
        });
        let img = Image::from_fn(n, n, ColourSpace::LinRec709, |x, y| {
            let f =
                0.8 + 0.25 * (0.5 + 0.7 * value_noise(x, y, n, 4, 1) + 0.35 * value_noise(x, y, n, 16, 2));
            let b = 0.5 + 0.7 * value_noise(x, y, n, 8, 3) + 0.35 * value_noise(x, y, n, 64, 4);
            let a = alpha.get(x, y);
            let fgc = [0.85, 0.62, 0.5];
            let bgc = [0.5, 0.6, 0.8];
            [0, 1, 2].map(|c| {
                let bn = b + 0.05 * 3.46 * (hash(x as i64, y as i64, 10 + c as u32) - 0.5);
                let fnn = f + 0.01 * 3.46 * (hash(x as i64, y as i64, 20 + c as u32) - 0.5);
                (a * fnn * fgc[c] + (1.0 - a) * bn * bgc[c]).clamp(0.0, 1.0)
            })
        });
        let e = (n / 64) as isize;
        let trimap = Plane::from_fn(n, n, |x, y| {
            let (mut all_fg, mut all_bg) = (true, true);
            for dy in -e..=e {
                for dx in -e..=e {
                    let (xx, yy) = (
                        (x as isize + dx).clamp(0, n as isize - 1),
                        (y as isize + dy).clamp(0, n as isize - 1),
                    );
                    let a = alpha.get(xx as usize, yy as usize);
                    all_fg &= a >= 0.999;
                    all_bg &= a <= 0.001;
                }
            }
            if all_fg {
                1.0
            } else if all_bg {
                0.0
            } else {
                0.5
            }
        });
        (img, trimap, alpha)
    }

    pub(crate) fn errors(alpha: &Plane, truth: &Plane, trimap: &Plane) -> (f64, f64, usize) {
        let (mut sad, mut se, mut n) = (0.0f64, 0.0f64, 0usize);
        for ((a, t), m) in alpha.data().iter().zip(truth.data()).zip(trimap.data()) {
            let d = (*a - *t) as f64;
            sad += d.abs();
            if *m > 0.0 && *m < 1.0 {
                se += d * d;
                n += 1;
            }
        }
        (sad, se / n.max(1) as f64, n)
    }

    /// A plausible 68-point layout (shared/peers/gen_data.py `template68`) placed in
    /// a `size`² image.
    pub(crate) fn template_landmarks(size: f32) -> Landmarks {
        let mut pts = Vec::new();
        for i in 0..17 {
            let t = std::f32::consts::PI * (1.0 - i as f32 / 16.0);
            pts.push(Vec2::new(0.5 + 0.5 * t.cos(), 0.3 + 0.7 * t.sin()));
        }
        for x0 in [0.12, 0.58] {
            for i in 0..5 {
                let u = i as f32 / 4.0;
                pts.push(Vec2::new(x0 + 0.30 * u, 0.25 - 0.05 * (std::f32::consts::PI * u).sin()));
            }
        }
        for i in 0..4 {
            pts.push(Vec2::new(0.5, 0.33 + 0.22 * i as f32 / 3.0));
        }
        for (i, y) in [0.62, 0.635, 0.645, 0.635, 0.62].into_iter().enumerate() {
            pts.push(Vec2::new(0.40 + 0.05 * i as f32, y));
        }
        for cx in [0.29, 0.71] {
            for a in [180.0f32, 120.0, 60.0, 0.0, -60.0, -120.0] {
                let a = a.to_radians();
                pts.push(Vec2::new(cx + 0.08 * a.cos(), 0.36 - 0.03 * a.sin()));
            }
        }
        for i in 0..12 {
            let a = (180.0 - 30.0 * i as f32).to_radians();
            pts.push(Vec2::new(0.5 + 0.18 * a.cos(), 0.8 - 0.07 * a.sin()));
        }
        for i in 0..8 {
            let a = (180.0 - 45.0 * i as f32).to_radians();
            pts.push(Vec2::new(0.5 + 0.12 * a.cos(), 0.8 - 0.03 * a.sin()));
        }
        let lm = Landmarks::new(pts).expect("68 points");
        lm.map(|p| Vec2::new(size * (0.15 + 0.7 * p.x), size * (0.1 + 0.8 * p.y)))
    }

    /// α does not depend on exposure (×8), F scales with it, for both methods.
    #[test]
    fn exposure_invariant_alpha() {
        let (img, trimap, _) = soft_disk(64);
        for (method, tol) in [(MattingMethod::ClosedForm, 1e-4), (MattingMethod::Bayesian, 1e-3)] {
            let a = matte(&img, &trimap, method).unwrap();
            let b = matte(&img.scaled(8.0), &trimap, method).unwrap();
            let maxd =
                a.alpha.data().iter().zip(b.alpha.data()).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
            assert!(maxd < tol, "{method:?}: max α difference {maxd}");
            for (p, q) in a.foreground.pixels().iter().zip(b.foreground.pixels()) {
                for c in 0..3 {
                    assert!(
                        (p[c] * 8.0 - q[c]).abs() <= 1e-2 * (8.0 + q[c].abs()),
                        "{method:?}: {p:?} {q:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn mattes_a_drawn_brow_from_the_auto_trimap() {
        // Dark hair strands of soft edges drawn along the brows' centre lines, on skin.
        let n = 300;
        let lm = template_landmarks(n as f32);
        let iod = lm.iod();
        let mut lines = Vec::new();
        for (brow, eye) in [(groups::BROW_R, groups::EYE_R), (groups::BROW_L, groups::EYE_L)] {
            let s = (lm.centroid(eye) - lm.centroid(brow.clone())).normalize() * 0.05 * iod;
            lines.push(lm.points()[brow].iter().map(|q| *q + s).collect::<Vec<_>>());
        }
        let half = 0.05 * iod;
        let truth = Plane::from_fn(n, n, |x, y| {
            let p = Vec2::new(x as f32, y as f32);
            let d = lines.iter().map(|l| polyline_distance(p, l)).fold(f32::INFINITY, f32::min);
            // Soft edge 3 px wide around a band of half-width 0.05·iod.
            ((half - d) / 3.0 + 0.5).clamp(0.0, 1.0)
        });
        let img = Image::from_fn(n, n, ColourSpace::LinRec709, |x, y| {
            let a = truth.get(x, y);
            let skin = [0.62, 0.42, 0.33].map(|v| v * (1.0 + 0.1 * (hash(x as i64, y as i64, 5) - 0.5)));
            let hair = [0.05, 0.035, 0.03];
            [0, 1, 2].map(|c| a * hair[c] + (1.0 - a) * skin[c])
        });
        let tri = auto_trimap(&lm, n, n, HairRegion::Brows);
        for method in [MattingMethod::ClosedForm, MattingMethod::Bayesian] {
            let m = matte(&img, &tri, method).unwrap();
            let (sad, mse, k) = errors(&m.alpha, &truth, &tri);
            eprintln!("drawn brows, {method:?}: {k} unknown px, SAD {sad:.1}, MSE unknown {mse:.2e}");
            assert!(mse < 5e-3, "{method:?}: MSE {mse}");
        }
    }
}
