//! Cosmetic mapping and appearance (paper §3.2–3.3, §5; DESIGN.md "Mapping and
//! appearance"): the cosmetic map C, amount γ (Eq. 1), cover ζ (our corrected Eq. 3),
//! and the texture target g of the appearance correction (Eq. 2).

use crate::error::{Error, Result};
use crate::filter::{gaussian_plane, gaussian_reach, masked_gaussian_plane_over};
use crate::image::{Image, Plane};
use crate::prepare::{crop_plane, support_box};
use rayon::prelude::*;

/// Amount, texture and cover of one region, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionParams {
    /// γ ∈ [0, 1]: how much make-up (paper Eq. 1).
    pub amount: f32,
    /// β ≥ 0: 1 keeps B's texture, 0 takes A*'s, > 1 extrapolates (paper Eq. 2, Table 1).
    pub texture: f32,
    /// ζ ∈ [0, 1]: 0 is pure ratio transfer, 1 paints A*'s colour (paper §5, corrected).
    pub cover: f32,
}

impl Default for RegionParams {
    fn default() -> Self {
        RegionParams { amount: 1.0, texture: 1.0, cover: 0.0 }
    }
}

/// Largest texture β accepted (the paper's Table 1 goes to 1.36).
pub const MAX_TEXTURE: f32 = 4.0;

impl RegionParams {
    /// Checks ranges; `region` names the region in the message.
    pub fn validate(&self, region: &str) -> Result<()> {
        let check = |name: &str, v: f32, lo: f32, hi: f32| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Error::parameter(format!("{region} {name} is {v}; it must be a number in [{lo}, {hi}]")))
            }
        };
        check("amount (γ)", self.amount, 0.0, 1.0)?;
        check("texture (β)", self.texture, 0.0, MAX_TEXTURE)?;
        check("cover (ζ)", self.cover, 0.0, 1.0)
    }
}

/// How the cosmetic map is formed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapParams {
    /// ε as a fraction of the face's median luminance in A (DESIGN.md "Cosmetic map").
    pub epsilon: f32,
    /// C is clamped to `[1/range, range]` per channel.
    pub range: f32,
    /// σ, in inter-ocular distances, of the low-pass taken of C on the skin
    /// ([`smooth_on_skin`]); 0 keeps C as it is.
    pub skin_smoothing: f32,
}

impl Default for MapParams {
    fn default() -> Self {
        MapParams { epsilon: 0.03, range: 16.0, skin_smoothing: SKIN_SMOOTHING_IOD }
    }
}

impl MapParams {
    pub fn validate(&self) -> Result<()> {
        if !(self.epsilon.is_finite() && self.epsilon > 0.0 && self.epsilon <= 10.0) {
            return Err(Error::parameter(format!("map epsilon {} must be in (0, 10]", self.epsilon)));
        }
        if !(self.range.is_finite() && self.range > 1.0) {
            return Err(Error::parameter(format!("map range {} must be a number > 1", self.range)));
        }
        if !(self.skin_smoothing.is_finite() && (0.0..=0.5).contains(&self.skin_smoothing)) {
            return Err(Error::parameter(format!(
                "map skin smoothing {} must be in [0, 0.5] inter-ocular distances",
                self.skin_smoothing
            )));
        }
        Ok(())
    }
}

/// Weighted median of the luminance of `img` where `mask` > 0.5.
pub fn median_luminance(img: &Image, mask: &Plane) -> Option<f32> {
    let mut v: Vec<f32> = img
        .pixels()
        .iter()
        .zip(mask.data())
        .filter(|(_, m)| **m > 0.5)
        .map(|(p, _)| crate::colour::luminance(*p))
        .filter(|l| l.is_finite())
        .collect();
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    Some(*m)
}

/// Default σ of [`smooth_on_skin`], in inter-ocular distances (measured on the
/// synthetic cases, README "Pre-processing": 0.01 / 0.02 / 0.04 gave face ΔE00 summed over
/// c01–c07 of 6.69 / 6.61 / 6.67 against 6.93 unsmoothed).
pub const SKIN_SMOOTHING_IOD: f32 = 0.02;

/// C low-passed on the skin: `w · G_σ(w C) / G_σ(w) + (1 − w) · C` per channel, `w` the
/// skin's region weight (DESIGN.md "Pre-processing" 4, "inherent skin features").
/// On skin the make-up (foundation, blush, contour) changes over tenths of an
/// inter-ocular distance, while what C holds at the scale of pores, fine lines and the
/// edges of the nose's shadows is A's own skin: A* covers A's texture (foundation hides
/// a line, so `a*/a` is bright along it), and the warp puts that inverse of A's texture
/// where B has other lines. The ratio would print it onto B. The normalised convolution
/// over the skin keeps the eyes' and lips' maps (sharp liner and lip edges) out of the
/// skin's, and leaves them as they are. B's own texture is untouched (it is in `b`, not
/// in C); A*'s texture still comes in through Eq. 2 for β < 1, as asked.
pub fn smooth_on_skin(map: &Image, skin: &Plane, sigma_px: f32) -> Image {
    assert_eq!((skin.width(), skin.height()), map.dimensions(), "skin weight must have the map's size");
    if sigma_px <= 0.0 {
        return map.clone();
    }
    // Only skin pixels change and only skin pixels feed them, so the filter runs on the
    // skin's box grown by twice its reach: the whole frame's values (the argument of
    // filter::gaussian_plane_of_support), on the face alone when the frame is larger.
    let Some(b) = support_box(skin, 2 * gaussian_reach(sigma_px) + 1) else {
        return map.clone();
    };
    let skin_b = crop_plane(skin, b);
    let den = gaussian_plane(&skin_b, sigma_px);
    let mut out = map.clone();
    let (x0, y0, bw, _) = b;
    for c in 0..3 {
        let ch = crop_plane(&map.channel(c), b);
        let smooth = masked_gaussian_plane_over(&ch, &skin_b, &den, sigma_px);
        let rows = out.pixels_mut().par_chunks_mut(map.width()).skip(y0);
        rows.zip(smooth.data().par_chunks(bw).zip(skin_b.data().par_chunks(bw))).for_each(
            |(row, (s_row, w_row))| {
                for ((px, sm), w) in row[x0..x0 + bw].iter_mut().zip(s_row).zip(w_row) {
                    if *w > 0.0 {
                        // w · G(wC)/G(w) + (1 − w) · C (doc above).
                        px[c] = w * sm + (1.0 - w) * px[c];
                    }
                }
            },
        );
    }
    out
}

/// The cosmetic map `C = (a* + ε) / (a + ε)` per channel, clamped to
/// `[1/range, range]` (DESIGN.md "Mapping and appearance"); 1 where `face` is 0.
pub fn cosmetic_map(a: &Image, a_star: &Image, face: &Plane, params: &MapParams) -> Image {
    let median = median_luminance(a, face).unwrap_or(0.0).max(1e-12);
    let eps = params.epsilon * median;
    let (lo, hi) = (1.0 / params.range, params.range);
    let mut c = Image::new(a.width(), a.height(), a.space);
    c.pixels_mut().par_iter_mut().enumerate().for_each(|(i, out)| {
        if face.data()[i] > 0.0 {
            let (p, q) = (a.pixels()[i], a_star.pixels()[i]);
            // DESIGN.md "Cosmetic map": C = (a* + ε) / (a + ε), clamped.
            *out = std::array::from_fn(|k| ((q[k] + eps) / (p[k] + eps).max(1e-30)).clamp(lo, hi));
        } else {
            *out = [1.0; 3];
        }
    });
    c
}

/// The scalar illumination ratio S = low-pass lum(b) / low-pass lum(a) over the face
/// (DESIGN.md "Cover"): lights A*'s paint as B is lit; exposure invariant.
pub fn illumination_ratio(b: &Image, a: &Image, face: &Plane, sigma: f32) -> Plane {
    // Two normalised blurs over one weight (Knutsson & Westin 1993, as
    // `masked_gaussian_plane`): blur(w·lum)/blur(w), blur(w) made once.
    let weighted = |img: &Image| {
        let lum = img.luminance();
        let data = lum.data().par_iter().zip(face.data().par_iter()).map(|(l, w)| l * w).collect();
        gaussian_plane(&Plane::from_vec(img.width(), img.height(), data).expect("size"), sigma)
    };
    let ((nb, na), den) =
        rayon::join(|| rayon::join(|| weighted(b), || weighted(a)), || gaussian_plane(face, sigma));
    let low = |n: f32, d: f32| if d > 1e-6 { n / d } else { 0.0 };
    let data = nb
        .data()
        .par_iter()
        .zip(na.data().par_iter())
        .zip(den.data().par_iter())
        .map(|((nb, na), d)| {
            let (x, y) = (low(*nb, *d), low(*na, *d));
            if y > 0.0 && x > 0.0 {
                x / y
            } else {
                1.0
            }
        })
        .collect();
    Plane::from_vec(b.width(), b.height(), data).expect("size")
}

/// Per-pixel parameter fields (γ, β, ζ), blended from the region weights.
#[derive(Clone, Debug)]
pub struct Fields {
    pub amount: Plane,
    pub texture: Plane,
    pub cover: Plane,
}

impl Fields {
    /// Blends region parameters with region weights `[skin, eyes, lips]` (which sum to
    /// the face mask); γ is weighted by the face mask, β and ζ are normalised means.
    pub fn blend(weights: &[Plane; 3], params: &[RegionParams; 3]) -> Fields {
        let (w, h) = (weights[0].width(), weights[0].height());
        let n = w * h;
        let (mut g, mut t, mut c) = (vec![0.0; n], vec![1.0; n], vec![0.0; n]);
        g.par_iter_mut().zip(t.par_iter_mut()).zip(c.par_iter_mut()).enumerate().for_each(
            |(i, ((g, t), c))| {
                let ws = [weights[0].data()[i], weights[1].data()[i], weights[2].data()[i]];
                let sum: f32 = ws.iter().sum();
                if sum <= 0.0 {
                    return;
                }
                *g = (0..3).map(|r| ws[r] * params[r].amount).sum::<f32>();
                *t = (0..3).map(|r| ws[r] * params[r].texture).sum::<f32>() / sum;
                *c = (0..3).map(|r| ws[r] * params[r].cover).sum::<f32>() / sum;
            },
        );
        let p = |d| Plane::from_vec(w, h, d).expect("size");
        Fields { amount: p(g), texture: p(t), cover: p(c) }
    }
}

/// The colour transfer before appearance correction, and the texture target.
pub struct Transferred {
    /// b*₁: Eq. 1 with the corrected Eq. 3 folded in.
    pub colour: Image,
    /// g: the image whose Laplacian the appearance correction matches (Eq. 2); made
    /// only when asked for (a solve needs it).
    pub texture: Option<Image>,
}

/// Applies amount, cover and forms the texture target, per pixel:
/// `b*₁ = b + γ[(1 − ζ) b (C − 1) + ζ (a*·S − b)]` (Eq. 1 at ζ = 0; corrected Eq. 3 at
/// γ = 1) and `g = b*₁ + γ (1 − β)(a*·S − b)` (Eq. 2, see DESIGN departures in the
/// README: the texture of B is traded for A*'s by (1 − β) on top of the transferred
/// colour, so β = 1 is exactly Eq. 1 and the make-up's own edges survive; a*·S so that g
/// scales with B's exposure; γ = 0 leaves B's texture). g is made when `with_texture`.
pub fn apply(
    b: &Image,
    c: &Image,
    a_star: &Image,
    s: &Plane,
    fields: &Fields,
    with_texture: bool,
) -> Transferred {
    // b*₁ and g at pixel i, or None where γ = 0 (B's own value stays).
    let pixel = |i: usize| -> Option<([f32; 3], [f32; 3])> {
        let gamma = fields.amount.data()[i];
        if gamma <= 0.0 {
            return None;
        }
        let zeta = fields.cover.data()[i];
        let swap = gamma * (1.0 - fields.texture.data()[i]);
        let (bp, cp, ap, sp) = (b.pixels()[i], c.pixels()[i], a_star.pixels()[i], s.data()[i]);
        let (mut out, mut tex) = ([0.0f32; 3], [0.0f32; 3]);
        for k in 0..3 {
            let paint = ap[k] * sp;
            // Paper Eq. 1 (ζ = 0) and DESIGN.md corrected Eq. 3 (γ = 1).
            out[k] = bp[k] + gamma * ((1.0 - zeta) * bp[k] * (cp[k] - 1.0) + zeta * (paint - bp[k]));
            // Paper Eq. 2 target Δ(β b + (1 − β) a*), taken relative to b*₁.
            tex[k] = out[k] + swap * (paint - bp[k]);
        }
        Some((out, tex))
    };
    let mut colour = b.clone();
    let mut texture = with_texture.then(|| b.clone());
    match texture.as_mut() {
        Some(texture) => {
            colour.pixels_mut().par_iter_mut().zip(texture.pixels_mut().par_iter_mut()).enumerate().for_each(
                |(i, (out, tex))| {
                    if let Some((o, t)) = pixel(i) {
                        (*out, *tex) = (o, t);
                    }
                },
            )
        }
        None => colour.pixels_mut().par_iter_mut().enumerate().for_each(|(i, out)| {
            if let Some((o, _)) = pixel(i) {
                *out = o;
            }
        }),
    }
    Transferred { colour, texture }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;

    /// The skin's box gives the whole frame's values (`w · G(wC)/G(w) + (1 − w) · C`
    /// computed here on the full frame) and leaves every pixel off the skin as it was.
    #[test]
    fn smoothing_on_the_skin_box_matches_the_whole_frame() {
        let (w, h) = (90, 70);
        let map = Image::from_fn(w, h, ColourSpace::LinRec709, |x, y| {
            let t = ((x * 7 + y * 13) % 11) as f32 / 11.0;
            [1.0 + 0.3 * t, 0.8 + 0.01 * x as f32, 1.2 - 0.005 * y as f32]
        });
        // Soft skin weight in one corner: its box grown by the reach stays inside the frame.
        let skin = Plane::from_fn(w, h, |x, y| {
            let d = ((x as f32 - 60.0).powi(2) + (y as f32 - 45.0).powi(2)).sqrt();
            (1.0 - (d - 8.0) / 4.0).clamp(0.0, 1.0)
        });
        let sigma = 2.0;
        let out = smooth_on_skin(&map, &skin, sigma);
        let den = gaussian_plane(&skin, sigma);
        for c in 0..3 {
            let ch = map.channel(c);
            let sm = masked_gaussian_plane_over(&ch, &skin, &den, sigma);
            for i in 0..w * h {
                let wt = skin.data()[i];
                let expect =
                    if wt > 0.0 { wt * sm.data()[i] + (1.0 - wt) * ch.data()[i] } else { ch.data()[i] };
                let got = out.pixels()[i][c];
                if wt > 0.0 {
                    assert!((got - expect).abs() < 1e-5, "pixel {i} channel {c}: {got} vs {expect}");
                } else {
                    assert_eq!(got.to_bits(), expect.to_bits(), "off the skin pixel {i} changed");
                }
            }
        }
        // A skin weight that is zero everywhere leaves the map as it is.
        assert_eq!(smooth_on_skin(&map, &Plane::zeros(w, h), sigma).pixels(), map.pixels());
    }
}
