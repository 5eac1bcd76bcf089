//! Brow and lash matting (DESIGN.md "Pre-processing" 2): **Bayesian matting**
//! (Chuang, Curless, Salesin, Szeliski, CVPR 2001) from an image and a trimap, and
//! [`auto_trimap`], trimaps made from the 68 landmarks.
//!
//! # Method (Chuang et al. 2001, §2)
//! Each unknown pixel `C = αF + (1−α)B` is solved for the MAP `(F, B, α)`:
//! * **Samples.** Foreground samples are the known-foreground and already-solved
//!   pixels of a window around it, weighted `α²·g` (`(1−α)²·g` for background),
//!   `g` a spatial Gaussian falloff (σ = 8 px in the paper); the window grows until
//!   it holds enough samples of each kind.
//! * **Clusters.** The weighted samples are split into a few Gaussian clusters by
//!   Orchard–Bouman splitting (Orchard & Bouman 1991, as Chuang §2): repeatedly
//!   split the cluster of largest covariance eigenvalue through its mean,
//!   perpendicular to that eigenvector.
//! * **Solve.** For each pair of F and B clusters, alternate the 6×6 linear solve
//!   for F, B at fixed α (Chuang eq. 9) and the projection for α at fixed F, B
//!   (eq. 10) until α settles; keep the pair of largest log-likelihood
//!   `L(C|F,B,α) + L(F) + L(B)` (eqs. 2–7).
//! * **Order.** Unknown pixels are processed from the known region inward
//!   ("onion peel", §2): in rings of equal chessboard distance to the known pixels.
//!   A ring is solved in parallel from the rings before it only, so the result does
//!   not depend on the thread count.
//!
//! Colours are divided by the mean of the known pixels before solving and F, B are
//! scaled back, so α is exposure invariant and F, B scale with the image.
//!
//! Measured on the peers' own inputs (`shared/peers/gen_data.py`, soft disk over
//! noise; 2-core box shared with other builds, release build): 512², 40 548
//! unknown px: SAD/1000 0.81, MSE 1.1e-3, 1.8 s CPU (3.5–5 s wall under load);
//! 1024²: 3.57, 1.3e-3, 17.5 s wall. pymatting (peers README):
//! closed-form 0.92 / 1.4e-3 and 4.44 / 2.2e-3, shared matting 0.56 / 6.3e-4 and
//! 2.39 / 6.2e-4. So: more accurate than closed-form here, less than shared
//! matting, and 3–8× slower than either.

use super::{Matte, TrimapLabels};
use crate::error::{Error, Result};
use crate::image::{Image, Plane};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// Parameters of [`bayesian_matte`].
#[derive(Clone, Debug, PartialEq)]
pub struct MattingOptions {
    /// Camera noise σ_C (Chuang eq. 3), as a fraction of the mean known colour;
    /// `None`: estimated from the known pixels ([`noise_sigma`]).
    pub sigma_c: Option<f32>,
    /// Initial half-size of the sample window (pixels).
    pub window_radius: usize,
    /// Largest half-size the window grows to when samples are scarce.
    pub max_window_radius: usize,
    /// σ of the spatial falloff of sample weights (pixels; 8 in Chuang §2).
    pub falloff_sigma: f32,
    /// Most clusters per side (foreground, background).
    pub max_clusters: usize,
    /// Fewest samples of each side before the window stops growing.
    pub min_samples: usize,
    /// Largest number of F,B / α alternations per cluster pair.
    pub max_iterations: usize,
}

impl Default for MattingOptions {
    fn default() -> Self {
        MattingOptions {
            sigma_c: None,
            window_radius: 12,
            max_window_radius: 64,
            falloff_sigma: 8.0,
            max_clusters: 3,
            min_samples: 20,
            max_iterations: 30,
        }
    }
}

/// A weighted Gaussian cluster of colour samples.
#[derive(Clone, Debug)]
struct Cluster {
    mean: DVec3,
    inv_cov: DMat3,
}

/// One weighted colour sample.
#[derive(Clone, Copy, Debug)]
struct Sample {
    c: DVec3,
    w: f64,
}

/// Weighted mean and covariance (Chuang eqs. 5–6) of samples.
fn mean_cov(s: &[Sample]) -> (DVec3, DMat3, f64) {
    let wsum: f64 = s.iter().map(|x| x.w).sum();
    let mean = s.iter().fold(DVec3::ZERO, |a, x| a + x.c * x.w) / wsum;
    let mut cov = DMat3::ZERO;
    for x in s {
        let d = x.c - mean;
        cov += DMat3::from_cols(d * d.x, d * d.y, d * d.z) * x.w;
    }
    (mean, cov * (1.0 / wsum), wsum)
}

/// Largest eigenpair of a symmetric positive semi-definite 3×3 matrix (power
/// iteration, started from the column of largest norm).
fn principal(m: DMat3) -> (f64, DVec3) {
    let mut v = [m.x_axis, m.y_axis, m.z_axis]
        .into_iter()
        .max_by(|a, b| a.length_squared().total_cmp(&b.length_squared()))
        .unwrap_or(DVec3::X);
    if v.length_squared() < 1e-300 {
        return (0.0, DVec3::X);
    }
    v = v.normalize();
    for _ in 0..40 {
        let n = m * v;
        let l = n.length();
        if l < 1e-300 {
            return (0.0, v);
        }
        v = n / l;
    }
    (v.dot(m * v), v)
}

/// Orchard–Bouman clustering (Orchard & Bouman 1991; Chuang §2): split the cluster
/// with the largest eigenvalue through its mean until `k` clusters or the largest
/// eigenvalue is below `min_var`. Each covariance gets `reg·I` added.
fn orchard_bouman(samples: Vec<Sample>, k: usize, min_var: f64, reg: f64) -> Vec<Cluster> {
    let mut groups = vec![samples];
    loop {
        let stats: Vec<(f64, DVec3, DVec3)> = groups
            .iter()
            .map(|g| {
                let (mean, cov, _) = mean_cov(g);
                let (l, e) = principal(cov);
                (l, e, mean)
            })
            .collect();
        let (imax, &(lmax, e, mean)) =
            stats.iter().enumerate().max_by(|a, b| a.1 .0.total_cmp(&b.1 .0)).expect("at least one group");
        if groups.len() >= k || lmax < min_var {
            break;
        }
        let g = groups.swap_remove(imax);
        let (left, right): (Vec<Sample>, Vec<Sample>) =
            g.into_iter().partition(|s| (s.c - mean).dot(e) <= 0.0);
        if left.is_empty() || right.is_empty() {
            groups.push(if left.is_empty() { right } else { left });
            break;
        }
        groups.push(left);
        groups.push(right);
    }
    groups
        .iter()
        .map(|g| {
            let (mean, cov, _) = mean_cov(g);
            let cov = cov + DMat3::IDENTITY * reg;
            Cluster { mean, inv_cov: cov.inverse() }
        })
        .collect()
}

/// Solves the 6×6 system `m x = b` by Gaussian elimination with partial pivoting.
fn solve6(mut m: [[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
    for col in 0..6 {
        let piv = (col..6).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[piv][col].abs() < 1e-300 {
            return None;
        }
        m.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..6 {
            let f = m[row][col] / m[col][col];
            if f != 0.0 {
                let pivot_row = m[col];
                for (v, p) in m[row].iter_mut().zip(pivot_row).skip(col) {
                    *v -= f * p;
                }
                b[row] -= f * b[col];
            }
        }
    }
    let mut x = [0.0; 6];
    for row in (0..6).rev() {
        let mut s = b[row];
        for k in row + 1..6 {
            s -= m[row][k] * x[k];
        }
        x[row] = s / m[row][row];
    }
    Some(x)
}

/// MAP `(F, B, α, L)` for one cluster pair (Chuang eqs. 9–10, alternated).
fn solve_pair(
    c: DVec3,
    f: &Cluster,
    b: &Cluster,
    alpha0: f64,
    sc2: f64,
    iters: usize,
) -> (DVec3, DVec3, f64, f64) {
    let mut alpha = alpha0;
    let (mut fv, mut bv) = (f.mean, b.mean);
    let fm = f.inv_cov * f.mean;
    let bm = b.inv_cov * b.mean;
    for _ in 0..iters {
        // Chuang eq. 9: [Σ_F⁻¹ + Iα²/σ_C², Iα(1−α)/σ_C²; Iα(1−α)/σ_C², Σ_B⁻¹ + I(1−α)²/σ_C²]·[F; B]
        //             = [Σ_F⁻¹F̄ + Cα/σ_C²; Σ_B⁻¹B̄ + C(1−α)/σ_C²].
        let mut m = [[0.0; 6]; 6];
        let (fi, bi) = (f.inv_cov.to_cols_array_2d(), b.inv_cov.to_cols_array_2d());
        for r in 0..3 {
            for k in 0..3 {
                m[r][k] = fi[k][r];
                m[r + 3][k + 3] = bi[k][r];
            }
            m[r][r] += alpha * alpha / sc2;
            m[r][r + 3] = alpha * (1.0 - alpha) / sc2;
            m[r + 3][r] = alpha * (1.0 - alpha) / sc2;
            m[r + 3][r + 3] += (1.0 - alpha) * (1.0 - alpha) / sc2;
        }
        let rhs_f = fm + c * (alpha / sc2);
        let rhs_b = bm + c * ((1.0 - alpha) / sc2);
        let Some(x) = solve6(m, [rhs_f.x, rhs_f.y, rhs_f.z, rhs_b.x, rhs_b.y, rhs_b.z]) else {
            break;
        };
        fv = DVec3::new(x[0], x[1], x[2]);
        bv = DVec3::new(x[3], x[4], x[5]);
        // Chuang eq. 10: α = (C − B)·(F − B) / ‖F − B‖².
        let d = fv - bv;
        let dd = d.length_squared();
        let new_alpha = if dd > 1e-12 { ((c - bv).dot(d) / dd).clamp(0.0, 1.0) } else { alpha };
        let change = (new_alpha - alpha).abs();
        alpha = new_alpha;
        if change < 1e-5 {
            break;
        }
    }
    // Chuang eqs. 3–4: L(C|F,B,α) = −‖C − αF − (1−α)B‖²/σ_C², L(F) = −½(F−F̄)ᵀΣ_F⁻¹(F−F̄).
    let r = c - fv * alpha - bv * (1.0 - alpha);
    let (df, db) = (fv - f.mean, bv - b.mean);
    let l = -r.length_squared() / sc2 - 0.5 * df.dot(f.inv_cov * df) - 0.5 * db.dot(b.inv_cov * db);
    (fv, bv, alpha, l)
}

/// Bayesian matting (module docs) of `img` with a trimap (`≤ 0.01` background,
/// `≥ 0.99` foreground, anything between unknown).
///
/// Errors: size mismatch, a trimap with unknown pixels but no known foreground or
/// no known background, or non-finite options.
pub fn bayesian_matte(img: &Image, trimap: &Plane, opts: &MattingOptions) -> Result<Matte> {
    let (w, h) = img.dimensions();
    let sigma_ok = match opts.sigma_c {
        Some(s) => s.is_finite() && s > 0.0,
        None => true,
    };
    if !(sigma_ok && opts.falloff_sigma.is_finite() && opts.falloff_sigma > 0.0) {
        return Err(Error::parameter("matting: sigma_c and falloff_sigma must be finite and > 0"));
    }
    let n = w * h;
    let labels = TrimapLabels::new(img, trimap)?;
    // `solved`: known or already solved (module docs, "Order").
    let (mut alpha, mut solved, scale) = (labels.alpha, labels.known, labels.scale);
    let mut fg = img.pixels().to_vec();
    let mut bg = img.pixels().to_vec();
    let unit = |a: Vec<f32>| Plane::from_vec(w, h, a).expect("size");
    if !labels.any_unknown {
        let fgi = Image::from_rgb(w, h, fg, img.space)?;
        let bgi = Image::from_rgb(w, h, bg, img.space)?;
        return Ok(Matte { alpha: unit(alpha), foreground: fgi, background: bgi });
    }
    let sigma_c = match opts.sigma_c {
        Some(s) => s as f64,
        // Estimated noise relative to the normalisation scale, floored at 0.5 %.
        None => (noise_sigma(img, &solved) / scale).max(0.005),
    };
    let sc2 = sigma_c * sigma_c;
    let px = |p: [f32; 3]| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) / scale;

    // Onion-peel rings: chessboard distance to the known pixels (multi-source BFS).
    let mut ring = vec![u32::MAX; n];
    let mut queue = std::collections::VecDeque::new();
    for i in 0..n {
        if solved[i] {
            ring[i] = 0;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        for dy in -1..=1isize {
            for dx in -1..=1isize {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                    continue;
                }
                let j = ny as usize * w + nx as usize;
                if ring[j] == u32::MAX {
                    ring[j] = ring[i] + 1;
                    queue.push_back(j);
                }
            }
        }
    }
    let max_ring = ring.iter().copied().max().unwrap_or(0);
    let mut by_ring: Vec<Vec<usize>> = vec![Vec::new(); max_ring as usize + 1];
    for (i, r) in ring.iter().enumerate() {
        if *r > 0 {
            by_ring[*r as usize].push(i);
        }
    }
    let g2 = 2.0 * (opts.falloff_sigma as f64).powi(2);
    // Spatial falloff g = exp(−d²/2σ²) (Chuang §2), tabulated over the largest window.
    let rmax = opts.max_window_radius.max(opts.window_radius).max(1);
    let falloff: Vec<f64> = (0..(2 * rmax + 1).pow(2))
        .map(|k| {
            let (dx, dy) =
                ((k % (2 * rmax + 1)) as f64 - rmax as f64, (k / (2 * rmax + 1)) as f64 - rmax as f64);
            (-(dx * dx + dy * dy) / g2).exp()
        })
        .collect();
    let reg = (0.25 * sigma_c).powi(2);
    let min_var = sc2;
    for layer in by_ring.iter().skip(1) {
        let results: Vec<(usize, [f32; 3], [f32; 3], f32)> = layer
            .par_iter()
            .map(|&i| {
                let (x, y) = (i % w, i / w);
                let c = px(img.pixels()[i]);
                let c = if c.is_finite() { c } else { DVec3::ZERO };
                let mut radius = opts.window_radius.max(1).min(rmax);
                loop {
                    let (x0, x1) = (x.saturating_sub(radius), (x + radius).min(w - 1));
                    let (y0, y1) = (y.saturating_sub(radius), (y + radius).min(h - 1));
                    let (mut fs, mut bs) = (Vec::new(), Vec::new());
                    let (mut asum, mut gsum) = (0.0f64, 0.0f64);
                    for yy in y0..=y1 {
                        for xx in x0..=x1 {
                            let j = yy * w + xx;
                            if !solved[j] {
                                continue;
                            }
                            let g = falloff[(yy + rmax - y) * (2 * rmax + 1) + xx + rmax - x];
                            let a = alpha[j] as f64;
                            asum += a * g;
                            gsum += g;
                            // Sample weights α²g and (1−α)²g (Chuang §2).
                            if a > 0.0 {
                                fs.push(Sample { c: px(fg[j]), w: a * a * g });
                            }
                            if a < 1.0 {
                                bs.push(Sample { c: px(bg[j]), w: (1.0 - a) * (1.0 - a) * g });
                            }
                        }
                    }
                    let enough = fs.len() >= opts.min_samples && bs.len() >= opts.min_samples;
                    if !enough && radius < rmax {
                        radius = (radius * 2).min(rmax);
                        continue;
                    }
                    let a0 = if gsum > 0.0 { asum / gsum } else { 0.5 };
                    if fs.is_empty() || bs.is_empty() {
                        // No samples of one side within reach: keep the neighbourhood's α.
                        let p = img.pixels()[i];
                        return (i, p, p, a0 as f32);
                    }
                    let fcl = orchard_bouman(fs, opts.max_clusters, min_var, reg);
                    let bcl = orchard_bouman(bs, opts.max_clusters, min_var, reg);
                    let mut best = (DVec3::ZERO, DVec3::ZERO, a0, f64::NEG_INFINITY);
                    for f in &fcl {
                        for b in &bcl {
                            let r = solve_pair(c, f, b, a0, sc2, opts.max_iterations);
                            if r.3 > best.3 {
                                best = r;
                            }
                        }
                    }
                    let to = |v: DVec3| [(v.x * scale) as f32, (v.y * scale) as f32, (v.z * scale) as f32];
                    return (i, to(best.0), to(best.1), best.2 as f32);
                }
            })
            .collect();
        for (i, f, b, a) in results {
            fg[i] = f;
            bg[i] = b;
            alpha[i] = a;
            solved[i] = true;
        }
    }
    Ok(Matte {
        alpha: unit(alpha),
        foreground: Image::from_rgb(w, h, fg, img.space)?,
        background: Image::from_rgb(w, h, bg, img.space)?,
    })
}

/// Image noise σ (mean over channels) by Immerkær's method (Immerkær 1996, "Fast
/// noise variance estimation"): `σ = √(π/2) · mean |I ∗ N|`, with N the 3×3
/// difference-of-Laplacians mask `[1 −2 1; −2 4 −2; 1 −2 1]` normalised by 6, over the
/// pixels whose 3×3 neighbourhood is all in `over`. Texture counts as noise here,
/// which is what the colour-fit term of Bayesian matting has to absorb.
pub fn noise_sigma(img: &Image, over: &[bool]) -> f64 {
    let (w, h) = img.dimensions();
    if w < 3 || h < 3 {
        return 0.0;
    }
    let rows: Vec<(f64, usize)> = (1..h - 1)
        .into_par_iter()
        .map(|y| {
            let (mut s, mut n) = (0.0f64, 0usize);
            'px: for x in 1..w - 1 {
                for dy in 0..3 {
                    for dx in 0..3 {
                        if !over[(y + dy - 1) * w + x + dx - 1] {
                            continue 'px;
                        }
                    }
                }
                for c in 0..3 {
                    let mut acc = 0.0f64;
                    for (dy, row) in
                        [[1.0, -2.0, 1.0], [-2.0, 4.0, -2.0], [1.0, -2.0, 1.0]].iter().enumerate()
                    {
                        for (dx, k) in row.iter().enumerate() {
                            acc += k * img.get(x + dx - 1, y + dy - 1)[c] as f64;
                        }
                    }
                    if acc.is_finite() {
                        s += acc.abs();
                        n += 1;
                    }
                }
            }
            (s, n)
        })
        .collect();
    let (s, n) = rows.iter().fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    if n == 0 {
        return 0.0;
    }
    // Immerkær 1996, eq. 4: σ = √(π/2) · Σ|I∗N| / (6·count).
    (std::f64::consts::PI / 2.0).sqrt() * s / (6.0 * n as f64)
}

#[cfg(test)]
mod tests {
    use super::super::tests::{errors, soft_disk};
    use super::*;

    #[test]
    fn soft_disk_alpha_matches_truth() {
        let (img, trimap, truth) = soft_disk(128);
        let m = bayesian_matte(&img, &trimap, &MattingOptions::default()).unwrap();
        let (sad, mse, n) = errors(&m.alpha, &truth, &trimap);
        eprintln!("128²: {n} unknown px, SAD {sad:.1} (SAD/1000 {:.3}), MSE unknown {mse:.2e}", sad / 1000.0);
        assert!(mse < 2e-3, "MSE {mse}");
        // Known pixels keep their labels.
        for (a, t) in m.alpha.data().iter().zip(trimap.data()) {
            if *t == 1.0 || *t == 0.0 {
                assert_eq!(*a, *t);
            }
        }
        // Where α is well defined the recovered F has the foreground's hue (R > G > B).
        let (mut ok, mut tot) = (0, 0);
        for (i, a) in m.alpha.data().iter().enumerate() {
            if trimap.data()[i] == 0.5 && *a > 0.3 && *a < 0.7 {
                let f = m.foreground.pixels()[i];
                tot += 1;
                ok += (f[0] > f[1] && f[1] > f[2]) as usize;
            }
        }
        assert!(ok as f64 > 0.9 * tot as f64, "{ok}/{tot}");
    }

    #[test]
    #[ignore = "slow comparison run: cargo test --release -- --ignored matting_512 --nocapture"]
    fn matting_512_against_peer_figures() {
        let (img, trimap, truth) = soft_disk(512);
        let t = std::time::Instant::now();
        let m = bayesian_matte(&img, &trimap, &MattingOptions::default()).unwrap();
        let s = t.elapsed().as_secs_f64();
        let (sad, mse, n) = errors(&m.alpha, &truth, &trimap);
        eprintln!("512²: {n} unknown px, {s:.2} s, SAD/1000 {:.3}, MSE unknown {mse:.2e}", sad / 1000.0);
    }

    #[test]
    fn bad_trimaps_are_errors() {
        let (img, _, _) = soft_disk(32);
        assert!(bayesian_matte(&img, &Plane::filled(32, 32, 0.5), &MattingOptions::default()).is_err());
        let only_bg = Plane::from_fn(32, 32, |x, _| if x < 16 { 0.0 } else { 0.5 });
        assert!(bayesian_matte(&img, &only_bg, &MattingOptions::default()).is_err());
        assert!(bayesian_matte(&img, &Plane::zeros(8, 8), &MattingOptions::default()).is_err());
        let m = bayesian_matte(&img, &Plane::zeros(32, 32), &MattingOptions::default()).unwrap();
        assert!(m.alpha.data().iter().all(|a| *a == 0.0));
    }
}

#[cfg(test)]
mod props {
    use super::*;
    use crate::colour::ColourSpace;
    use proptest::prelude::*;

    use crate::test_support::uniform_f32 as f;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        /// Any image and a valid trimap: α in [0, 1], finite F, known labels kept.
        #[test]
        fn alpha_bounded_and_known_labels_kept(
            vals in proptest::collection::vec(f(0.0, 3.0), 24 * 24 * 3),
            band in 2usize..8,
        ) {
            let px: Vec<[f32; 3]> = vals.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
            let img = Image::from_rgb(24, 24, px, ColourSpace::LinRec709).unwrap();
            let tri = Plane::from_fn(24, 24, |x, _| if x < 12 - band / 2 { 0.0 } else if x < 12 + band / 2 + 1 { 0.5 } else { 1.0 });
            let m = bayesian_matte(&img, &tri, &MattingOptions::default()).unwrap();
            for ((a, t), f) in m.alpha.data().iter().zip(tri.data()).zip(m.foreground.pixels()) {
                prop_assert!((0.0..=1.0).contains(a));
                prop_assert!(f.iter().all(|v| v.is_finite()));
                if *t != 0.5 {
                    prop_assert_eq!(*a, *t);
                }
            }
        }
    }
}
