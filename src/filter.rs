//! The crate's one set of low-pass filters on [`Plane`] and [`Image`]: separable
//! Gaussian blur, box filter, their *normalised* (masked) forms and a windowed
//! percentile, parallel over rows with rayon. Users: `masks` (feathering),
//! `transfer` (the illumination ratio S of DESIGN.md "Cover"), `skin` (the feature
//! low-pass), `specular` (the robust local diffuse level), `synth`.
//!
//! Borders: every filter renormalises by the kernel weight that falls inside the
//! image (normalised convolution, Knutsson & Westin 1993), so a constant stays
//! constant up to the border and nothing is invented outside. The masked forms
//! ([`masked_gaussian_plane`], [`masked_gaussian_image`]) compute
//! `blur(w·v) / blur(w)`, the low-pass of `v` over the pixels that carry weight `w`
//! (`skin`'s feature low-pass, `transfer`'s illumination ratio).
//!
//! All filters are linear in the data, so scaling the input by k scales the output
//! by k (DESIGN.md "exposure invariance").
//!
//! Large radii: an exact sampled Gaussian costs O(σ) per pixel; above
//! [`EXACT_SIGMA_MAX`] the blur is three successive box filters of widths chosen
//! to match σ (Kovesi 2010, "Fast almost-Gaussian filtering"), O(1) per pixel.

use crate::image::{Image, Plane};
use rayon::prelude::*;

/// Above this σ (pixels) [`gaussian_plane`] uses three box passes instead of an
/// exact sampled kernel (3: the exact kernel's 6σ+1 taps per pass were 40 % of a
/// transfer's instructions at 12, callgrind; the boxes' σ is within 5 %, their
/// shape a piecewise quadratic close to the Gaussian).
pub const EXACT_SIGMA_MAX: f32 = 3.0;

/// Normalised sampled Gaussian kernel of radius ⌈3σ⌉ (weights sum to 1).
fn gaussian_kernel(sigma: f32) -> Vec<f32> {
    let r = (3.0 * sigma).ceil().max(1.0) as usize;
    // g(i) = exp(−i²/2σ²), the sampled Gaussian.
    let k: Vec<f32> = (0..=2 * r)
        .map(|i| {
            let d = i as f32 - r as f32;
            (-d * d / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let s: f32 = k.iter().sum();
    k.into_iter().map(|v| v / s).collect()
}

/// Box widths (odd) for three passes approximating a Gaussian of `sigma`
/// (Kovesi 2010, eq. for w_l, w_u and m).
fn box_radii_for_gaussian(sigma: f32) -> [usize; 3] {
    let n = 3.0f32;
    // w_ideal = sqrt(12σ²/n + 1) (Kovesi 2010, eq. 3).
    let w_ideal = (12.0 * sigma * sigma / n + 1.0).sqrt();
    let mut wl = w_ideal.floor() as i64;
    if wl % 2 == 0 {
        wl -= 1;
    }
    let wl = wl.max(1);
    let wu = wl + 2;
    // m = (12σ² − n·wl² − 4n·wl − 3n) / (−4wl − 4) (Kovesi 2010, eq. 5).
    let wlf = wl as f32;
    let m = ((12.0 * sigma * sigma - n * wlf * wlf - 4.0 * n * wlf - 3.0 * n) / (-4.0 * wlf - 4.0)).round();
    let m = m.clamp(0.0, 3.0) as usize;
    let mut r = [0usize; 3];
    for (i, ri) in r.iter_mut().enumerate() {
        let w = if i < m { wl } else { wu };
        *ri = ((w - 1) / 2) as usize;
    }
    r
}

/// Correlates each row of `src` (width `w`) with `kernel` (centred), renormalising
/// by the in-image weight at the borders.
fn conv_rows(src: &[f32], w: usize, kernel: &[f32], dst: &mut [f32]) {
    let r = kernel.len() / 2;
    dst.par_chunks_mut(w).zip(src.par_chunks(w)).for_each(|(out, row)| {
        for (x, o) in out.iter_mut().enumerate() {
            let lo = x.saturating_sub(r);
            let hi = (x + r).min(w - 1);
            let mut acc = 0.0f32;
            let mut ws = 0.0f32;
            for (xx, v) in row.iter().enumerate().take(hi + 1).skip(lo) {
                let k = kernel[xx + r - x];
                acc += k * v;
                ws += k;
            }
            *o = acc / ws;
        }
    });
}

/// Column pass of [`conv_rows`]: one output row at a time (cache-friendly).
fn conv_cols(src: &[f32], w: usize, h: usize, kernel: &[f32], dst: &mut [f32]) {
    let r = kernel.len() / 2;
    dst.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let lo = y.saturating_sub(r);
        let hi = (y + r).min(h - 1);
        out.iter_mut().for_each(|o| *o = 0.0);
        let mut ws = 0.0f32;
        for yy in lo..=hi {
            let k = kernel[yy + r - y];
            ws += k;
            for (o, v) in out.iter_mut().zip(&src[yy * w..(yy + 1) * w]) {
                *o += k * v;
            }
        }
        let inv = 1.0 / ws;
        out.iter_mut().for_each(|o| *o *= inv);
    });
}

/// Box mean of radius `r` along one row by a running sum (f64), count-normalised at
/// the borders (only in-image samples are averaged).
fn box_row(src: &[f32], dst: &mut [f32], r: usize) {
    let w = src.len();
    let mut acc: f64 = src[..(r + 1).min(w)].iter().map(|v| *v as f64).sum();
    // Interior: x ≥ r and x + r + 1 < w, a full window of 2r + 1 samples.
    let (i0, i1) = (r.min(w), w.saturating_sub(r + 1).max(r.min(w)));
    for x in 0..i0 {
        box_border_step(src, dst, r, x, &mut acc);
    }
    if i1 > i0 {
        let inv = 1.0 / (2 * r + 1) as f64;
        let (head, tail) = (&src[i0 + r + 1..], &src[i0 - r..]);
        for ((d, &add), &sub) in dst[i0..i1].iter_mut().zip(head).zip(tail) {
            *d = (acc * inv) as f32;
            // The difference is formed off the running sum's dependency chain.
            acc += add as f64 - sub as f64;
        }
    }
    for x in i1..w {
        box_border_step(src, dst, r, x, &mut acc);
    }
}

/// One [`box_row`] step at a border: the window [x − r, x + r] clipped to the row,
/// divided by its sample count; then the running sum moves on by one.
fn box_border_step(src: &[f32], dst: &mut [f32], r: usize, x: usize, acc: &mut f64) {
    let w = src.len();
    let (lo, hi) = (x.saturating_sub(r), (x + r).min(w - 1));
    dst[x] = (*acc / (hi + 1 - lo) as f64) as f32;
    if x + r + 1 < w {
        *acc += src[x + r + 1] as f64;
    }
    if x >= r {
        *acc -= src[x - r] as f64;
    }
}

/// Successive box means of the given radii along every row (in parallel).
fn boxes_rows(src: &[f32], w: usize, radii: &[usize]) -> Vec<f32> {
    let mut out = vec![0.0; src.len()];
    out.par_chunks_mut(w).zip(src.par_chunks(w)).for_each(|(o, row)| {
        let mut a = row.to_vec();
        let mut b = vec![0.0; w];
        for &r in radii {
            box_row(&a, &mut b, r);
            std::mem::swap(&mut a, &mut b);
        }
        o.copy_from_slice(&a);
    });
    out
}

/// Fewest rows per rayon task of [`box_cols`]; each band starts its own running sums.
const BAND: usize = 64;

/// Box mean of radius `r` down every column, count-normalised at the top and bottom:
/// running sums over whole rows (f64, one per column), so the inner loops run along
/// memory and no transpose is needed. Bands of output rows run in parallel, each
/// starting from the sum of its first window (2r + 1 rows), so a band is at least 4r
/// rows: that start costs at most about half a pass more.
fn box_cols(src: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    let mut out = vec![0.0; src.len()];
    let row = |y: usize| &src[y * w..][..w];
    let rows_per_band = (4 * r).max(BAND);
    out.par_chunks_mut(w * rows_per_band).enumerate().for_each(|(band, o)| {
        let y0 = band * rows_per_band;
        let mut acc = vec![0.0f64; w];
        // The window of y0 is [y0 − r, y0 + r] clipped to the image.
        for y in y0.saturating_sub(r)..=(y0 + r).min(h - 1) {
            for (a, &v) in acc.iter_mut().zip(row(y)) {
                *a += f64::from(v);
            }
        }
        for (k, out_row) in o.chunks_mut(w).enumerate() {
            let y = y0 + k;
            let (lo, hi) = (y.saturating_sub(r), (y + r).min(h - 1));
            let inv = 1.0 / (hi + 1 - lo) as f64;
            for (v, &a) in out_row.iter_mut().zip(&acc) {
                *v = (a * inv) as f32;
            }
            // Slide the window down by one row: add y + r + 1, drop y − r.
            match (y + r + 1 < h, y >= r) {
                (true, true) => {
                    for ((a, &add), &sub) in acc.iter_mut().zip(row(y + r + 1)).zip(row(y - r)) {
                        *a += f64::from(add) - f64::from(sub);
                    }
                }
                (true, false) => acc.iter_mut().zip(row(y + r + 1)).for_each(|(a, &v)| *a += f64::from(v)),
                (false, true) => acc.iter_mut().zip(row(y - r)).for_each(|(a, &v)| *a -= f64::from(v)),
                (false, false) => {}
            }
        }
    });
    out
}

/// Separable box passes of `radii` along rows, then down columns. Count normalisation
/// is separable (a clipped window has clipped width × clipped height samples), so this
/// is the 2-D count-normalised box mean, applied in turn.
fn boxes(p: &Plane, radii: &[usize]) -> Plane {
    let (w, h) = (p.width(), p.height());
    let mut data = boxes_rows(p.data(), w, radii);
    for &r in radii {
        data = box_cols(&data, w, h, r);
    }
    Plane::from_vec(w, h, data).expect("size preserved")
}

/// Box mean over the `(2r+1)²` window, count-normalised at the image border.
pub fn box_plane(p: &Plane, radius: usize) -> Plane {
    let (w, h) = (p.width(), p.height());
    if w == 0 || h == 0 || radius == 0 {
        return p.clone();
    }
    boxes(p, &[radius])
}

/// Gaussian blur of standard deviation `sigma` pixels (σ ≤ 0 or non-finite: copy).
pub fn gaussian_plane(p: &Plane, sigma: f32) -> Plane {
    let (w, h) = (p.width(), p.height());
    if w == 0 || h == 0 || !sigma.is_finite() || sigma <= 0.0 {
        return p.clone();
    }
    if sigma > EXACT_SIGMA_MAX {
        return boxes(p, &box_radii_for_gaussian(sigma));
    }
    let k = gaussian_kernel(sigma);
    let mut tmp = vec![0.0; w * h];
    let mut out = vec![0.0; w * h];
    conv_rows(p.data(), w, &k, &mut tmp);
    conv_cols(&tmp, w, h, &k, &mut out);
    Plane::from_vec(w, h, out).expect("size preserved")
}

/// How far (pixels) [`gaussian_plane`]'s filter reaches on each side, over all passes.
pub(crate) fn gaussian_reach(sigma: f32) -> usize {
    if sigma > EXACT_SIGMA_MAX {
        box_radii_for_gaussian(sigma).iter().sum()
    } else {
        gaussian_kernel(sigma).len() / 2
    }
}

/// [`gaussian_plane`] of a plane that is zero but for a small part (a region mask to
/// feather): the blur is computed on the non-zero pixels' bounding box grown by twice
/// the filter's reach, and is zero elsewhere. The same values as the whole-plane blur:
/// a window that meets the smaller box's edge holds only zeros, and beyond the reach of
/// the non-zero pixels the blur is zero (but for f64 running-sum residues below 1e-30).
pub fn gaussian_plane_of_support(p: &Plane, sigma: f32) -> Plane {
    let (w, h) = (p.width(), p.height());
    if w == 0 || h == 0 || !sigma.is_finite() || sigma <= 0.0 {
        return p.clone();
    }
    // Per row, the first and last non-zero column.
    let rows: Vec<Option<(usize, usize)>> = p
        .data()
        .par_chunks(w)
        .map(|row| Some((row.iter().position(|v| *v != 0.0)?, row.iter().rposition(|v| *v != 0.0)?)))
        .collect();
    let Some(y_first) = rows.iter().position(Option::is_some) else {
        return Plane::zeros(w, h);
    };
    let y_last = rows.iter().rposition(Option::is_some).expect("a first row has a last");
    let (x_first, x_last) =
        rows.iter().flatten().fold((usize::MAX, 0), |(lo, hi), &(a, b)| (lo.min(a), hi.max(b)));
    let m = 2 * gaussian_reach(sigma) + 1;
    let (x0, y0) = (x_first.saturating_sub(m), y_first.saturating_sub(m));
    let (x1, y1) = ((x_last + m).min(w - 1), (y_last + m).min(h - 1));
    let (bw, bh) = (x1 + 1 - x0, y1 + 1 - y0);
    if bw * bh * 4 > w * h * 3 {
        return gaussian_plane(p, sigma);
    }
    let part = Plane::from_vec(
        bw,
        bh,
        (0..bh).flat_map(|y| &p.data()[(y0 + y) * w + x0..][..bw]).copied().collect(),
    )
    .expect("size");
    let blurred = gaussian_plane(&part, sigma);
    let mut out = Plane::zeros(w, h);
    out.data_mut()[y0 * w..(y1 + 1) * w].par_chunks_mut(w).zip(blurred.data().par_chunks(bw)).for_each(
        |(o, b)| {
            o[x0..=x1].copy_from_slice(b);
        },
    );
    out
}

/// Gaussian blur of every channel of an image (alpha and metadata kept).
pub fn gaussian_image(img: &Image, sigma: f32) -> Image {
    let mut out = img.clone();
    for c in 0..3 {
        out.set_channel(c, &gaussian_plane(&img.channel(c), sigma));
    }
    out
}

/// Normalised (masked) Gaussian: `blur(w·v) / blur(w)`, and `blur(w)` itself
/// (Knutsson & Westin 1993). Where `blur(w)` is below `1e-6` the result is 0.
pub fn masked_gaussian_plane(v: &Plane, weight: &Plane, sigma: f32) -> (Plane, Plane) {
    let den = gaussian_plane(weight, sigma);
    (masked_gaussian_plane_over(v, weight, &den, sigma), den)
}

/// [`masked_gaussian_plane`] with `blur(w)` already made (`den = gaussian_plane(weight,
/// sigma)`), for several planes blurred over one weight: the same values.
pub fn masked_gaussian_plane_over(v: &Plane, weight: &Plane, den: &Plane, sigma: f32) -> Plane {
    let wv = Plane::from_vec(
        v.width(),
        v.height(),
        v.data().par_iter().zip(weight.data().par_iter()).map(|(a, b)| a * b).collect(),
    )
    .expect("same size");
    let num = gaussian_plane(&wv, sigma);
    let out = num
        .data()
        .par_iter()
        .zip(den.data().par_iter())
        .map(|(n, d)| if *d > 1e-6 { n / d } else { 0.0 })
        .collect();
    Plane::from_vec(v.width(), v.height(), out).expect("same size")
}

/// [`masked_gaussian_plane`] on every channel; also returns `blur(w)`.
pub fn masked_gaussian_image(img: &Image, weight: &Plane, sigma: f32) -> (Image, Plane) {
    let den = gaussian_plane(weight, sigma);
    let mut out = img.clone();
    for c in 0..3 {
        let ch = img.channel(c);
        let wv = Plane::from_vec(
            ch.width(),
            ch.height(),
            ch.data().iter().zip(weight.data()).map(|(a, b)| a * b).collect(),
        )
        .expect("same size");
        let num = gaussian_plane(&wv, sigma);
        let q = Plane::from_vec(
            ch.width(),
            ch.height(),
            num.data().iter().zip(den.data()).map(|(n, d)| if *d > 1e-6 { n / d } else { 0.0 }).collect(),
        )
        .expect("same size");
        out.set_channel(c, &q);
    }
    (out, den)
}

/// Samples per window radius above which [`masked_percentile_image`] sub-samples.
pub const PERCENTILE_SAMPLES_PER_RADIUS: usize = 24;

/// Robust local level: per channel, the `q`-quantile (0..1) of the pixels with
/// `weight > 0.5` in the `(2r+1)²` window, evaluated on a grid of tiles `r/2` apart
/// and interpolated bilinearly between tile centres (a windowed percentile filter,
/// the robust analogue of a box mean: outliers covering less than `1 − q` of a
/// window do not move it). Windows wider than 2·[`PERCENTILE_SAMPLES_PER_RADIUS`]
/// pixels are sampled on a fixed sub-grid (every `⌊r / 24⌋`-th row and column, anchored
/// at the image origin): still ≥ 48² samples per full window, so the quantile's
/// sampling error stays far below the skin's own texture, at 1/stride² of the cost.
/// Tiles with fewer than 16 weighted samples take the value of the nearest tiles that
/// have them; an image without any gives zeros.
/// Equivariant under scaling: k·img ⇒ k·result.
pub fn masked_percentile_image(img: &Image, weight: &Plane, radius: usize, q: f32) -> Image {
    let (w, h) = img.dimensions();
    let r = radius.max(1);
    let q = if q.is_finite() { q.clamp(0.0, 1.0) } else { 0.5 };
    let t = (r / 2).max(1);
    let stride = (r / PERCENTILE_SAMPLES_PER_RADIUS).max(1);
    let (gw, gh) = (w.div_ceil(t) + 1, h.div_ceil(t) + 1);
    // Only pixels with weight > 0.5 count: scan just their bounding box (same result,
    // much less work when the weighted region is a face in a larger frame).
    let rows: Vec<Option<(usize, usize)>> = weight
        .data()
        .par_chunks(w.max(1))
        .map(|row| Some((row.iter().position(|v| *v > 0.5)?, row.iter().rposition(|v| *v > 0.5)? + 1)))
        .collect();
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (w, 0, h, 0);
    for (y, &(a, b)) in rows.iter().enumerate().filter_map(|(y, r)| r.as_ref().map(|r| (y, r))) {
        x_lo = x_lo.min(a);
        x_hi = x_hi.max(b);
        y_lo = y_lo.min(y);
        y_hi = y_hi.max(y + 1);
    }
    let mut grid: Vec<Option<[f32; 3]>> = (0..gh)
        .into_par_iter()
        .flat_map_iter(|gy| {
            let mut buf: [Vec<f32>; 3] = [Vec::new(), Vec::new(), Vec::new()];
            (0..gw)
                .map(|gx| {
                    let (cx, cy) = (gx * t, gy * t);
                    buf.iter_mut().for_each(Vec::clear);
                    let ys = cy.saturating_sub(r).max(y_lo).next_multiple_of(stride);
                    let xs = cx.saturating_sub(r).max(x_lo).next_multiple_of(stride);
                    for y in (ys..(cy + r + 1).min(h).min(y_hi)).step_by(stride) {
                        for x in (xs..(cx + r + 1).min(w).min(x_hi)).step_by(stride) {
                            let p = img.get(x, y);
                            if weight.get(x, y) > 0.5 && p.iter().all(|v| v.is_finite()) {
                                for c in 0..3 {
                                    buf[c].push(p[c]);
                                }
                            }
                        }
                    }
                    if buf[0].len() < 16 {
                        return None;
                    }
                    let mut v = [0.0f32; 3];
                    for c in 0..3 {
                        let k = ((buf[c].len() - 1) as f32 * q).round() as usize;
                        let (_, m, _) = buf[c].select_nth_unstable_by(k, f32::total_cmp);
                        v[c] = *m;
                    }
                    Some(v)
                })
                .collect::<Vec<_>>()
        })
        .collect();
    // Fill empty tiles from their neighbours (repeated 8-neighbour averaging).
    if grid.iter().any(|g| g.is_some()) {
        while grid.iter().any(|g| g.is_none()) {
            let prev = grid.clone();
            for gy in 0..gh {
                for gx in 0..gw {
                    if prev[gy * gw + gx].is_some() {
                        continue;
                    }
                    let (mut acc, mut n) = ([0.0f32; 3], 0);
                    for ny in gy.saturating_sub(1)..(gy + 2).min(gh) {
                        for nx in gx.saturating_sub(1)..(gx + 2).min(gw) {
                            if let Some(v) = prev[ny * gw + nx] {
                                for c in 0..3 {
                                    acc[c] += v[c];
                                }
                                n += 1;
                            }
                        }
                    }
                    if n > 0 {
                        grid[gy * gw + gx] = Some(acc.map(|a| a / n as f32));
                    }
                }
            }
        }
    }
    let mut out = img.clone();
    out.pixels_mut().par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
        let fy = y as f32 / t as f32;
        let iy = (fy.floor() as usize).min(gh - 1);
        let ty = fy - iy as f32;
        for (x, o) in row.iter_mut().enumerate() {
            let fx = x as f32 / t as f32;
            let ix = (fx.floor() as usize).min(gw - 1);
            let tx = fx - ix as f32;
            let g = |dx: usize, dy: usize| {
                grid[(iy + dy).min(gh - 1) * gw + (ix + dx).min(gw - 1)].unwrap_or([0.0; 3])
            };
            let (a, b, c, d) = (g(0, 0), g(1, 0), g(0, 1), g(1, 1));
            for k in 0..3 {
                // Bilinear interpolation between the four tile centres.
                o[k] = (1.0 - ty) * ((1.0 - tx) * a[k] + tx * b[k]) + ty * ((1.0 - tx) * c[k] + tx * d[k]);
            }
        }
    });
    out
}

/// Square grey dilation (`pick = f32::max`, `init = 0` for weights ≥ 0) or erosion
/// (`f32::min`, `init = 1` for weights ≤ 1) of half-width `r`, clipped at the borders:
/// separable, rows in parallel (each output row is independent).
pub fn square_extremum(p: &Plane, r: usize, init: f32, pick: fn(f32, f32) -> f32) -> Plane {
    let (w, h) = (p.width(), p.height());
    let mut rows = vec![0.0f32; w * h];
    rows.par_chunks_mut(w.max(1)).zip(p.data().par_chunks(w.max(1))).for_each(|(out, row)| {
        for (x, o) in out.iter_mut().enumerate() {
            let (lo, hi) = (x.saturating_sub(r), (x + r).min(w - 1));
            *o = row[lo..=hi].iter().copied().fold(init, pick);
        }
    });
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, o)| {
        let (lo, hi) = (y.saturating_sub(r), (y + r).min(h - 1));
        for (x, v) in o.iter_mut().enumerate() {
            *v = (lo..=hi).map(|yy| rows[yy * w + x]).fold(init, pick);
        }
    });
    Plane::from_vec(w, h, out).expect("size")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(w: usize, h: usize, seed: u32) -> Plane {
        Plane::from_fn(w, h, |x, y| {
            // Integer hash (Wang-style mix) of the coordinates: deterministic noise.
            let mut s = (x as u32).wrapping_mul(0x9e37_79b9) ^ (y as u32).wrapping_mul(0x85eb_ca6b) ^ seed;
            s ^= s >> 16;
            s = s.wrapping_mul(0x7feb_352d);
            s ^= s >> 15;
            (s as f32) / (u32::MAX as f32)
        })
    }

    #[test]
    fn constant_stays_constant_including_borders() {
        let p = Plane::filled(37, 23, 0.7);
        for s in [0.8, 3.0, 20.0] {
            let b = gaussian_plane(&p, s);
            assert!(b.data().iter().all(|v| (v - 0.7).abs() < 1e-5), "sigma {s}");
        }
        let b = box_plane(&p, 5);
        assert!(b.data().iter().all(|v| (v - 0.7).abs() < 1e-5));
    }

    #[test]
    fn impulse_response_has_the_requested_variance() {
        // An impulse far from the border: the blurred plane's second moment is σ².
        for sigma in [2.0f32, 5.0, 16.0, 30.0] {
            let n = 301;
            let mut p = Plane::zeros(n, 1);
            p.set(n / 2, 0, 1.0);
            let b = gaussian_plane(&p, sigma);
            let mass: f32 = b.data().iter().sum();
            let var: f32 =
                b.data().iter().enumerate().map(|(i, v)| v * (i as f32 - (n / 2) as f32).powi(2)).sum();
            assert!((mass - 1.0).abs() < 1e-4);
            assert!((var.sqrt() - sigma).abs() / sigma < 0.05, "sigma {sigma}: got {}", var.sqrt());
        }
    }

    #[test]
    fn linear_in_the_data() {
        let p = noise(40, 30, 7);
        let k = 3.7;
        let a = gaussian_plane(&p, 2.5);
        let mut q = p.clone();
        q.data_mut().iter_mut().for_each(|v| *v *= k);
        let b = gaussian_plane(&q, 2.5);
        for (x, y) in a.data().iter().zip(b.data()) {
            assert!((x * k - y).abs() < 1e-5);
        }
    }

    #[test]
    fn masked_blur_ignores_unweighted_pixels() {
        // Left half 1 with weight 1, right half 100 with weight 0: result ≈ 1 everywhere.
        let v = Plane::from_fn(32, 8, |x, _| if x < 16 { 1.0 } else { 100.0 });
        let w = Plane::from_fn(32, 8, |x, _| if x < 16 { 1.0 } else { 0.0 });
        let (m, _) = masked_gaussian_plane(&v, &w, 3.0);
        for x in 0..24 {
            assert!((m.get(x, 4) - 1.0).abs() < 1e-5, "x {x}: {}", m.get(x, 4));
        }
    }

    #[test]
    fn percentile_ignores_sparse_outliers_and_scales() {
        use crate::colour::ColourSpace;
        // 0.5 everywhere with 10 % of pixels at 50: the median stays 0.5.
        let img = Image::from_fn(60, 40, ColourSpace::LinRec709, |x, y| {
            if (x * 7 + y * 3) % 10 == 0 {
                [50.0; 3]
            } else {
                [0.5, 0.4, 0.3]
            }
        });
        let all = Plane::filled(60, 40, 1.0);
        let m = masked_percentile_image(&img, &all, 6, 0.5);
        assert!(m.pixels().iter().all(|p| (p[0] - 0.5).abs() < 1e-6 && (p[2] - 0.3).abs() < 1e-6));
        let m2 = masked_percentile_image(&img.scaled(4.0), &all, 6, 0.5);
        assert_eq!(m2, m.scaled(4.0));
        // Unweighted pixels are ignored, and tiles without samples borrow neighbours'.
        let left = Plane::from_fn(60, 40, |x, _| if x < 20 { 1.0 } else { 0.0 });
        let m3 = masked_percentile_image(&img, &left, 6, 0.5);
        assert!((m3.get(59, 20)[1] - 0.4).abs() < 1e-6);
    }

    #[test]
    fn box_row_matches_brute_force_at_every_width_and_radius() {
        // Widths below, at and above the full window 2r + 1 (border-only, one interior
        // sample, long interior).
        for w in 1usize..24 {
            for r in 0usize..12 {
                let src: Vec<f32> = (0..w).map(|i| ((i * 37 % 11) as f32) - 4.5).collect();
                let mut dst = vec![f32::NAN; w];
                box_row(&src, &mut dst, r);
                for x in 0..w {
                    let (lo, hi) = (x.saturating_sub(r), (x + r).min(w - 1));
                    let want = src[lo..=hi].iter().map(|&v| f64::from(v)).sum::<f64>() / (hi + 1 - lo) as f64;
                    assert!(
                        (f64::from(dst[x]) - want).abs() < 1e-5,
                        "w {w} r {r} x {x}: {} vs {want}",
                        dst[x]
                    );
                }
            }
        }
    }

    #[test]
    fn support_blur_equals_the_whole_plane_blur() {
        let (w, h) = (300, 220);
        // Small blobs in the middle, at a corner, at an edge; σ in both regimes.
        let blobs: [&[(usize, usize, usize, usize)]; 4] =
            [&[(140, 100, 9, 7)], &[(0, 0, 12, 5)], &[(290, 60, 10, 40), (20, 200, 3, 20)], &[]];
        for blob in blobs {
            let mut p = Plane::zeros(w, h);
            for &(x0, y0, bw, bh) in blob {
                for y in y0..y0 + bh {
                    for x in x0..x0 + bw {
                        p.data_mut()[y * w + x] = 0.25 + ((x * 7 + y * 3) % 11) as f32 / 11.0;
                    }
                }
            }
            for sigma in [0.8f32, 2.5, 3.5, 7.0, 19.0] {
                let (got, want) = (gaussian_plane_of_support(&p, sigma), gaussian_plane(&p, sigma));
                let worst =
                    got.data().iter().zip(want.data()).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
                assert!(worst <= 1e-7, "blobs {blob:?} σ {sigma}: max |Δ| {worst}");
                if blob.is_empty() {
                    assert!(got.data().iter().all(|v| *v == 0.0));
                }
            }
        }
        // A plane that is non-zero nearly everywhere takes the whole-plane path.
        let dense = Plane::filled(40, 30, 1.0);
        assert_eq!(gaussian_plane_of_support(&dense, 4.0).data(), gaussian_plane(&dense, 4.0).data());
    }

    #[test]
    fn box_cols_match_brute_force_across_bands() {
        // Heights below, at and across BAND; radii from 0 to beyond the height.
        for h in [1usize, 2, 7, 63, 64, 65, 130, 200] {
            for r in [0usize, 1, 3, 40, 70, 250] {
                let w = 5;
                let src: Vec<f32> = (0..w * h).map(|i| ((i * 53 % 19) as f32) - 9.0).collect();
                let got = box_cols(&src, w, h, r);
                for y in 0..h {
                    let (lo, hi) = (y.saturating_sub(r), (y + r).min(h - 1));
                    for x in 0..w {
                        let want = (lo..=hi).map(|yy| f64::from(src[yy * w + x])).sum::<f64>()
                            / (hi + 1 - lo) as f64;
                        assert!((f64::from(got[y * w + x]) - want).abs() < 1e-5, "h {h} r {r} ({x}, {y})");
                    }
                }
            }
        }
    }

    #[test]
    fn box_matches_brute_force() {
        let p = noise(19, 13, 3);
        let r = 2usize;
        let b = box_plane(&p, r);
        for y in 0..13usize {
            for x in 0..19usize {
                let (mut s, mut n) = (0.0, 0.0);
                for yy in y.saturating_sub(r)..=(y + r).min(12) {
                    for xx in x.saturating_sub(r)..=(x + r).min(18) {
                        s += p.get(xx, yy);
                        n += 1.0;
                    }
                }
                assert!((b.get(x, y) - s / n).abs() < 1e-5);
            }
        }
    }
}

#[cfg(test)]
mod props {
    use super::*;
    use proptest::prelude::*;

    use crate::test_support::uniform_f32 as f;

    fn plane() -> impl Strategy<Value = Plane> {
        (1usize..24, 1usize..24).prop_flat_map(|(w, h)| {
            proptest::collection::vec(f(-1e3, 1e3), w * h)
                .prop_map(move |v| Plane::from_vec(w, h, v).unwrap())
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// A positive normalised kernel: every output lies within the input's range.
        #[test]
        fn gaussian_and_box_stay_within_the_input_range(p in plane(), sigma in f(0.1, 40.0), r in 0usize..9) {
            let lo = p.data().iter().copied().fold(f32::INFINITY, f32::min);
            let hi = p.data().iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let tol = 1e-3 * (hi - lo).abs().max(1.0);
            for out in [gaussian_plane(&p, sigma), box_plane(&p, r)] {
                prop_assert!(out.data().iter().all(|v| v.is_finite() && *v >= lo - tol && *v <= hi + tol));
            }
        }
    }
}
