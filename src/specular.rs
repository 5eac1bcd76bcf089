//! Specular masking (DESIGN.md "Pre-processing" 1; not in the paper, which names
//! highlights as a limitation): a soft mask of highlights and the split
//! `image = diffuse + specular`, plus [`membrane_fill`], the smooth fill used to
//! replace the cosmetic map inside A/A*'s highlights.
//!
//! # Model
//! The dichromatic reflection model (Shafer 1985) writes a pixel as
//! `I = m_d·D + m_s·L`: a body (diffuse) term of the skin's own colour `D` and an
//! interface (specular) term of the illuminant's colour `L`. In a white-balanced
//! scene-linear image `L` is neutral. Highlights are small next to the face, so a
//! **robust local diffuse estimate** `D̂` is a windowed per-channel percentile of
//! the skin (60th, window radius ≈ 0.18·√(skin area), about a third of the
//! inter-ocular distance): a highlight covering a minority of the window does not
//! move it, while shading and skin colour that vary over the face are followed.
//! Per pixel we solve `I ≈ a·D̂ + s·n` for `a, s ≥ 0` (least squares,
//! `n = L/ΣL`); the evidence for a highlight is twofold:
//! * `q = s / ΣI`, the share of the pixel's light that is illuminant-coloured excess
//!   over the local skin colour (a chromaticity test: shading changes `a`, not `q`);
//! * `ρ = ΣI / ΣD̂`, the pixel is brighter than the local diffuse level (pale or
//!   neutral diffuse patches that are not brighter than their surroundings fail it).
//!
//! The mask is `smoothstep(q; 0.05, 0.2) · smoothstep(ρ; 1.05, 1.3)` (thresholds'
//! distances from 0 and 1 divided by the sensitivity) times the region. The
//! specular layer is `mask · s · n`, capped so that no diffuse channel goes negative
//! (the minimum-channel bound of the dichromatic model).
//!
//! Choices were measured on the project's synthetic cases
//! (`shared/data/synthetic/c0{2,4,5,7}`, highlights of known layer `spec_*.exr`
//! added to real faces): a Gaussian (mean) local estimate, or a chromaticity test
//! without the brightness gate, flagged the whole lit half of a face (10–34 k false
//! pixels per face). This version, over the skin mask of the 8 faces: 45–5 600
//! pixels flagged (mask > 0.5) outside the added highlights, much of it the photos'
//! own shine (oily noses and foreheads), and 31–100 % (median ~80 %) of the added
//! highlights' energy recovered in the specular layer.
//!
//! Exposure: `D̂` (a percentile), `a` and `s` are linear in the image and `q`, `ρ`
//! are ratios, so scaling the image by k leaves the mask unchanged and scales both
//! layers by k.
//!
//! Known ambiguity: genuinely shiny skin (an oily nose ridge, a lit forehead) is a
//! highlight for this test and will be masked; a colour cast that differs between
//! the highlight and the skin (mixed lighting) weakens `q`.

use crate::filter::masked_percentile_image;
use crate::image::{Image, Plane};
use rayon::prelude::*;

/// Parameters of [`specular_split`].
#[derive(Clone, Debug, PartialEq)]
pub struct SpecularOptions {
    /// Scales the detection thresholds by `1/sensitivity`: 1 is the default, 2 flags
    /// weaker highlights, ≤ 0 (or non-finite) flags nothing.
    pub sensitivity: f32,
    /// Window radius (pixels) of the local diffuse estimate; `None`:
    /// `0.18·√(region area)`.
    pub radius_px: Option<f32>,
    /// Percentile (0..1) of the local diffuse estimate.
    pub percentile: f32,
    /// Illuminant colour in the working space (only its direction matters).
    pub illuminant: [f32; 3],
}

impl Default for SpecularOptions {
    fn default() -> Self {
        SpecularOptions { sensitivity: 1.0, radius_px: None, percentile: 0.6, illuminant: [1.0, 1.0, 1.0] }
    }
}

/// Result of [`specular_split`]: `diffuse + specular == image` (to rounding).
#[derive(Clone, Debug, PartialEq)]
pub struct SpecularSplit {
    /// Soft highlight mask in [0, 1] (0 outside the region).
    pub mask: Plane,
    /// The image without its highlights.
    pub diffuse: Image,
    /// The removed highlight layer, illuminant-coloured.
    pub specular: Image,
    /// The local robust diffuse colour estimate `D̂` (an inspection output).
    pub local_diffuse: Image,
}

/// Neutral share `q` below which nothing is flagged (at sensitivity 1).
const Q_LOW: f32 = 0.05;
/// Neutral share `q` at which that factor of the mask reaches 1.
const Q_HIGH: f32 = 0.2;
/// Brightness ratio `ρ − 1` below which nothing is flagged (at sensitivity 1).
const RHO_LOW: f32 = 0.05;
/// Brightness ratio `ρ − 1` at which that factor of the mask reaches 1.
const RHO_HIGH: f32 = 0.3;

#[inline]
fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    // Hermite smoothstep 3t² − 2t³.
    t * t * (3.0 - 2.0 * t)
}

/// Per pixel: `(s, q, ρ)` of `I ≈ a·D + s·n` with `a, s ≥ 0` (dichromatic model,
/// Shafer 1985), `s` capped by `min_c I_c / n_c`; `q = s/ΣI`, `ρ = ΣI/ΣD`.
/// Solved in f64: the 2×2 system amplifies rounding by 1/sin²θ(D, n).
#[inline]
fn neutral_excess(i: [f32; 3], d: [f32; 3], n: [f32; 3]) -> (f32, f32, f32) {
    let (i, d, n) = (i.map(f64::from), d.map(f64::from), n.map(f64::from));
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let dsum = d[0] + d[1] + d[2];
    let isum = i[0] + i[1] + i[2];
    if dsum.is_nan() || dsum <= 0.0 || isum.is_nan() || isum <= 0.0 || !i.iter().all(|v| v.is_finite()) {
        return (0.0, 0.0, 0.0);
    }
    let (dd, dn, nn) = (dot(d, d), dot(d, n), dot(n, n));
    let (di, ni) = (dot(d, i), dot(n, i));
    // Normal equations of min ‖I − aD − sn‖² (2×2, Cramer's rule).
    let det = dd * nn - dn * dn;
    // det/(|D|²|n|²) = sin²θ(D, n): a diffuse colour within ~1.8° of neutral cannot
    // be told from a highlight.
    if det <= 1e-3 * dd * nn {
        return (0.0, 0.0, (isum / dsum) as f32);
    }
    let a = (di * nn - dn * ni) / det;
    let mut s = (dd * ni - dn * di) / det;
    if a < 0.0 {
        // Constrained optimum on a = 0: s = n·I / n·n.
        s = ni / nn;
    }
    // Dichromatic bound: the diffuse part I − s·n stays non-negative.
    let cap = (0..3).filter(|&c| n[c] > 0.0).map(|c| i[c] / n[c]).fold(f64::INFINITY, f64::min);
    let s = s.clamp(0.0, cap.max(0.0));
    // q = s·Σn / ΣI with Σn = 1 (neutral share); ρ = ΣI / ΣD̂ (brightness over local diffuse).
    (s as f32, (s / isum) as f32, (isum / dsum) as f32)
}

/// Soft specular mask and diffuse/specular split with default options except
/// `sensitivity` (see [`SpecularOptions`]). `region` is the soft face/skin mask in
/// [0, 1]; pixels outside it are never flagged.
pub fn specular_mask(img: &Image, region: &Plane, sensitivity: f32) -> SpecularSplit {
    specular_split(img, region, &SpecularOptions { sensitivity, ..SpecularOptions::default() })
}

/// Soft specular mask and diffuse/specular split (module docs give the model).
///
/// # Panics
/// When `region` does not have the image's size.
pub fn specular_split(img: &Image, region: &Plane, opts: &SpecularOptions) -> SpecularSplit {
    let (w, h) = img.dimensions();
    assert_eq!((region.width(), region.height()), (w, h), "region size must match the image");
    let lsum: f32 = opts.illuminant.iter().sum();
    let n = if lsum > 0.0 && opts.illuminant.iter().all(|v| v.is_finite() && *v >= 0.0) {
        opts.illuminant.map(|v| v / lsum)
    } else {
        [1.0 / 3.0; 3]
    };
    let region_w: Vec<f32> =
        region.data().iter().map(|r| if r.is_finite() { r.clamp(0.0, 1.0) } else { 0.0 }).collect();
    let area: f32 = region_w.iter().sum();
    let radius =
        opts.radius_px.filter(|r| r.is_finite() && *r >= 1.0).unwrap_or((0.18 * area.sqrt()).max(3.0));
    let sens = if opts.sensitivity.is_finite() && opts.sensitivity > 0.0 { opts.sensitivity } else { 0.0 };
    let inv = 1.0 / sens.max(1e-6);
    let (q_low, q_high) = (Q_LOW * inv, Q_HIGH * inv);
    let (r_low, r_high) = (1.0 + RHO_LOW * inv, 1.0 + RHO_HIGH * inv);
    let support = Plane::from_vec(w, h, region_w.iter().map(|r| if *r > 0.5 { 1.0 } else { 0.0 }).collect())
        .expect("size");
    // Robust local diffuse colour: windowed per-channel percentile of the region.
    let local = masked_percentile_image(img, &support, radius.round() as usize, opts.percentile);

    let mut mask = Plane::zeros(w, h);
    let mut specular = Image::new(w, h, img.space);
    let mut diffuse = img.clone();
    // Per pixel (in parallel): the mask value, the specular layer and the diffuse rest.
    mask.data_mut()
        .par_iter_mut()
        .zip(specular.pixels_mut().par_iter_mut())
        .zip(diffuse.pixels_mut().par_iter_mut())
        .zip(region_w.par_iter().zip(local.pixels().par_iter()))
        .for_each(|(((m_out, sp_out), d_out), (&r, &d))| {
            if r <= 0.0 || sens == 0.0 {
                return;
            }
            let i = *d_out;
            let (s, q, rho) = neutral_excess(i, d, n);
            let m = r * smoothstep(q_low, q_high, q) * smoothstep(r_low, r_high, rho);
            if m <= 0.0 {
                return;
            }
            // Specular layer = mask · s · n (illuminant-coloured).
            let sp = [m * s * n[0], m * s * n[1], m * s * n[2]];
            *m_out = m;
            *sp_out = sp;
            // Diffuse = I − specular.
            *d_out = [i[0] - sp[0], i[1] - sp[1], i[2] - sp[2]];
        });
    SpecularSplit { mask, diffuse, specular, local_diffuse: local }
}

/// Harmonic (membrane) fill of a plane inside a soft hole (DESIGN.md
/// "Pre-processing" 1: the cosmetic map inside A/A*'s highlights).
///
/// Pixels with `hole > 0` are unknowns of Laplace's equation `Δu = 0` with
/// Dirichlet data from `field` on the other pixels (Neumann at the image border);
/// the result blends `field + hole·(u − field)`, so a soft mask fades the fill in.
/// Pixels with `hole ≤ 0` are returned bit-for-bit. When the hole covers the whole
/// image there is no boundary data and `field` is returned unchanged.
///
/// Solver: cascadic multigrid (Bornemann & Deuflhard 1996) on the hole's bounding
/// box: the problem is coarsened by 2×2 cells, solved coarse first, and each finer
/// level starts from the prolongated coarse answer and relaxes with red-black SOR
/// until the largest update is below 1e-6 of the data range.
///
/// # Panics
/// When `hole` does not have the field's size.
pub fn membrane_fill_plane(field: &Plane, hole: &Plane) -> Plane {
    let (w, h) = (field.width(), field.height());
    assert_eq!((hole.width(), hole.height()), (w, h), "hole size must match the field");
    let unknown = |x: usize, y: usize| {
        let v = hole.get(x, y);
        v > 0.0 || v.is_nan()
    };
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0usize, 0usize);
    for y in 0..h {
        for x in 0..w {
            if unknown(x, y) {
                x0 = x0.min(x);
                y0 = y0.min(y);
                x1 = x1.max(x);
                y1 = y1.max(y);
            }
        }
    }
    if x0 == usize::MAX {
        return field.clone();
    }
    // Bounding box grown by one pixel so that it holds the Dirichlet ring.
    let (bx0, by0) = (x0.saturating_sub(1), y0.saturating_sub(1));
    let (bx1, by1) = ((x1 + 1).min(w - 1), (y1 + 1).min(h - 1));
    let (bw, bh) = (bx1 - bx0 + 1, by1 - by0 + 1);
    let mut vals = vec![0.0f32; bw * bh];
    let mut fixed = vec![false; bw * bh];
    let mut any_fixed = false;
    for y in 0..bh {
        for x in 0..bw {
            let (gx, gy) = (bx0 + x, by0 + y);
            let f = !unknown(gx, gy);
            let v = field.get(gx, gy);
            fixed[y * bw + x] = f && v.is_finite();
            vals[y * bw + x] = if fixed[y * bw + x] { v } else { 0.0 };
            any_fixed |= fixed[y * bw + x];
        }
    }
    if !any_fixed {
        return field.clone();
    }
    let scale = vals.iter().zip(&fixed).filter(|(_, f)| **f).map(|(v, _)| v.abs()).fold(0.0f32, f32::max);
    // Stop at 1e-5 of the data range: ample for a cosmetic map (a ratio near 1, where
    // 1e-5 is ~0.001 ΔE00) and 3× fewer sweeps than 1e-6 (measured on 1024² faces).
    solve_laplace(&mut vals, &fixed, bw, bh, (1e-5 * scale).max(f32::MIN_POSITIVE));
    let mut out = field.clone();
    for y in 0..bh {
        for x in 0..bw {
            let (gx, gy) = (bx0 + x, by0 + y);
            let m = hole.get(gx, gy);
            if m > 0.0 || m.is_nan() {
                let m = if m.is_nan() { 1.0 } else { m.min(1.0) };
                let f = field.get(gx, gy);
                let u = vals[y * bw + x];
                // Soft blend field + m·(u − field); a non-finite field value takes u.
                out.set(gx, gy, if f.is_finite() { f + m * (u - f) } else { u });
            }
        }
    }
    out
}

/// [`membrane_fill_plane`] on each channel of an image (the channels in parallel).
pub fn membrane_fill(field: &Image, hole: &Plane) -> Image {
    use rayon::prelude::*;
    let filled: Vec<Plane> =
        (0..3usize).into_par_iter().map(|c| membrane_fill_plane(&field.channel(c), hole)).collect();
    let mut out = field.clone();
    for (c, p) in filled.iter().enumerate() {
        out.set_channel(c, p);
    }
    out
}

/// Cascadic multigrid for Δu = 0 on the non-fixed cells (5-point Laplacian, Neumann
/// at the box border; shared/peers/README.md "Discretisation").
fn solve_laplace(vals: &mut [f32], fixed: &[bool], w: usize, h: usize, tol: f32) {
    if !fixed.iter().any(|f| !f) {
        return;
    }
    if w > 4 && h > 4 {
        // Coarse level: a coarse cell is fixed when any child is; its value is the
        // mean of its fixed children (only an initial guess for the fine level).
        let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
        let mut cv = vec![0.0f32; cw * ch];
        let mut cf = vec![false; cw * ch];
        for cy in 0..ch {
            for cx in 0..cw {
                let (mut s, mut n) = (0.0f32, 0u32);
                for y in 2 * cy..(2 * cy + 2).min(h) {
                    for x in 2 * cx..(2 * cx + 2).min(w) {
                        if fixed[y * w + x] {
                            s += vals[y * w + x];
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    cv[cy * cw + cx] = s / n as f32;
                    cf[cy * cw + cx] = true;
                }
            }
        }
        if cf.iter().any(|f| *f) {
            solve_laplace(&mut cv, &cf, cw, ch, tol);
            // Prolongation: piecewise-constant initial guess for the unknowns.
            for y in 0..h {
                for x in 0..w {
                    if !fixed[y * w + x] {
                        vals[y * w + x] = cv[(y / 2) * cw + x / 2];
                    }
                }
            }
        }
    } else {
        let (s, n) =
            vals.iter().zip(fixed).filter(|(_, f)| **f).fold((0.0f32, 0u32), |(s, n), (v, _)| (s + v, n + 1));
        let mean = if n > 0 { s / n as f32 } else { 0.0 };
        for (v, f) in vals.iter_mut().zip(fixed) {
            if !f {
                *v = mean;
            }
        }
    }
    // Red-black SOR on the 5-point stencil: u_p ← u_p + ω (mean of neighbours − u_p).
    let omega = 1.7f32;
    let max_sweeps = 20 * (w.max(h)) + 100;
    for _ in 0..max_sweeps {
        let mut max_d = 0.0f32;
        for colour in 0..2 {
            for y in 0..h {
                for x in ((y + colour) % 2..w).step_by(2) {
                    let i = y * w + x;
                    if fixed[i] {
                        continue;
                    }
                    let (mut s, mut n) = (0.0f32, 0.0f32);
                    if x > 0 {
                        s += vals[i - 1];
                        n += 1.0;
                    }
                    if x + 1 < w {
                        s += vals[i + 1];
                        n += 1.0;
                    }
                    if y > 0 {
                        s += vals[i - w];
                        n += 1.0;
                    }
                    if y + 1 < h {
                        s += vals[i + w];
                        n += 1.0;
                    }
                    let d = omega * (s / n - vals[i]);
                    vals[i] += d;
                    max_d = max_d.max(d.abs());
                }
            }
        }
        if max_d <= tol {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;

    const SKIN: [f32; 3] = [0.62, 0.40, 0.30];

    /// Skin with smooth shading and ±1 % chroma noise, an optional neutral highlight
    /// of peak `spec` at (40, 30) with σ 4 px; returns (image, true specular layer).
    fn face(spec: f32) -> (Image, Image) {
        let (w, h) = (96, 80);
        let rnd = |x: usize, y: usize, c: usize| {
            let mut s =
                (x as u32).wrapping_mul(0x9e37_79b9) ^ (y as u32).wrapping_mul(0x85eb_ca6b) ^ (c as u32 + 1);
            s ^= s >> 16;
            s = s.wrapping_mul(0x7feb_352d);
            s ^= s >> 15;
            (s as f32 / u32::MAX as f32) - 0.5
        };
        let mut truth = Image::new(w, h, ColourSpace::LinRec709);
        let img = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
            let shade = 0.8 + 0.3 * (x as f32 / w as f32) - 0.1 * (y as f32 / h as f32);
            let (dx, dy) = (x as f32 - 40.0, y as f32 - 30.0);
            let hl = spec * (-(dx * dx + dy * dy) / (2.0 * 16.0)).exp();
            let mut p = [0.0; 3];
            for c in 0..3 {
                p[c] = SKIN[c] * shade * (1.0 + 0.02 * rnd(x, y, c)) + hl;
            }
            p
        });
        for y in 0..h {
            for x in 0..w {
                let (dx, dy) = (x as f32 - 40.0, y as f32 - 30.0);
                let hl = spec * (-(dx * dx + dy * dy) / (2.0 * 16.0)).exp();
                truth.set(x, y, [hl; 3]);
            }
        }
        (img, truth)
    }

    fn region() -> Plane {
        Plane::from_fn(96, 80, |x, y| if (8..88).contains(&x) && (6..74).contains(&y) { 1.0 } else { 0.0 })
    }

    #[test]
    fn finds_a_neutral_highlight_and_splits_it() {
        let (img, truth) = face(0.25);
        let s = specular_mask(&img, &region(), 1.0);
        assert!(s.mask.get(40, 30) > 0.9, "centre mask {}", s.mask.get(40, 30));
        // Far from the highlight (> 5σ) nothing is flagged.
        for (x, y) in [(70, 60), (15, 65), (80, 15), (20, 12)] {
            assert!(s.mask.get(x, y) < 0.02, "mask at ({x},{y}) = {}", s.mask.get(x, y));
        }
        // The removed layer is the true highlight at its centre (within 15 %), neutral.
        let sp = s.specular.get(40, 30);
        assert!((sp[1] - truth.get(40, 30)[1]).abs() < 0.15 * 0.25, "specular {sp:?}");
        assert!((sp[0] - sp[2]).abs() < 1e-6);
        // Diffuse at the centre has the skin's chromaticity again.
        let d = s.diffuse.get(40, 30);
        let sum = d[0] + d[1] + d[2];
        let skin_sum: f32 = SKIN.iter().sum();
        for c in 0..3 {
            assert!((d[c] / sum - SKIN[c] / skin_sum).abs() < 0.02, "diffuse chroma {d:?}");
        }
        // image = diffuse + specular.
        for ((i, d), p) in img.pixels().iter().zip(s.diffuse.pixels()).zip(s.specular.pixels()) {
            for c in 0..3 {
                assert!((i[c] - d[c] - p[c]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn a_bright_skin_coloured_patch_is_not_a_highlight() {
        // Extra diffuse light of the skin's own colour (e.g. a lit cheek) is not flagged.
        let (mut img, _) = face(0.0);
        for y in 0..80 {
            for x in 0..96 {
                let (dx, dy) = (x as f32 - 40.0, y as f32 - 30.0);
                let g = 0.6 * (-(dx * dx + dy * dy) / 32.0).exp();
                let p = img.get(x, y);
                img.set(x, y, [p[0] * (1.0 + g), p[1] * (1.0 + g), p[2] * (1.0 + g)]);
            }
        }
        let s = specular_mask(&img, &region(), 1.0);
        let max = s.mask.data().iter().fold(0.0f32, |a, b| a.max(*b));
        assert!(max < 0.05, "max mask {max}");
    }

    #[test]
    fn exposure_invariant() {
        let (img, _) = face(0.25);
        let a = specular_mask(&img, &region(), 1.0);
        let k = 6.0;
        let b = specular_mask(&img.scaled(k), &region(), 1.0);
        for (x, y) in a.mask.data().iter().zip(b.mask.data()) {
            assert!((x - y).abs() < 1e-4);
        }
        for (p, q) in a.specular.pixels().iter().zip(b.specular.pixels()) {
            for c in 0..3 {
                assert!((p[c] * k - q[c]).abs() < 1e-4 * k);
            }
        }
    }

    #[test]
    fn nothing_outside_the_region_and_sensitivity_zero_is_off() {
        let (img, _) = face(0.25);
        let s = specular_mask(&img, &Plane::zeros(96, 80), 1.0);
        assert!(s.mask.data().iter().all(|v| *v == 0.0));
        assert_eq!(s.diffuse.pixels(), img.pixels());
        let s = specular_mask(&img, &region(), 0.0);
        assert!(s.mask.data().iter().all(|v| *v == 0.0));
    }

    #[test]
    fn membrane_reproduces_a_harmonic_function_and_keeps_the_rest() {
        // A linear ramp is harmonic: the fill of a disk hole must give it back.
        let (w, h) = (70, 50);
        let ramp = |x: usize, y: usize| 0.3 + 0.01 * x as f32 - 0.004 * y as f32;
        let hole = Plane::from_fn(w, h, |x, y| {
            let (dx, dy) = (x as f32 - 30.0, y as f32 - 25.0);
            if dx * dx + dy * dy < 15.0 * 15.0 {
                1.0
            } else {
                0.0
            }
        });
        let field = Plane::from_fn(w, h, |x, y| if hole.get(x, y) > 0.0 { 50.0 } else { ramp(x, y) });
        let out = membrane_fill_plane(&field, &hole);
        for y in 0..h {
            for x in 0..w {
                if hole.get(x, y) > 0.0 {
                    assert!((out.get(x, y) - ramp(x, y)).abs() < 1e-3, "({x},{y})");
                } else {
                    assert_eq!(out.get(x, y).to_bits(), field.get(x, y).to_bits());
                }
            }
        }
    }

    #[test]
    fn membrane_soft_mask_blends_and_touches_the_border() {
        // Hole against the image border (Neumann there) with a soft fringe.
        let (w, h) = (40, 30);
        let hole = Plane::from_fn(w, h, |x, _| ((12.0 - x as f32) / 4.0).clamp(0.0, 1.0));
        let field = Plane::from_fn(w, h, |x, _| if x < 12 { 9.0 } else { 1.0 });
        let out = membrane_fill_plane(&field, &hole);
        // The only boundary data is 1, so the membrane is 1 and full-hole pixels give 1.
        for y in 0..h {
            assert!((out.get(0, y) - 1.0).abs() < 1e-4);
            // At x = 10 the mask is 0.5: halfway between field (9) and membrane (1).
            assert!((out.get(10, y) - 5.0).abs() < 1e-3);
        }
    }
}

#[cfg(test)]
mod props {
    use super::*;
    use crate::colour::ColourSpace;
    use proptest::prelude::*;

    use crate::test_support::uniform_f32 as f;

    fn image() -> impl Strategy<Value = Image> {
        (4usize..20, 4usize..20).prop_flat_map(|(w, h)| {
            let px = prop_oneof![
                8 => (f(0.0, 4.0), f(0.0, 4.0), f(0.0, 4.0)).prop_map(|(a, b, c)| [a, b, c]),
                1 => Just([f32::NAN, 0.5, 0.5]),
                1 => Just([f32::INFINITY, 0.0, -1.0]),
            ];
            proptest::collection::vec(px, w * h)
                .prop_map(move |v| Image::from_rgb(w, h, v, ColourSpace::LinRec709).unwrap())
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Never panics; mask in [0, 1]; diffuse + specular = image where finite;
        /// k·image ⇒ same mask.
        #[test]
        fn split_is_total_bounded_and_exposure_invariant(img in image(), sens in f(0.0, 4.0), k in f(0.01, 100.0)) {
            let (w, h) = img.dimensions();
            let region = Plane::filled(w, h, 1.0);
            let s = specular_mask(&img, &region, sens);
            prop_assert!(s.mask.data().iter().all(|m| (0.0..=1.0).contains(m)));
            for ((i, d), p) in img.pixels().iter().zip(s.diffuse.pixels()).zip(s.specular.pixels()) {
                if i.iter().all(|v| v.is_finite()) {
                    for c in 0..3 {
                        prop_assert!((i[c] - d[c] - p[c]).abs() <= 1e-5 * i[c].abs().max(1.0));
                        prop_assert!(d[c] >= -1e-5 * i[c].abs().max(1.0) || i[c] < 0.0);
                    }
                }
            }
            let t = specular_mask(&img.scaled(k), &region, sens);
            for (a, b) in s.mask.data().iter().zip(t.mask.data()) {
                prop_assert!((a - b).abs() < 1e-3, "{} vs {}", a, b);
            }
        }

        /// Maximum principle: a membrane fill stays within the boundary data's range.
        #[test]
        fn membrane_fill_obeys_the_maximum_principle(
            vals in proptest::collection::vec(f(-5.0, 5.0), 16 * 12),
            holes in proptest::collection::vec(f(0.0, 1.0), 16 * 12),
        ) {
            let field = Plane::from_vec(16, 12, vals).unwrap();
            let hole = Plane::from_vec(16, 12, holes.iter().map(|h| if *h > 0.6 { *h } else { 0.0 }).collect()).unwrap();
            let known: Vec<f32> = field.data().iter().zip(hole.data()).filter(|(_, h)| **h <= 0.0).map(|(v, _)| *v).collect();
            let out = membrane_fill_plane(&field, &hole);
            if !known.is_empty() {
                let lo = known.iter().copied().fold(f32::INFINITY, f32::min).min(field.data().iter().copied().fold(f32::INFINITY, f32::min));
                let hi = known.iter().copied().fold(f32::NEG_INFINITY, f32::max).max(field.data().iter().copied().fold(f32::NEG_INFINITY, f32::max));
                prop_assert!(out.data().iter().all(|v| v.is_finite() && *v >= lo - 1e-3 && *v <= hi + 1e-3));
            }
            for ((o, f), h) in out.data().iter().zip(field.data()).zip(hole.data()) {
                if *h <= 0.0 {
                    prop_assert_eq!(o.to_bits(), f.to_bits());
                }
            }
        }
    }
}
