//! Hole repair with real texture (DESIGN.md "Pre-processing" 3): after matting,
//! brow and lash pixels are replaced by skin **synthesised from the skin around
//! them**. The paper uses graph-cut texture synthesis; this module implements the
//! exemplar-based priority fill of Criminisi, Pérez & Toyama (IEEE TIP 2004), with
//! the best-patch search done PatchMatch-style (Barnes et al., SIGGRAPH 2009:
//! coherent candidates propagated from already-copied neighbours, random samples,
//! and a random search of shrinking radius around the best so far). A smooth
//! (Poisson / membrane) fill is not enough: it leaves a blurry patch.
//!
//! # Algorithm (Criminisi et al. 2004, §3)
//! 1. The fill front is the set of hole pixels next to known pixels.
//! 2. Each front pixel p gets the priority `P(p) = C(p)·D(p)`: the confidence
//!    `C(p)` = mean confidence over its patch (eq. 2; known pixels 1, hole pixels 0
//!    until filled), times the data term `D(p) = |∇I⊥_p · n_p| / α` (eq. 3), the
//!    strength of the isophote flowing into the front (`n_p` the front normal).
//! 3. For the front pixel of highest priority, the source patch of least SSD over
//!    the patch's known pixels (linear float RGB) is found, and its pixels are
//!    copied into the patch's unfilled pixels, which inherit `C(p)` (eq. 4).
//! 4. Seams: copied patches meet along hard seams. A final **offset vote** (the
//!    voting step of Wexler, Shechtman & Irani, PAMI 2007, with the fill's own
//!    offsets as the nearest-neighbour field) gives each hole pixel the Gaussian-
//!    weighted mean of what its filled neighbours' offsets propose for it. Where
//!    neighbours were copied coherently (one offset) the vote returns the copied
//!    value exactly, so texture is kept; only the seams are blended.
//!
//! 5. Structure (by default, [`Structure::Membrane`]): the copied patches bring their
//!    own shading, which need not continue the rim's (on real forehead skin this cost
//!    3.1–5.0 dB of PSNR against a membrane fill). The fill is split as in Bertalmio,
//!    Vese, Sapiro & Osher (IEEE TIP 2003): structure from a smooth PDE fill (the
//!    membrane fill of the hole), texture from the synthesis — the exemplar fill minus
//!    its Gaussian of σ = 2 px, scaled per channel so that its mean square matches the
//!    same detail of the source skin around the hole (copied patches can come from
//!    smoother or rougher skin). [`Structure::Exemplar`] keeps the copied patches
//!    whole, for holes that cut through oriented patterns (stripes, edges).
//!
//! Source patches lie entirely in the source region (given, or by default the
//! non-hole pixels in a margin around the hole: "the skin around the hole"). Pixels
//! outside the hole are returned bit-for-bit. Randomness comes from a seeded
//! xorshift generator, so the result is a function of (image, hole, source, seed).
//! Scaling the image by a power of two scales the result exactly (every quantity is
//! a ratio or an arg-min of scaled sums).
//!
//! Measured (`examples/prep_report.rs`: brow-sized holes cut from the forehead skin of
//! four faces, PNG code values): PSNR in the hole 30.6–38.3 dB with the default
//! structure against 29.4–34.6 dB with the patches' own, while the hole keeps
//! 0.85–0.94× the surrounding skin's detail energy (0.73–1.61× with the patches' own).
//! OpenCV's Telea fill scores 32.3–37.0 dB at 0.03–0.53× (a blur): PSNR rewards the
//! conditional mean, and texture independent of the hidden skin adds its own energy to
//! the error (the report prints the ceiling that leaves). Session-5 figures with the
//! patches' structure on the peers' 1024² inputs: 26.5 dB on the smooth synthetic image
//! and 16.6 dB on the astronaut's forehead, whose hole straddles the hair line so that
//! the fill copied eye-lash patches (with catch-lights) into it: pass a skin-only
//! `source` mask, as the pipeline does for brows.

use crate::image::{Image, Plane};
use crate::specular::membrane_fill;

/// Parameters of [`inpaint_with`].
#[derive(Clone, Debug, PartialEq)]
pub struct InpaintOptions {
    /// Patch half-size: patches are `(2r+1)²` (Criminisi et al. use 9×9).
    pub patch_radius: usize,
    /// Random source candidates per filled patch (PatchMatch random init).
    pub random_candidates: usize,
    /// Samples per radius of the shrinking random search around the best match.
    pub refine_samples: usize,
    /// Margin (pixels) around the hole's bounding box that forms the default source
    /// region; `None`: `max(6·(2r+1), longest side of the box)`.
    pub source_margin: Option<usize>,
    /// Seed of the random generator.
    pub seed: u64,
    /// Where the fill's structure (shading, tone) comes from; the texture always
    /// comes from the copied patches.
    pub structure: Structure,
}

/// Where [`inpaint_with`] takes a fill's structure from (module docs, step 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Structure {
    /// From the copied patches, like the texture: continues oriented patterns (stripes,
    /// edges through the hole) that a smooth fill cannot.
    Exemplar,
    /// From a membrane fill of the hole (the smooth interpolant of its rim), with the
    /// copied patches' detail above a Gaussian of this σ (pixels), at the contrast of
    /// the same detail in the skin around the hole, added on top
    /// (Bertalmio, Vese, Sapiro & Osher, IEEE TIP 2003: structure by a PDE, texture by
    /// synthesis). For skin: the shading follows the rim instead of the copied patches'
    /// own shading.
    Membrane {
        /// Scale (pixels) that splits structure from texture.
        sigma: f32,
    },
}

impl Default for InpaintOptions {
    fn default() -> Self {
        InpaintOptions {
            patch_radius: 4,
            random_candidates: 300,
            refine_samples: 6,
            source_margin: None,
            seed: 0,
            // σ = half the default patch radius: detail smaller than a patch is what
            // the patches reproduce; the shading across the hole is the rim's.
            structure: Structure::Membrane { sigma: 2.0 },
        }
    }
}

/// xorshift64* (Vigna 2016): a tiny deterministic generator, no `rand` dependency.
struct XorShift(u64);

impl XorShift {
    fn new(seed: u64) -> Self {
        // SplitMix64 scrambles the seed so that 0 and nearby seeds are fine (Vigna 2016).
        let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        XorShift((z ^ (z >> 31)) | 1)
    }
    fn next(&mut self) -> u64 {
        // xorshift64*: shifts 12, 25, 27 and multiplier 2685821657736338717 (Vigna 2016).
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform integer in `0..n` (n > 0), by the high bits (Lemire's multiply-shift).
    fn below(&mut self, n: usize) -> usize {
        (((self.next() >> 32) * n as u64) >> 32) as usize
    }
}

/// Exemplar-based hole filling with default options and the given seed; `hole > 0.5`
/// marks the pixels to replace, `source > 0.5` (if given) where patches may come
/// from. When no whole patch fits in the source region the hole gets a membrane fill
/// instead (the only fill possible without texture to copy).
pub fn inpaint(img: &Image, hole: &Plane, source: Option<&Plane>, seed: u64) -> Image {
    inpaint_with(img, hole, source, &InpaintOptions { seed, ..InpaintOptions::default() })
}

/// [`inpaint`] with explicit options.
///
/// # Panics
/// When `hole` or `source` do not have the image's size.
pub fn inpaint_with(img: &Image, hole: &Plane, source: Option<&Plane>, opts: &InpaintOptions) -> Image {
    let (w, h) = img.dimensions();
    assert_eq!((hole.width(), hole.height()), (w, h), "hole size must match the image");
    if let Some(s) = source {
        assert_eq!((s.width(), s.height()), (w, h), "source size must match the image");
    }
    let n = w * h;
    let in_hole: Vec<bool> = hole.data().iter().map(|v| *v > 0.5).collect();
    let Some((hx0, hy0, hx1, hy1)) = bbox(&in_hole, w, h) else {
        return img.clone();
    };
    let r = opts.patch_radius.max(1);
    let ps = 2 * r + 1;
    // Source region Φ: given, or the non-hole pixels in a margin around the hole.
    let margin = opts.source_margin.unwrap_or((6 * ps).max(hx1 - hx0 + 1).max(hy1 - hy0 + 1));
    let (sx0, sy0) = (hx0.saturating_sub(margin), hy0.saturating_sub(margin));
    let (sx1, sy1) = ((hx1 + margin).min(w - 1), (hy1 + margin).min(h - 1));
    let finite = |i: usize| img.pixels()[i].iter().all(|v| v.is_finite());
    let src_px: Vec<bool> = (0..n)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let inside = match source {
                Some(s) => s.data()[i] > 0.5,
                None => (sx0..=sx1).contains(&x) && (sy0..=sy1).contains(&y),
            };
            inside && !in_hole[i] && finite(i)
        })
        .collect();
    // Centres whose whole patch is in Φ (summed-area table of Φ).
    let mut sat = vec![0u32; (w + 1) * (h + 1)];
    for y in 0..h {
        for x in 0..w {
            sat[(y + 1) * (w + 1) + x + 1] =
                src_px[y * w + x] as u32 + sat[y * (w + 1) + x + 1] + sat[(y + 1) * (w + 1) + x]
                    - sat[y * (w + 1) + x];
        }
    }
    let full = (ps * ps) as u32;
    let mut centres: Vec<(u32, u32)> = Vec::new();
    let mut centre_ok = vec![false; n];
    for y in r..h.saturating_sub(r) {
        for x in r..w.saturating_sub(r) {
            let (x0, y0, x1, y1) = (x - r, y - r, x + r + 1, y + r + 1);
            let s = sat[y1 * (w + 1) + x1] + sat[y0 * (w + 1) + x0]
                - sat[y0 * (w + 1) + x1]
                - sat[y1 * (w + 1) + x0];
            if s == full {
                centres.push((x as u32, y as u32));
                centre_ok[y * w + x] = true;
            }
        }
    }
    if centres.is_empty() {
        return membrane_fill(img, hole);
    }

    let mut out = img.clone();
    let mut filled: Vec<bool> = in_hole.iter().map(|hh| !hh).collect();
    let mut conf: Vec<f32> = filled.iter().map(|f| if *f { 1.0 } else { 0.0 }).collect();
    // Where each copied pixel came from (for coherent candidates); u32::MAX = none.
    let mut came_from = vec![u32::MAX; n];
    // α of eq. 3: the data range, here the mean |luminance| of the source (keeps D
    // dimensionless, so priorities do not depend on exposure).
    let alpha = {
        let (s, k) = (0..n).filter(|i| src_px[*i]).fold((0.0f64, 0usize), |(s, k), i| {
            (s + crate::colour::luminance(img.pixels()[i]).abs() as f64, k + 1)
        });
        let a = (s / k.max(1) as f64) as f32;
        if a > 0.0 && a.is_finite() {
            a
        } else {
            1.0
        }
    };
    let mut rng = XorShift::new(opts.seed);
    let mut remaining = in_hole.iter().filter(|v| **v).count();
    let mut priority = vec![f32::NEG_INFINITY; n];
    let mut on_front = vec![false; n];
    let is_front = |filled: &[bool], i: usize| {
        if filled[i] {
            return false;
        }
        let (x, y) = (i % w, i / w);
        (x > 0 && filled[i - 1])
            || (x + 1 < w && filled[i + 1])
            || (y > 0 && filled[i - w])
            || (y + 1 < h && filled[i + w])
    };
    let mut front: Vec<usize> = (0..n).filter(|&i| is_front(&filled, i)).collect();
    for &i in &front {
        on_front[i] = true;
    }
    for &i in &front {
        priority[i] = priority_at(&out, &filled, &conf, w, h, r, i, alpha);
    }
    while remaining > 0 {
        front.retain(|&i| on_front[i]);
        // Highest priority, ties to the lowest index (deterministic).
        let Some(&p) = front.iter().max_by(|&&a, &&b| priority[a].total_cmp(&priority[b]).then(b.cmp(&a)))
        else {
            break; // unreachable while pixels remain: the hole's border always has a front
        };
        let (px, py) = (p % w, p / w);
        let best =
            best_match(&out, &filled, &came_from, &centres, &centre_ok, w, h, r, px, py, opts, &mut rng);
        let (bx, by) = (best.0 as isize, best.1 as isize);
        let c_p = patch_confidence(&filled, &conf, w, h, r, px, py);
        let (x0, x1) = (px.saturating_sub(r), (px + r).min(w - 1));
        let (y0, y1) = (py.saturating_sub(r), (py + r).min(h - 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let t = y * w + x;
                if filled[t] {
                    continue;
                }
                let sx = (bx + x as isize - px as isize) as usize;
                let sy = (by + y as isize - py as isize) as usize;
                let s = sy * w + sx;
                // Copy Ψq̂ → Ψp̂ ∩ Ω and C(t) = C(p̂) (Criminisi eq. 4 and §3 step 3).
                out.pixels_mut()[t] = img.pixels()[s];
                filled[t] = true;
                conf[t] = c_p;
                came_from[t] = s as u32;
                remaining -= 1;
            }
        }
        // Update the front and the priorities that the new patch can influence.
        let (ux0, ux1) = (px.saturating_sub(2 * r + 1), (px + 2 * r + 1).min(w - 1));
        let (uy0, uy1) = (py.saturating_sub(2 * r + 1), (py + 2 * r + 1).min(h - 1));
        for y in uy0..=uy1 {
            for x in ux0..=ux1 {
                let i = y * w + x;
                let f = is_front(&filled, i);
                if f && !on_front[i] {
                    front.push(i);
                }
                on_front[i] = f;
                if f {
                    priority[i] = priority_at(&out, &filled, &conf, w, h, r, i, alpha);
                }
            }
        }
    }
    offset_vote(&mut out, img, &in_hole, &src_px, &came_from, w, h, VOTE_RADIUS);
    match opts.structure {
        Structure::Exemplar => out,
        Structure::Membrane { sigma } => {
            membrane_structure(&out, img, &in_hole, &src_px, (hx0, hy0, hx1, hy1), sigma)
        }
    }
}

/// Step 5 of the module docs: inside the hole, the membrane fill of `img` plus the
/// detail of the exemplar fill `filled` above a Gaussian of `sigma` (Bertalmio et al.
/// 2003), its gain (clamped to [0.5, 2]) matching its mean square to the source pixels'.
/// Both are computed on the hole's box grown by 4σ + 1, which is all the Gaussian
/// reaches: the membrane's boundary data are the source pixels there (the rest of the
/// box is unknown, Neumann at its border), so that, as for the texture, nothing outside
/// the source region reaches the hole.
fn membrane_structure(
    filled: &Image,
    img: &Image,
    in_hole: &[bool],
    src_px: &[bool],
    (hx0, hy0, hx1, hy1): (usize, usize, usize, usize),
    sigma: f32,
) -> Image {
    let (w, h) = img.dimensions();
    let m = (4.0 * sigma).ceil() as usize + 1;
    let (x0, y0) = (hx0.saturating_sub(m), hy0.saturating_sub(m));
    let (x1, y1) = ((hx1 + m).min(w - 1), (hy1 + m).min(h - 1));
    let (bw, bh) = (x1 - x0 + 1, y1 - y0 + 1);
    let at = |x: usize, y: usize| (y0 + y) * w + x0 + x;
    let has_source = (0..bw * bh).any(|i| src_px[at(i % bw, i / bw)]);
    if !(sigma.is_finite() && sigma > 0.0 && has_source) {
        return filled.clone();
    }
    let unknown = Plane::from_fn(bw, bh, |x, y| (in_hole[at(x, y)] || !src_px[at(x, y)]) as u8 as f32);
    let smooth = membrane_fill(&Image::from_fn(bw, bh, img.space, |x, y| img.get(x0 + x, y0 + y)), &unknown);
    let mut out = filled.clone();
    for c in 0..3 {
        // A non-finite pixel near the hole (only possible outside it) is read as the
        // smooth fill's value, so that it cannot spread into the hole through the blur.
        let crop = Plane::from_fn(bw, bh, |x, y| {
            let v = filled.get(x0 + x, y0 + y)[c];
            if v.is_finite() {
                v
            } else {
                smooth.get(x, y)[c]
            }
        });
        let low = crate::filter::gaussian_plane(&crop, sigma);
        // The copied detail's contrast is matched to the skin around the hole (the
        // source pixels of the box): mean squared detail inside over outside.
        let (mut e_in, mut n_in, mut e_out, mut n_out) = (0.0f64, 0usize, 0.0f64, 0usize);
        for y in 0..bh {
            for x in 0..bw {
                let d = (crop.get(x, y) - low.get(x, y)) as f64;
                if in_hole[at(x, y)] {
                    (e_in, n_in) = (e_in + d * d, n_in + 1);
                } else if src_px[at(x, y)] {
                    (e_out, n_out) = (e_out + d * d, n_out + 1);
                }
            }
        }
        let gain = if e_in > 0.0 && e_out > 0.0 && n_in > 0 && n_out > 0 {
            (((e_out / n_out as f64) / (e_in / n_in as f64)).sqrt() as f32).clamp(0.5, 2.0)
        } else {
            1.0
        };
        for y in 0..bh {
            for x in 0..bw {
                if in_hole[at(x, y)] {
                    // Structure from the membrane, texture from the patches.
                    let (gx, gy) = (x0 + x, y0 + y);
                    let mut p = out.get(gx, gy);
                    p[c] = smooth.get(x, y)[c] + gain * (crop.get(x, y) - low.get(x, y));
                    out.set(gx, gy, p);
                }
            }
        }
    }
    out
}

/// Radius of the offset vote: 1 blends the two pixels either side of a seam; a
/// patch-sized vote (as Wexler's) took 20 % of the contrast of a noise texture.
const VOTE_RADIUS: usize = 1;

/// Step 4 of the module docs: each hole pixel t becomes the weighted mean of
/// `img[s_u + (t − u)]` over the copied pixels u within radius `r` whose offset
/// lands on a source pixel, weight `exp(−|t − u|²/2σ²)`, σ = max(r/2, 0.5).
#[allow(clippy::too_many_arguments)]
fn offset_vote(
    out: &mut Image,
    img: &Image,
    in_hole: &[bool],
    src_px: &[bool],
    came_from: &[u32],
    w: usize,
    h: usize,
    r: usize,
) {
    // 2σ² with σ = max(r/2, 0.5) (hence σ = 0.5 px for the 3×3 vote).
    let sigma2 = 2.0 * (r as f32 / 2.0).max(0.5).powi(2);
    let votes: Vec<(usize, [f32; 3])> = (0..w * h)
        .filter(|&t| in_hole[t])
        .filter_map(|t| {
            let (tx, ty) = ((t % w) as isize, (t / w) as isize);
            let (mut acc, mut ws) = ([0.0f64; 3], 0.0f64);
            for uy in (ty - r as isize).max(0)..=(ty + r as isize).min(h as isize - 1) {
                for ux in (tx - r as isize).max(0)..=(tx + r as isize).min(w as isize - 1) {
                    let s = came_from[uy as usize * w + ux as usize];
                    if s == u32::MAX {
                        continue;
                    }
                    let (sx, sy) = ((s as usize % w) as isize + tx - ux, (s as usize / w) as isize + ty - uy);
                    if sx < 0 || sy < 0 || sx >= w as isize || sy >= h as isize {
                        continue;
                    }
                    let j = sy as usize * w + sx as usize;
                    if !src_px[j] {
                        continue;
                    }
                    let d2 = ((tx - ux).pow(2) + (ty - uy).pow(2)) as f32;
                    let wt = (-d2 / sigma2).exp() as f64;
                    let p = img.pixels()[j];
                    for c in 0..3 {
                        acc[c] += wt * p[c] as f64;
                    }
                    ws += wt;
                }
            }
            (ws > 0.0).then(|| (t, acc.map(|a| (a / ws) as f32)))
        })
        .collect();
    for (t, v) in votes {
        out.pixels_mut()[t] = v;
    }
}

/// Bounding box `(x0, y0, x1, y1)` of the set pixels.
fn bbox(m: &[bool], w: usize, h: usize) -> Option<(usize, usize, usize, usize)> {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for y in 0..h {
        for x in 0..w {
            if m[y * w + x] {
                x0 = x0.min(x);
                y0 = y0.min(y);
                x1 = x1.max(x);
                y1 = y1.max(y);
            }
        }
    }
    (x0 != usize::MAX).then_some((x0, y0, x1, y1))
}

/// `C(p) = Σ_{q ∈ Ψp ∩ Φ} C(q) / |Ψp|` (Criminisi eq. 2), |Ψp| the full patch area.
fn patch_confidence(filled: &[bool], conf: &[f32], w: usize, h: usize, r: usize, x: usize, y: usize) -> f32 {
    let mut s = 0.0f32;
    for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
        for xx in x.saturating_sub(r)..=(x + r).min(w - 1) {
            if filled[yy * w + xx] {
                s += conf[yy * w + xx];
            }
        }
    }
    s / ((2 * r + 1) * (2 * r + 1)) as f32
}

/// `P(p) = C(p)·(D(p) + 0.001)` (Criminisi eqs. 1–3; the small constant keeps the
/// order defined where no isophote reaches the front).
#[allow(clippy::too_many_arguments)]
fn priority_at(
    img: &Image,
    filled: &[bool],
    conf: &[f32],
    w: usize,
    h: usize,
    r: usize,
    i: usize,
    alpha: f32,
) -> f32 {
    let (x, y) = (i % w, i / w);
    let c = patch_confidence(filled, conf, w, h, r, x, y);
    // Front normal n_p: the gradient of the filled indicator (central differences over 3×3).
    let f = |xx: isize, yy: isize| -> f32 {
        if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
            return 0.0;
        }
        filled[yy as usize * w + xx as usize] as u8 as f32
    };
    let (xi, yi) = (x as isize, y as isize);
    // Sobel of the mask.
    let nx = (f(xi + 1, yi - 1) + 2.0 * f(xi + 1, yi) + f(xi + 1, yi + 1))
        - (f(xi - 1, yi - 1) + 2.0 * f(xi - 1, yi) + f(xi - 1, yi + 1));
    let ny = (f(xi - 1, yi + 1) + 2.0 * f(xi, yi + 1) + f(xi + 1, yi + 1))
        - (f(xi - 1, yi - 1) + 2.0 * f(xi, yi - 1) + f(xi + 1, yi - 1));
    let nl = (nx * nx + ny * ny).sqrt();
    let (nx, ny) = if nl > 0.0 { (nx / nl, ny / nl) } else { (0.0, 0.0) };
    // Isophote ∇I⊥: the strongest luminance gradient among filled pixels of the patch
    // whose 4 neighbours are filled (central differences).
    let lum = |j: usize| crate::colour::luminance(img.pixels()[j]);
    let mut best = (0.0f32, 0.0f32, 0.0f32);
    for yy in y.saturating_sub(r).max(1)..=(y + r).min(h - 2) {
        for xx in x.saturating_sub(r).max(1)..=(x + r).min(w - 2) {
            let j = yy * w + xx;
            if !(filled[j] && filled[j - 1] && filled[j + 1] && filled[j - w] && filled[j + w]) {
                continue;
            }
            let gx = 0.5 * (lum(j + 1) - lum(j - 1));
            let gy = 0.5 * (lum(j + w) - lum(j - w));
            let m = gx * gx + gy * gy;
            if m.is_finite() && m > best.0 {
                best = (m, gx, gy);
            }
        }
    }
    // D(p) = |∇I⊥·n| / α with ∇I⊥ = (−g_y, g_x) (Criminisi eq. 3).
    let d = (-best.2 * nx + best.1 * ny).abs() / alpha;
    c * (d + 0.001)
}

/// SSD between the known pixels of the target patch at (px, py) and the source patch
/// at (sx, sy), stopping once it exceeds `bound`.
#[allow(clippy::too_many_arguments)]
fn ssd(
    img: &Image,
    filled: &[bool],
    w: usize,
    h: usize,
    r: usize,
    px: usize,
    py: usize,
    sx: usize,
    sy: usize,
    bound: f64,
) -> f64 {
    let mut s = 0.0f64;
    let (x0, x1) = (px.saturating_sub(r), (px + r).min(w - 1));
    for y in py.saturating_sub(r)..=(py + r).min(h - 1) {
        let syy = sy + y - py;
        for x in x0..=x1 {
            let t = y * w + x;
            if !filled[t] {
                continue;
            }
            let a = img.pixels()[t];
            let b = img.pixels()[syy * w + sx + x - px];
            for c in 0..3 {
                let d = (a[c] - b[c]) as f64;
                s += d * d;
            }
        }
        if s > bound {
            return s;
        }
    }
    s
}

/// Best source centre for the target patch at (px, py): coherent candidates, random
/// candidates, then a random search of shrinking radius (Barnes et al. 2009, §3.2).
#[allow(clippy::too_many_arguments)]
fn best_match(
    img: &Image,
    filled: &[bool],
    came_from: &[u32],
    centres: &[(u32, u32)],
    centre_ok: &[bool],
    w: usize,
    h: usize,
    r: usize,
    px: usize,
    py: usize,
    opts: &InpaintOptions,
    rng: &mut XorShift,
) -> (usize, usize) {
    let mut best = (centres[0].0 as usize, centres[0].1 as usize);
    let mut best_d = f64::INFINITY;
    let try_c = |cx: isize, cy: isize, best: &mut (usize, usize), best_d: &mut f64| {
        if cx < 0 || cy < 0 || cx >= w as isize || cy >= h as isize {
            return;
        }
        let (cx, cy) = (cx as usize, cy as usize);
        if !centre_ok[cy * w + cx] {
            return;
        }
        let d = ssd(img, filled, w, h, r, px, py, cx, cy, *best_d);
        // Ties go to the earlier candidate (strict <): deterministic.
        if d < *best_d {
            *best_d = d;
            *best = (cx, cy);
        }
    };
    // Coherence: a copied neighbour t from s proposes s − (t − p).
    for y in py.saturating_sub(r)..=(py + r).min(h - 1) {
        for x in px.saturating_sub(r)..=(px + r).min(w - 1) {
            let s = came_from[y * w + x];
            if s != u32::MAX {
                let (sx, sy) = ((s as usize % w) as isize, (s as usize / w) as isize);
                try_c(
                    sx - (x as isize - px as isize),
                    sy - (y as isize - py as isize),
                    &mut best,
                    &mut best_d,
                );
            }
        }
    }
    for _ in 0..opts.random_candidates {
        let (cx, cy) = centres[rng.below(centres.len())];
        try_c(cx as isize, cy as isize, &mut best, &mut best_d);
    }
    // Random search around the best: radius halves from the image size to 1.
    let mut rad = w.max(h) as isize;
    while rad >= 1 {
        for _ in 0..opts.refine_samples {
            let dx = rng.below(2 * rad as usize + 1) as isize - rad;
            let dy = rng.below(2 * rad as usize + 1) as isize - rad;
            let (bx, by) = (best.0 as isize, best.1 as isize);
            try_c(bx + dx, by + dy, &mut best, &mut best_d);
        }
        rad /= 2;
    }
    // Final exhaustive look at the 3×3 neighbours of the best.
    let (bx, by) = (best.0 as isize, best.1 as isize);
    for dy in -1..=1 {
        for dx in -1..=1 {
            try_c(bx + dx, by + dy, &mut best, &mut best_d);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;
    use crate::specular::membrane_fill;

    fn hash(x: usize, y: usize, s: u32) -> f32 {
        let mut v = (x as u32).wrapping_mul(0x9e37_79b9) ^ (y as u32).wrapping_mul(0x85eb_ca6b) ^ s;
        v ^= v >> 16;
        v = v.wrapping_mul(0x7feb_352d);
        v ^= v >> 15;
        v = v.wrapping_mul(0x846c_a68b);
        v ^= v >> 16;
        v as f32 / u32::MAX as f32
    }

    fn rect_hole(w: usize, h: usize, x0: usize, y0: usize, x1: usize, y1: usize) -> Plane {
        Plane::from_fn(w, h, |x, y| if (x0..x1).contains(&x) && (y0..y1).contains(&y) { 1.0 } else { 0.0 })
    }

    fn rms_in(a: &Image, b: &Image, hole: &Plane) -> f64 {
        let (mut s, mut n) = (0.0f64, 0usize);
        for ((p, q), m) in a.pixels().iter().zip(b.pixels()).zip(hole.data()) {
            if *m > 0.5 {
                for c in 0..3 {
                    s += ((p[c] - q[c]) as f64).powi(2);
                }
                n += 3;
            }
        }
        (s / n as f64).sqrt()
    }

    /// Diagonal stripes of period 8 px along x + y/2, skin-tinted, plus 1 % noise.
    fn stripes(w: usize, h: usize) -> Image {
        Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
            let t = (x as f32 + 0.5 * y as f32) * std::f32::consts::TAU / 8.0;
            let v = 0.35 + 0.2 * t.sin();
            [0.9 * v, 0.7 * v, 0.55 * v].map(|c| c * (1.0 + 0.01 * (hash(x, y, 3) - 0.5)))
        })
    }

    #[test]
    fn continues_stripes_far_better_than_a_smooth_fill() {
        let (w, h) = (96, 80);
        let img = stripes(w, h);
        let hole = rect_hole(w, h, 38, 30, 62, 50);
        let mut damaged = img.clone();
        for (p, m) in damaged.pixels_mut().iter_mut().zip(hole.data()) {
            if *m > 0.5 {
                *p = [5.0, 0.0, 5.0];
            }
        }
        let exemplar =
            InpaintOptions { seed: 7, structure: Structure::Exemplar, ..InpaintOptions::default() };
        let filled = inpaint_with(&damaged, &hole, None, &exemplar);
        let smooth = membrane_fill(&damaged, &hole);
        let (e_fill, e_smooth) = (rms_in(&filled, &img, &hole), rms_in(&smooth, &img, &hole));
        eprintln!("stripes: rms in hole exemplar {e_fill:.4}, membrane {e_smooth:.4}");
        assert!(e_fill < 0.2 * e_smooth, "exemplar {e_fill} vs membrane {e_smooth}");
        // Outside the hole: bit-for-bit unchanged.
        for ((a, b), m) in filled.pixels().iter().zip(damaged.pixels()).zip(hole.data()) {
            if *m <= 0.5 {
                assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
            }
        }
    }

    #[test]
    fn fills_noise_texture_with_texture_not_blur() {
        // Skin-like: smooth tone plus pore-scale noise; the fill must keep the noise's
        // local contrast (a membrane fill has none).
        let (w, h) = (90, 90);
        let img = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
            let base = 0.4 + 0.05 * (x as f32 / 30.0).sin();
            let n = 0.06 * (hash(x, y, 9) - 0.5);
            [0.62 * (base + n), 0.45 * (base + n), 0.36 * (base + n)]
        });
        let hole = Plane::from_fn(w, h, |x, y| {
            let (dx, dy) = (x as f32 - 45.0, y as f32 - 45.0);
            if dx * dx / 400.0 + dy * dy / 64.0 < 1.0 {
                1.0
            } else {
                0.0
            }
        });
        let out = inpaint(&img, &hole, None, 1);
        // Local contrast: mean |Laplacian| of the green channel inside vs outside.
        let lap = |im: &Image, inside: bool| {
            let (mut s, mut k) = (0.0f32, 0);
            for y in 1..h - 1 {
                for x in 1..w - 1 {
                    if (hole.get(x, y) > 0.5) != inside {
                        continue;
                    }
                    let g = |xx: usize, yy: usize| im.get(xx, yy)[1];
                    s += (4.0 * g(x, y) - g(x - 1, y) - g(x + 1, y) - g(x, y - 1) - g(x, y + 1)).abs();
                    k += 1;
                }
            }
            s / k as f32
        };
        let ratio = lap(&out, true) / lap(&img, false);
        let smooth = lap(&membrane_fill(&img, &hole), true) / lap(&img, false);
        eprintln!("noise texture: contrast ratio exemplar {ratio:.3}, membrane {smooth:.3}");
        assert!(ratio > 0.8 && ratio < 1.3, "contrast ratio {ratio}");
        assert!(smooth < 0.2);
        // Mean colour preserved within 3 %.
        let mean = |im: &Image| {
            let (mut s, mut k) = (0.0f32, 0);
            for (p, m) in im.pixels().iter().zip(hole.data()) {
                if *m > 0.5 {
                    s += p[1];
                    k += 1;
                }
            }
            s / k as f32
        };
        assert!((mean(&out) / mean(&img) - 1.0).abs() < 0.03);
    }

    #[test]
    fn deterministic_and_exposure_exact() {
        let img = stripes(64, 64);
        let hole = rect_hole(64, 64, 20, 24, 40, 36);
        let a = inpaint(&img, &hole, None, 42);
        let b = inpaint(&img, &hole, None, 42);
        assert_eq!(a, b);
        // A power-of-two exposure change scales the result exactly.
        let c = inpaint(&img.scaled(4.0), &hole, None, 42);
        assert_eq!(c, a.scaled(4.0));
    }

    #[test]
    fn uses_only_the_given_source_region() {
        // Left half red, right half blue; hole on the boundary; source = left only.
        let (w, h) = (80, 40);
        let img = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
            let n = 0.02 * hash(x, y, 1);
            if x < 40 {
                [0.6 + n, 0.1, 0.1]
            } else {
                [0.1, 0.1, 0.6 + n]
            }
        });
        let hole = rect_hole(w, h, 34, 12, 46, 28);
        let source = Plane::from_fn(w, h, |x, _| if x < 30 { 1.0 } else { 0.0 });
        let out = inpaint(&img, &hole, Some(&source), 3);
        for (p, m) in out.pixels().iter().zip(hole.data()) {
            if *m > 0.5 {
                assert!(p[0] > 0.55 && p[2] < 0.15, "{p:?}");
            }
        }
        // No room for a patch: the membrane fill takes over (finite, bounded).
        let tiny = Plane::from_fn(w, h, |x, y| if x < 3 && y < 3 { 1.0 } else { 0.0 });
        let out = inpaint(&img, &hole, Some(&tiny), 3);
        assert!(out.pixels().iter().all(|p| p.iter().all(|v| v.is_finite() && *v < 0.7)));
    }

    #[test]
    #[ignore = "timing run: cargo test --lib -- --ignored inpaint_1024 --nocapture"]
    fn inpaint_1024_timing() {
        // The peers' hole shape (40×200 px in a 1024² image) on a noise texture.
        let n = 1024;
        let img = Image::from_fn(n, n, ColourSpace::LinRec709, |x, y| {
            let v =
                0.4 + 0.1 * (x as f32 / 90.0).sin() * (y as f32 / 70.0).cos() + 0.05 * (hash(x, y, 2) - 0.5);
            [0.9 * v, 0.7 * v, 0.55 * v]
        });
        let hole = rect_hole(n, n, 412, 492, 612, 532);
        let t = std::time::Instant::now();
        let out = inpaint(&img, &hole, None, 0);
        let s = t.elapsed().as_secs_f64();
        let mse = rms_in(&out, &img, &hole).powi(2);
        let mse_smooth = rms_in(&membrane_fill(&img, &hole), &img, &hole).powi(2);
        // PSNR rewards the mean: on noise a copied texture scores ~3 dB below a blur.
        eprintln!(
            "1024², 8000 px hole: {s:.3} s, PSNR hole {:.2} dB (membrane {:.2} dB)",
            -10.0 * mse.log10(),
            -10.0 * mse_smooth.log10()
        );
    }
}

#[cfg(test)]
mod props {
    use super::*;
    use crate::colour::ColourSpace;
    use proptest::prelude::*;

    use crate::test_support::uniform_f32 as f;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Any hole: pixels outside it are untouched, inside they are finite, and the
        /// result is deterministic.
        #[test]
        fn outside_untouched_inside_finite(
            vals in proptest::collection::vec(f(0.0, 2.0), 40 * 32 * 3),
            (x0, y0, hw, hh) in (0usize..36, 0usize..28, 1usize..16, 1usize..16),
            seed in any::<u64>(),
        ) {
            let (w, h) = (40, 32);
            let px: Vec<[f32; 3]> = vals.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
            let img = Image::from_rgb(w, h, px, ColourSpace::LinRec709).unwrap();
            let hole = Plane::from_fn(w, h, |x, y| ((x0..x0 + hw).contains(&x) && (y0..y0 + hh).contains(&y)) as u8 as f32);
            let out = inpaint(&img, &hole, None, seed);
            for ((a, b), m) in out.pixels().iter().zip(img.pixels()).zip(hole.data()) {
                if *m <= 0.5 {
                    prop_assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
                } else {
                    prop_assert!(a.iter().all(|v| v.is_finite()));
                }
            }
            prop_assert_eq!(out, inpaint(&img, &hole, None, seed));
        }
    }
}
