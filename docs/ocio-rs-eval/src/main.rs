//! Evaluation of the pure-Rust `ocio` crate (0.3.0, a port of OCIO 2.5) against
//! C++ OCIO 2.1.2 (cosmetic-ocio) and the built-in colour path of cosmetic.
use cosmetic::colour::{ColourSpace, Conversion};
use rayon::prelude::*;
use std::time::Instant;

const CFG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../ocio/configs/cosmetic.ocio");

fn ramps(src: ColourSpace) -> Vec<[f32; 3]> {
    let n = 4096;
    let (lo, hi) = if src == ColourSpace::Srgb { (0.0f32, 1.0f32) } else { (-0.1, 16.0) };
    let mut v = Vec::new();
    for i in 0..n {
        let t = lo + (hi - lo) * i as f32 / (n - 1) as f32;
        let u = lo + (hi - lo) * ((i * 7919) % n) as f32 / (n - 1) as f32;
        let w = lo + (hi - lo) * ((i * 104729) % n) as f32 / (n - 1) as f32;
        v.extend([[t, t, t], [t, 0.0, 0.0], [0.0, t, 0.0], [0.0, 0.0, t], [t, u, w]]);
    }
    v
}

fn max_abs(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    a.iter().zip(b).flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs())).fold(0.0, f32::max)
}

fn rs_apply(cpu: &ocio::CpuProcessor, px: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let mut flat: Vec<f32> = px.iter().flatten().copied().collect();
    cpu.apply_rgb_slice(&mut flat);
    flat.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
}

fn main() {
    // 1. Reading cosmetic.ocio.
    let t = Instant::now();
    let rs = match ocio::Config::create_from_file(CFG) {
        Ok(c) => c,
        Err(e) => { println!("ocio-rs cannot read cosmetic.ocio: {e}"); return; }
    };
    println!("ocio-rs: read cosmetic.ocio in {:.2} ms; validate: {:?}", t.elapsed().as_secs_f64() * 1e3, rs.validate().err().map(|e| e.to_string()));
    println!("ocio-rs: {} colour spaces, scene_linear = {:?}", rs.num_color_spaces(), rs.role_color_space("scene_linear"));
    for alias in ["lin_srgb", "sRGB - Texture", "ACES - ACEScg", "scene_linear", "data", "nope"] {
        println!("  resolve {alias:?} -> {:?}", rs.get_color_space(alias).map(|c| (c.name().to_string(), c.is_data())));
    }
    let cpp = cosmetic_ocio::Config::from_file(CFG).unwrap();

    // 2. All 25 pairs: ocio-rs vs C++ OCIO 2.1 vs built-in.
    let mut worst = [0f32; 3];
    for &src in &ColourSpace::ALL {
        for &dst in &ColourSpace::ALL {
            let input = ramps(src);
            let conv = Conversion::new(src, dst);
            let builtin: Vec<_> = input.iter().map(|p| conv.apply(*p)).collect();
            let p = rs.get_processor(src.name(), dst.name()).unwrap();
            let rs_none = rs_apply(&p.optimized_cpu_processor(ocio::OptimizationFlags::NONE), &input);
            let rs_lossless = rs_apply(&p.optimized_cpu_processor(ocio::OptimizationFlags::LOSSLESS), &input);
            let rs_default = rs_apply(&p.default_cpu_processor(), &input);
            let mut c = input.clone();
            cpp.cpu_processor(src.name(), dst.name(), cosmetic_ocio::Optimization::Lossless).unwrap().apply_rgb(&mut c).unwrap();
            let d = [max_abs(&rs_lossless, &builtin), max_abs(&rs_lossless, &c), max_abs(&rs_default, &c)];
            for i in 0..3 { worst[i] = worst[i].max(d[i]); }
            println!("{:>10} -> {:<10} |rs-builtin| {:.2e}  |rs-cpp| lossless {:.2e} none {:.2e} default {:.2e}",
                src.name(), dst.name(), d[0], d[1], max_abs(&rs_none, &c), d[2]);
        }
    }
    println!("worst over 25 pairs: rs(lossless) vs builtin {:.3e}; rs(lossless) vs C++ 2.1 lossless {:.3e}; rs default vs C++ lossless {:.3e}", worst[0], worst[1], worst[2]);

    // 3. Negatives through the mirror style, per channel.
    let neg = vec![[-0.5f32, 0.25, 0.5], [0.5, 0.25, -0.5], [-0.002, -0.5, 0.002], [-2.0, -0.01, 3.0]];
    for (s, d) in [("lin_rec709", "srgb"), ("srgb", "lin_rec709")] {
        let cpu = rs.get_processor(s, d).unwrap().default_cpu_processor();
        let r = rs_apply(&cpu, &neg);
        let mut c = neg.clone();
        cpp.cpu_processor(s, d, cosmetic_ocio::Optimization::Lossless).unwrap().apply_rgb(&mut c).unwrap();
        let conv = Conversion::new(ColourSpace::from_name(s).unwrap(), ColourSpace::from_name(d).unwrap());
        let b: Vec<_> = neg.iter().map(|p| conv.apply(*p)).collect();
        println!("negatives {s}->{d}: rs {:?}\n  cpp {:?}\n  builtin {:?}", r, c, b);
    }

    // 4. Built-in configs.
    for name in ["ocio://cg-config-latest", "ocio://studio-config-latest", "ocio://default"] {
        match ocio::Config::create_from_file(name) {
            Ok(c) => {
                println!("{name}: {:?}, {} spaces; validate {:?}", c.name(), c.num_color_spaces(), c.validate().err().map(|e| e.to_string()));
                for (s, d) in [("sRGB Encoded Rec.709 (sRGB)", "Linear Rec.709 (sRGB)"), ("Linear Rec.709 (sRGB)", "ACEScg"), ("ACEScg", "ACES2065-1"), ("ACEScg", "sRGB Encoded Rec.709 (sRGB)")] {
                    let (bs, bd) = (map(s), map(d));
                    match c.get_processor(s, d) {
                        Ok(p) => {
                            let cpu = p.optimized_cpu_processor(ocio::OptimizationFlags::NONE);
                            let inp: Vec<[f32; 3]> = if bs == ColourSpace::Srgb { ramps(bs) } else { (0..4096).flat_map(|i| { let t = i as f32 / 4095.0; [[t, t, t], [t, 0.5 * t, 0.25 * t], [0.2, t, 1.0 - t]] }).collect() };
                            let r = rs_apply(&cpu, &inp);
                            let conv = Conversion::new(bs, bd);
                            let b: Vec<_> = inp.iter().map(|p| conv.apply(*p)).collect();
                            // in gamut only for the *->srgb case
                            let keep: Vec<usize> = (0..b.len()).filter(|&i| b[i].iter().all(|v| (0.0..=1.0).contains(v)) || bd != ColourSpace::Srgb).collect();
                            let rr: Vec<_> = keep.iter().map(|&i| r[i]).collect();
                            let bb: Vec<_> = keep.iter().map(|&i| b[i]).collect();
                            println!("  {s} -> {d}: |rs - builtin| {:.3e} over {} px", max_abs(&rr, &bb), keep.len());
                        }
                        Err(e) => println!("  {s} -> {d}: {e}"),
                    }
                }
            }
            Err(e) => println!("{name}: {e}"),
        }
    }

    // 5. Bad configs.
    for (what, text) in [("garbage", "not: [a config"), ("empty", ""), ("role to unknown", "ocio_profile_version: 2\nroles:\n  scene_linear: nope\ncolorspaces:\n  - !<ColorSpace> {name: a}\n")] {
        println!("bad config {what}: {:?}", ocio::Config::create_from_str(text).and_then(|c| c.validate().map(|_| ())).err().map(|e| e.to_string()));
    }
    println!("missing file: {:?}", ocio::Config::create_from_file("/nonexistent/config.ocio").err().map(|e| e.to_string()));
    println!("unknown space: {:?}", rs.get_processor("srgb", "nope").err().map(|e| e.to_string()));

    // 6. Speed: 4096x2160 acescg -> srgb (the worst ops chain: matrix + pow).
    let n = 4096 * 2160;
    let frame: Vec<[f32; 3]> = (0..n).map(|i| { let t = (i % 4096) as f32 / 4096.0; [t, 0.5 * t + 0.1, 1.0 - t] }).collect();
    let rcpu = rs.get_processor("acescg", "srgb").unwrap().optimized_cpu_processor(ocio::OptimizationFlags::LOSSLESS);
    let ccpu = cpp.cpu_processor("acescg", "srgb", cosmetic_ocio::Optimization::Lossless).unwrap();
    for round in 0..2 {
        let mut a: Vec<f32> = frame.iter().flatten().copied().collect();
        let t = Instant::now();
        rcpu.apply_rgb_slice(&mut a);
        let trs = t.elapsed().as_secs_f64();
        let mut b = frame.clone();
        let t = Instant::now();
        ccpu.apply_rgb(&mut b).unwrap();
        let tcpp = t.elapsed().as_secs_f64();
        let mut a2: Vec<f32> = frame.iter().flatten().copied().collect();
        let t = Instant::now();
        a2.par_chunks_mut(3 * 16384).for_each(|c| rcpu.apply_rgb_slice(c));
        let trs_par = t.elapsed().as_secs_f64();
        let mut b2 = frame.clone();
        let t = Instant::now();
        b2.par_chunks_mut(16384).for_each(|c| ccpu.apply_rgb(c).unwrap());
        let tcpp_par = t.elapsed().as_secs_f64();
        let ar: Vec<[f32;3]> = a.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        println!("round {round}: 4096x2160 acescg->srgb 1 thread: ocio-rs {:.0} ms, C++ {:.0} ms; rayon: ocio-rs {:.0} ms, C++ {:.0} ms; max |rs-cpp| {:.2e}",
            trs * 1e3, tcpp * 1e3, trs_par * 1e3, tcpp_par * 1e3, max_abs(&ar, &b));
    }
}

fn map(n: &str) -> ColourSpace {
    match n {
        "sRGB Encoded Rec.709 (sRGB)" => ColourSpace::Srgb,
        "Linear Rec.709 (sRGB)" => ColourSpace::LinRec709,
        "ACEScg" => ColourSpace::AcesCg,
        "ACES2065-1" => ColourSpace::Aces2065_1,
        _ => ColourSpace::Raw,
    }
}
