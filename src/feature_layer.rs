//! B's located skin features (moles, freckles, blemishes) as a layer that is taken out
//! before the transfer and put back after it with a strength (DESIGN.md
//! "Pre-processing" 4, `--keep-features K`).
//!
//! # Model
//! Inside the located spots (a soft weight `w` in [0, 1], [`crate::prepare::feature_holes`])
//! a feature is a multiplicative layer over the skin beneath it: per channel, in optical
//! density `od = −ln v`, `Δod = w · max(od − od_fill, 0)`, where `od_fill` is the
//! membrane (harmonic) interpolation of the density from the spot's rim over its
//! inside. The clean skin is `v · exp(Δod)` (the spot filled from its surroundings); the
//! feature's factor is `m = exp(−Δod)` (1 off the spots, < 1 on a dark mole). Only what
//! is darker than the fill is feature: the spots are located as excess melanin, and a
//! pixel brighter than its spot's rim (skin between two moles, a lit fold) is skin,
//! which `K < 1` would otherwise darken (c03: the side of the nose, c06: B's highlight
//! spots 2.44 → 2.19 ΔE).
//!
//! Filling the spot takes out the whole feature. The earlier removal subtracted the
//! components' high-pass (skin.rs step 5) inside the spots; a Gaussian low-pass of
//! σ = 0.08·IOD keeps about a quarter of a mole of radius 0.06·IOD at its centre, and
//! that quarter then stayed in B* at full strength whatever K was (on the synthetic
//! cases' moles: 0.49–0.62 of the skin's brightness left at K = 0 where the planted
//! moles were 0.35–0.41).
//!
//! # Strength
//! `K ≤ 1`: the layer is composited at opacity K in linear light, `v · (1 + K (m − 1))`
//! (a multiply layer mixed at K, the compositing convention: K = 0.5 lies half-way
//! between no mole and the mole). `K > 1` deepens it in density, `v · m^K` (opacity
//! cannot exceed 1; both forms give `m` at K = 1, so the strength is continuous). The
//! synthetic cases' ground truth keeps B's moles at K by the first form.
//!
//! Exposure: a gain k adds `−ln k` to `od` and to its interpolation alike, so `Δod` and
//! the layer are unchanged (to rounding); the fill's floor is relative to the spots'
//! own median.

use crate::image::{Image, Plane};
use crate::specular::membrane_fill_plane;

/// Density floor of the fill, relative to the median of the channel on the spots' box:
/// keeps `ln` finite on zero or slightly negative pixels (legal in scene-linear data).
const FLOOR_OF_MEDIAN: f32 = 1e-4;

/// B's located features as per-pixel densities `Δod` (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureLayer {
    width: usize,
    height: usize,
    /// The spots' bounding box `(x0, y0, w, h)` (grown by 2 px), `None` without spots.
    bounds: Option<(usize, usize, usize, usize)>,
    /// `Δod` per pixel and channel of that box (0 off the spots).
    density: Vec<[f32; 3]>,
    /// The weight the layer was extracted with (the located spots).
    spots: Plane,
}

impl FeatureLayer {
    /// Takes the features inside `spots` out of `img`: returns the clean image and the
    /// layer (module docs, "Model").
    ///
    /// # Panics
    /// When `spots` has another size than `img`.
    pub fn extract(img: &Image, spots: &Plane) -> (Image, FeatureLayer) {
        let (w, h) = img.dimensions();
        assert_eq!((spots.width(), spots.height()), (w, h), "spots must have the image's size");
        let bounds = crate::prepare::support_box(spots, 2);
        let mut density = vec![[0.0f32; 3]; bounds.map_or(0, |(_, _, bw, bh)| bw * bh)];
        let mut clean = img.clone();
        if let Some(b @ (x0, y0, bw, bh)) = bounds {
            let box_spots = crate::prepare::crop_plane(spots, b);
            for c in 0..3 {
                let mut vals: Vec<f32> = (0..bh)
                    .flat_map(|y| (0..bw).map(move |x| (x, y)))
                    .map(|(x, y)| img.pixels()[(y0 + y) * w + x0 + x][c])
                    .filter(|v| *v > 0.0)
                    .collect();
                let floor = if vals.is_empty() {
                    f32::MIN_POSITIVE
                } else {
                    let k = vals.len() / 2;
                    let (_, m, _) = vals.select_nth_unstable_by(k, f32::total_cmp);
                    (*m * FLOOR_OF_MEDIAN).max(f32::MIN_POSITIVE)
                };
                let od =
                    Plane::from_fn(bw, bh, |x, y| -img.pixels()[(y0 + y) * w + x0 + x][c].max(floor).ln());
                // Harmonic interpolation of the density from the spot's rim (module docs).
                let fill = membrane_fill_plane(&od, &box_spots);
                for y in 0..bh {
                    for x in 0..bw {
                        let wgt = box_spots.get(x, y).clamp(0.0, 1.0);
                        if wgt <= 0.0 {
                            continue;
                        }
                        // Δod = w · max(od − od_fill, 0) (module docs).
                        let d = wgt * (od.get(x, y) - fill.get(x, y)).max(0.0);
                        density[y * bw + x][c] = d;
                        // The clean skin: v · exp(Δod).
                        clean.pixels_mut()[(y0 + y) * w + x0 + x][c] *= d.exp();
                    }
                }
            }
        }
        (clean, FeatureLayer { width: w, height: h, bounds, density, spots: spots.clone() })
    }

    /// The located spots this layer was taken from (soft, in [0, 1]).
    pub fn spots(&self) -> &Plane {
        &self.spots
    }

    /// `img` with the layer put back at `strength` K (module docs, "Strength").
    ///
    /// # Panics
    /// When `img` has another size than the layer.
    pub fn apply(&self, img: &Image, strength: f32) -> Image {
        assert_eq!(img.dimensions(), (self.width, self.height), "layer must have the image's size");
        let mut out = img.clone();
        let Some((x0, y0, bw, _)) = self.bounds else { return out };
        for (j, d) in self.density.iter().enumerate() {
            let p = &mut out.pixels_mut()[(y0 + j / bw) * self.width + x0 + j % bw];
            for c in 0..3 {
                if d[c] != 0.0 {
                    p[c] *= strength_factor((-d[c]).exp(), strength);
                }
            }
        }
        out
    }
}

/// The factor of a feature `m` put back at strength `k` (module docs, "Strength"):
/// opacity `1 + k (m − 1)` up to 1, density `m^k` beyond.
pub fn strength_factor(m: f32, k: f32) -> f32 {
    if k <= 1.0 {
        1.0 + k * (m - 1.0)
    } else {
        m.powf(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::ColourSpace;

    /// Skin with a ripple texture and a dark mole of factor `depth` at (20, 20), radius 4.
    fn mole_skin(depth: f32) -> (Image, Plane, Image) {
        let skin = |x: usize, y: usize| {
            let t = 1.0 + 0.05 * ((x as f32 * 0.7).sin() * (y as f32 * 0.5).cos());
            [0.40 * t, 0.25 * t, 0.18 * t]
        };
        let inside = |x: usize, y: usize| {
            let (dx, dy) = (x as f32 - 20.0, y as f32 - 20.0);
            dx * dx + dy * dy <= 16.0
        };
        let clean = Image::from_fn(40, 40, ColourSpace::LinRec709, skin);
        let img = Image::from_fn(40, 40, ColourSpace::LinRec709, |x, y| {
            let s = skin(x, y);
            let m = if inside(x, y) { depth } else { 1.0 };
            [s[0] * m, s[1] * m, s[2] * m * 1.1f32.min(1.0 / m)]
        });
        // Spots: the mole grown by two pixels, with a soft rim.
        let spots = Plane::from_fn(40, 40, |x, y| {
            let r = ((x as f32 - 20.0).powi(2) + (y as f32 - 20.0).powi(2)).sqrt();
            (1.0 - (r - 6.0) / 2.0).clamp(0.0, 1.0)
        });
        (img, spots, clean)
    }

    #[test]
    fn a_filled_spot_takes_the_whole_mole_out() {
        let (img, spots, clean) = mole_skin(0.35);
        let (out, layer) = FeatureLayer::extract(&img, &spots);
        // At the centre the clean skin is within the ripple's amplitude of the truth.
        for c in 0..3 {
            let (got, want) = (out.pixels()[20 * 40 + 20][c], clean.pixels()[20 * 40 + 20][c]);
            assert!((got / want - 1.0).abs() < 0.06, "channel {c}: {got} vs {want}");
        }
        // Off the spots nothing changes, bit for bit.
        assert_eq!(out.pixels()[2 * 40 + 2], img.pixels()[2 * 40 + 2]);
        assert!(layer.bounds.is_some_and(|(x0, y0, _, _)| x0 > 2 && y0 > 2), "(2, 2) is off the layer");
        // Putting the layer back at strength 1 gives the image back.
        let back = layer.apply(&out, 1.0);
        for (a, b) in back.pixels().iter().zip(img.pixels()) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= 1e-6 * b[c].abs().max(1e-3), "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn strength_is_opacity_up_to_one_and_density_beyond() {
        assert_eq!(strength_factor(0.4, 0.0), 1.0);
        assert!((strength_factor(0.4, 0.5) - 0.7).abs() < 1e-6);
        assert!((strength_factor(0.4, 1.0) - 0.4).abs() < 1e-7);
        assert!((strength_factor(0.4, 2.0) - 0.16).abs() < 1e-6);
        // Continuous at 1 from above.
        assert!((strength_factor(0.4, 1.0 + 1e-4) - 0.4).abs() < 1e-4);
    }

    #[test]
    fn the_layer_does_not_change_with_exposure() {
        let (img, spots, _) = mole_skin(0.35);
        let (_, layer) = FeatureLayer::extract(&img, &spots);
        let bright = Image::from_fn(40, 40, ColourSpace::LinRec709, |x, y| img.get(x, y).map(|v| v * 4.0));
        let (_, layer4) = FeatureLayer::extract(&bright, &spots);
        for (a, b) in layer.density.iter().zip(&layer4.density) {
            for c in 0..3 {
                // The fill is iterative: its stopping point rounds differently (~1e-5).
                assert!((a[c] - b[c]).abs() < 1e-4, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn no_spots_leaves_the_image_as_it_is() {
        let (img, _, _) = mole_skin(0.35);
        let (out, layer) = FeatureLayer::extract(&img, &Plane::zeros(40, 40));
        assert_eq!(out, img);
        assert_eq!(layer.apply(&img, 0.3), img);
    }
}
