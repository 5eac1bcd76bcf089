//! Brow/lash matting and hole repair against the Python peers on real skin with known
//! ground truth (issue 3 "Quality"), side by side.
//!
//! ```sh
//! cargo run --release --example prep_report -- /tmp/prep_report [PYTHON]
//! ```
//! PYTHON (default `/root/.venvs/peers/bin/python`) runs `../shared/peers/matting.py`
//! (pymatting closed-form) and `inpaint.py` (OpenCV Telea, scikit-image biharmonic) on
//! the very files this example writes; without it only our numbers are printed.
//!
//! Cases are made from the faces in `../shared/data/faces` (not committed):
//! * matting: a cheek patch of real skin with hair-like strokes composited over it,
//!   `I = αF + (1 − α)B` with the strokes' exact α; trimap: 1 where α ≥ 0.98, unknown
//!   within 4 px of any α > 0.02, 0 elsewhere. Score: SAD = Σ|α − α_true| over the image
//!   (alphamatting.com's, /1000), and seconds.
//! * hole repair: a brow-sized band (0.8 × 0.14 IOD) cut from forehead skin (ground
//!   truth known). Scores: PSNR over the hole (peak 1, as `inpaint.py`), and the hole's
//!   high-frequency energy (mean squared luminance minus its σ = 1.5 px Gaussian) over
//!   that of a 10 px ring of skin around it (1 = the same texture; a smooth fill ≈ 0).
//!   The row "bound at HF 0.75" is no method: it is the best PSNR a fill can expect when
//!   its texture is independent of the hidden skin and has 0.75 of the ring's texture
//!   energy (the low end of issue 3's ±25 %), `−10 log10(HF(truth) + 0.75 HF(ring))` with
//!   HF the mean squared σ = 1.5 px high-pass of each channel. Where Telea's PSNR is above
//!   it, "PSNR ≥ Telea with the texture kept" asks for texture that matches the skin the
//!   hole hides.
//!
//! Values are the PNGs' 0..1 code values ("raw"), identical for every method.
use cosmetic::colour::ColourSpace;
use cosmetic::filter::gaussian_plane;
use cosmetic::image::{Image, Plane};
use cosmetic::inpaint::{inpaint, inpaint_with, InpaintOptions, Structure};
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::landmarks::{read_landmarks, Origin};
use cosmetic::matting::{bayesian_matte, closed_form_matte, ClosedFormOptions, MattingOptions};
use glam::Vec2;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// A tiny deterministic generator (xorshift64*), so the cases are reproducible.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.uniform()
    }
}

fn crop(img: &Image, x0: usize, y0: usize, w: usize, h: usize) -> Image {
    Image::from_fn(w, h, img.space, |x, y| img.get(x0 + x, y0 + y))
}

fn grey(p: &Plane) -> Image {
    Image::from_rgb(p.width(), p.height(), p.data().iter().map(|v| [*v; 3]).collect(), ColourSpace::Raw)
        .expect("size")
}

/// Distance from `p` to the quadratic Bézier (a, c, b), by dense sampling.
fn bezier_distance(p: Vec2, a: Vec2, c: Vec2, b: Vec2) -> f32 {
    (0..=48)
        .map(|i| {
            let t = i as f32 / 48.0;
            let q = a * (1.0 - t) * (1.0 - t) + c * 2.0 * t * (1.0 - t) + b * t * t;
            q.distance(p)
        })
        .fold(f32::INFINITY, f32::min)
}

/// Brow-like strokes over `skin`: (composite, true α, trimap).
fn hair_case(skin: &Image, seed: u64) -> (Image, Plane, Plane) {
    let (w, h) = skin.dimensions();
    let mut rng = Rng(seed | 1);
    let mut alpha = Plane::zeros(w, h);
    let mut fg = Image::new(w, h, skin.space);
    let n = (w * h) / 500;
    for _ in 0..n {
        let a = Vec2::new(rng.range(0.1, 0.9) * w as f32, rng.range(0.25, 0.75) * h as f32);
        let dir = Vec2::from_angle(rng.range(-0.5, 0.5));
        let len = rng.range(14.0, 36.0);
        let b = a + dir * len;
        let c = (a + b) * 0.5 + dir.perp() * rng.range(-4.0, 4.0);
        let half = rng.range(0.6, 1.6);
        let shade = rng.range(0.6, 1.4);
        let colour = [0.10 * shade, 0.065 * shade, 0.045 * shade];
        let lo = a.min(b).min(c) - Vec2::splat(half + 2.0);
        let hi = a.max(b).max(c) + Vec2::splat(half + 2.0);
        for y in (lo.y.max(0.0) as usize)..(hi.y.min(h as f32 - 1.0) as usize + 1) {
            for x in (lo.x.max(0.0) as usize)..(hi.x.min(w as f32 - 1.0) as usize + 1) {
                let d = bezier_distance(Vec2::new(x as f32, y as f32), a, c, b);
                // Coverage of a stroke of half-width `half` by a pixel (1 px ramp).
                let s = (half + 0.5 - d).clamp(0.0, 1.0);
                if s > 0.0 {
                    let old = alpha.get(x, y);
                    // Union of strokes: α = 1 − (1 − α₁)(1 − α₂); F is the coverage-weighted mix.
                    let new = 1.0 - (1.0 - old) * (1.0 - s);
                    let f = fg.get(x, y);
                    let k = s / new.max(1e-6);
                    fg.set(x, y, std::array::from_fn(|i| f[i] * (1.0 - k) + colour[i] * k));
                    alpha.set(x, y, new);
                }
            }
        }
    }
    let comp = Image::from_fn(w, h, skin.space, |x, y| {
        let (al, f, bg) = (alpha.get(x, y), fg.get(x, y), skin.get(x, y));
        std::array::from_fn(|i| al * f[i] + (1.0 - al) * bg[i])
    });
    let near = |x: usize, y: usize| {
        let r = 4usize;
        (y.saturating_sub(r)..(y + r + 1).min(h))
            .any(|yy| (x.saturating_sub(r)..(x + r + 1).min(w)).any(|xx| alpha.get(xx, yy) > 0.02))
    };
    let trimap = Plane::from_fn(w, h, |x, y| {
        if alpha.get(x, y) >= 0.98 {
            1.0
        } else if near(x, y) {
            0.5
        } else {
            0.0
        }
    });
    (comp, alpha, trimap)
}

/// A brow-sized band hole (0.8 × 0.14 IOD, slightly arched) centred in a `w`×`h` patch.
fn band_hole(w: usize, h: usize, iod: f32) -> Plane {
    let (cx, cy) = (w as f32 / 2.0, h as f32 / 2.0);
    let (half_len, half_th) = (0.4 * iod, 0.07 * iod);
    Plane::from_fn(w, h, |x, y| {
        let u = (x as f32 - cx) / half_len;
        let arch = 0.15 * iod * u * u;
        let v = (y as f32 - cy - arch) / half_th;
        if u.abs() <= 1.0 && v.abs() <= 1.0 - 0.5 * u * u {
            1.0
        } else {
            0.0
        }
    })
}

fn psnr_in(a: &Image, truth: &Image, sel: &Plane) -> f64 {
    let (mut se, mut n) = (0.0f64, 0usize);
    for ((p, q), m) in a.pixels().iter().zip(truth.pixels()).zip(sel.data()) {
        if *m > 0.5 {
            se += (0..3).map(|c| ((p[c] - q[c]) as f64).powi(2)).sum::<f64>();
            n += 3;
        }
    }
    10.0 * (1.0 / (se / n.max(1) as f64).max(1e-20)).log10()
}

/// Mean squared high-pass luminance (σ = 1.5 px) over `sel`.
fn hf_energy(img: &Image, sel: &Plane) -> f64 {
    let l = img.luminance();
    let lo = gaussian_plane(&l, 1.5);
    let (mut e, mut n) = (0.0f64, 0usize);
    for ((v, low), m) in l.data().iter().zip(lo.data()).zip(sel.data()) {
        if *m > 0.5 {
            e += ((v - low) as f64).powi(2);
            n += 1;
        }
    }
    e / n.max(1) as f64
}

/// Mean squared high-pass (σ = 1.5 px) of each channel over `sel`, averaged over the
/// channels: the part of an RGB squared error that lies in the texture band.
fn hf_energy_rgb(img: &Image, sel: &Plane) -> f64 {
    let (mut e, mut n) = (0.0f64, 0usize);
    for c in 0..3 {
        let ch = img.channel(c);
        let lo = gaussian_plane(&ch, 1.5);
        for ((v, low), m) in ch.data().iter().zip(lo.data()).zip(sel.data()) {
            if *m > 0.5 {
                e += ((v - low) as f64).powi(2);
                n += 1;
            }
        }
    }
    e / n.max(1) as f64
}

/// The best PSNR over the hole that a fill can expect when its texture is independent of
/// the hidden skin and carries at least `ratio` of the surrounding skin's texture energy
/// (issue 3's ±25 %: 0.75). The high-pass passes at most all of an error's energy, so
/// MSE ≥ E|HP(fill − truth)|² = HF(fill) + HF(truth) − 2⟨HP fill, HP truth⟩, whose cross
/// term has mean 0 for independent texture; HF(fill) is taken with the ring's colour
/// statistics (an exemplar fill copies skin from there).
fn psnr_bound(truth: &Image, hole: &Plane, around: &Plane, ratio: f64) -> f64 {
    let floor = hf_energy_rgb(truth, hole) + ratio * hf_energy_rgb(truth, around);
    10.0 * (1.0 / floor.max(1e-20)).log10()
}

/// A ring of `r` px around the hole (outside it).
fn ring(hole: &Plane, r: usize) -> Plane {
    let (w, h) = (hole.width(), hole.height());
    Plane::from_fn(w, h, |x, y| {
        if hole.get(x, y) > 0.5 {
            return 0.0;
        }
        let hit = (y.saturating_sub(r)..(y + r + 1).min(h))
            .any(|yy| (x.saturating_sub(r)..(x + r + 1).min(w)).any(|xx| hole.get(xx, yy) > 0.5));
        hit as u8 as f32
    })
}

/// Runs a peer script; returns its last stdout line (JSON) or why it could not.
fn peer(python: &str, script: &Path, args: &[&str]) -> Result<serde_json::Value, String> {
    let out = Command::new(python).arg(script).args(args).output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("failed").to_string());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.lines().last().unwrap_or("")).map_err(|e| e.to_string())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.first().map(|s| s.as_str()).unwrap_or("/tmp/prep_report"));
    let python = args.get(1).cloned().unwrap_or_else(|| "/root/.venvs/peers/bin/python".into());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let faces = root.join("shared/data/faces");
    let peers = root.join("shared/peers");
    if !faces.is_dir() {
        println!("skipped: {} is absent", faces.display());
        return Ok(());
    }
    let have_peers = Path::new(&python).exists() && peers.is_dir();
    if !have_peers {
        println!("note: no peers ({python} or {} missing): our numbers only", peers.display());
    }
    std::fs::create_dir_all(&out)?;
    let raw = ReadOptions { space: Some(ColourSpace::Raw), ..ReadOptions::default() };
    let stems = ["obama_official_2012", "obama_congress_2009", "biden_blue_room_2010", "vfa_sample6_b"];
    println!("matting (SAD/1000 over the image; seconds)");
    println!(
        "{:<24} {:>8} {:>9} {:>8} {:>9} {:>8} {:>9} {:>8}",
        "case", "unknown", "bayes SAD", "bayes s", "ours-cf SAD", "ours-cf s", "pym-cf SAD", "pym-cf s"
    );
    let (mut sum_ours, mut sum_cf, mut t_ours, mut t_cf) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut sum_ocf, mut t_ocf) = (0.0f64, 0.0f64);
    let mut hole_rows = Vec::new();
    for (k, stem) in stems.iter().enumerate() {
        let img = read_image(&faces.join(format!("{stem}.png")), &raw)?;
        let lm = read_landmarks(&faces.join(format!("{stem}.pts")), Origin::ZeroBased, None)?;
        let p = lm.points();
        let iod = lm.iod();
        // Cheek: between the nose tip (30) and the jaw (3), a patch of 0.55 IOD.
        let size = ((0.55 * iod) as usize).max(48);
        let c = (p[30] + p[2]) * 0.5;
        let (x0, y0) =
            ((c.x - size as f32 / 2.0).max(0.0) as usize, (c.y - size as f32 / 2.0).max(0.0) as usize);
        let skin = crop(&img, x0, y0, size.min(img.width() - x0), size.min(img.height() - y0));
        let (comp, truth, trimap) = hair_case(&skin, 0x5eed + k as u64);
        let name = format!("hair_{stem}");
        for (f, im) in [("image", comp.clone()), ("trimap", grey(&trimap)), ("gt", grey(&truth))] {
            write_image(&out.join(format!("{name}_{f}.exr")), &im, &WriteOptions::default())?;
        }
        let t = Instant::now();
        let m = bayesian_matte(&comp, &trimap, &MattingOptions::default())?;
        let secs = t.elapsed().as_secs_f64();
        let sad_of =
            |a: &Plane| -> f64 { a.data().iter().zip(truth.data()).map(|(a, b)| (a - b).abs() as f64).sum() };
        let sad = sad_of(&m.alpha);
        let t = Instant::now();
        let mcf = closed_form_matte(&comp, &trimap, &ClosedFormOptions::default())?;
        let ocf_s = t.elapsed().as_secs_f64();
        let ocf_sad = sad_of(&mcf.alpha);
        write_image(&out.join(format!("{name}_ours_cf.exr")), &grey(&mcf.alpha), &WriteOptions::default())?;
        let unknown = trimap.data().iter().filter(|v| **v > 0.01 && **v < 0.99).count();
        let (cf_sad, cf_s) = if have_peers {
            let p = |f: &str| out.join(format!("{name}_{f}.exr")).to_string_lossy().to_string();
            match peer(
                &python,
                &peers.join("matting.py"),
                &["--method", "cf", "--image", &p("image"), "--trimap", &p("trimap"), "--gt", &p("gt")],
            ) {
                Ok(j) => (j["sad"].as_f64().unwrap_or(f64::NAN), j["seconds"].as_f64().unwrap_or(f64::NAN)),
                Err(e) => {
                    eprintln!("{name}: matting peer failed: {e}");
                    (f64::NAN, f64::NAN)
                }
            }
        } else {
            (f64::NAN, f64::NAN)
        };
        println!(
            "{:<24} {:>8} {:>9.3} {:>8.3} {:>9.3} {:>8.3} {:>9.3} {:>8.3}",
            stem,
            unknown,
            sad / 1000.0,
            secs,
            ocf_sad / 1000.0,
            ocf_s,
            cf_sad / 1000.0,
            cf_s
        );
        sum_ocf += ocf_sad;
        t_ocf += ocf_s;
        sum_ours += sad;
        sum_cf += cf_sad;
        t_ours += secs;
        t_cf += cf_s;

        // Hole repair: a brow-sized band on the forehead, 0.45 IOD above the brows.
        let brow_mid = (p[19] + p[24]) * 0.5;
        let up = (p[27] - p[8]).normalize_or_zero();
        let fc = brow_mid + up * (0.45 * iod);
        let (pw, ph) = ((1.3 * iod) as usize, (0.7 * iod) as usize);
        let (hx, hy) =
            ((fc.x - pw as f32 / 2.0).max(0.0) as usize, (fc.y - ph as f32 / 2.0).max(0.0) as usize);
        let (pw, ph) = (pw.min(img.width() - hx), ph.min(img.height() - hy));
        let patch = crop(&img, hx, hy, pw, ph);
        let hole = band_hole(pw, ph, iod);
        let hname = format!("hole_{stem}");
        let mut cut = patch.clone();
        for (px, hv) in cut.pixels_mut().iter_mut().zip(hole.data()) {
            if *hv > 0.5 {
                *px = [0.0; 3];
            }
        }
        for (f, im) in [("image", cut.clone()), ("mask", grey(&hole)), ("orig", patch.clone())] {
            write_image(&out.join(format!("{hname}_{f}.exr")), &im, &WriteOptions::default())?;
        }
        let t = Instant::now();
        let ours = inpaint(&cut, &hole, None, 0x636f_736d);
        let secs = t.elapsed().as_secs_f64();
        let around = ring(&hole, 10);
        let e_ring = hf_energy(&patch, &around);
        let t = Instant::now();
        let patches =
            InpaintOptions { seed: 0x636f_736d, structure: Structure::Exemplar, ..InpaintOptions::default() };
        let ours_patches = inpaint_with(&cut, &hole, None, &patches);
        let secs_patches = t.elapsed().as_secs_f64();
        let mut row = vec![
            ("ours".to_string(), psnr_in(&ours, &patch, &hole), hf_energy(&ours, &hole) / e_ring, secs),
            (
                "ours, patch shading".to_string(),
                psnr_in(&ours_patches, &patch, &hole),
                hf_energy(&ours_patches, &hole) / e_ring,
                secs_patches,
            ),
        ];
        row.push(("truth".into(), f64::INFINITY, hf_energy(&patch, &hole) / e_ring, 0.0));
        // Not a method: the ceiling any fill with independent texture at HF ratio 0.75 has.
        row.push(("bound at HF 0.75".into(), psnr_bound(&patch, &hole, &around, 0.75), 0.75, 0.0));
        if have_peers {
            for method in ["telea", "biharmonic"] {
                let p = |f: &str| out.join(format!("{hname}_{f}.exr")).to_string_lossy().to_string();
                let o = out.join(format!("{hname}_{method}.exr"));
                let res = peer(
                    &python,
                    &peers.join("inpaint.py"),
                    &[
                        "--method",
                        method,
                        "--image",
                        &p("image"),
                        "--mask",
                        &p("mask"),
                        "--out",
                        &o.to_string_lossy(),
                    ],
                );
                match res.and_then(|j| read_image(&o, &raw).map(|i| (j, i)).map_err(|e| e.to_string())) {
                    Ok((j, filled)) => row.push((
                        method.to_string(),
                        psnr_in(&filled, &patch, &hole),
                        hf_energy(&filled, &hole) / e_ring,
                        j["seconds"].as_f64().unwrap_or(f64::NAN),
                    )),
                    Err(e) => eprintln!("{hname}: {method} failed: {e}"),
                }
            }
        }
        hole_rows.push((stem.to_string(), hole.data().iter().filter(|v| **v > 0.5).count(), row));
    }
    println!(
        "{:<24} {:>8} {:>9.3} {:>8.3} {:>9.3} {:>8.3} {:>9.3} {:>8.3}",
        "total",
        "",
        sum_ours / 1000.0,
        t_ours,
        sum_ocf / 1000.0,
        t_ocf,
        sum_cf / 1000.0,
        t_cf
    );
    if have_peers {
        for (label, s, t) in [("bayesian", sum_ours, t_ours), ("our closed-form", sum_ocf, t_ocf)] {
            println!(
                "{label} / pymatting closed-form: SAD {:+.1} %, time × {:.3}",
                100.0 * (s / sum_cf - 1.0),
                t / t_cf
            );
        }
    }
    println!();
    println!("hole repair (PSNR dB over the hole; HF energy hole / surrounding skin; seconds)");
    for (stem, n, row) in hole_rows {
        println!("{stem} ({n} hole px)");
        for (m, psnr, hf, s) in row {
            println!("  {m:<20} PSNR {psnr:>6.2}  HF ratio {hf:>5.2}  {s:>6.3} s");
        }
    }
    Ok(())
}
