//! Speed report (ignored by default; run it on a release-like build, the test profile is
//! opt-level 3):
//!
//! ```sh
//! cargo test -p cosmetic-ofx --test speed -- --ignored --nocapture
//! ```
//!
//! A 1920×1080 Source with a 1024² Before/After, rendered through the fake host, against
//! the same work done by `cosmetic transfer` (in-process `cosmetic::cli::run` on EXR
//! files, and the core `pipeline::transfer` call alone); then re-renders after slider
//! changes, which reuse the instance's staged transfer (`src/cache.rs`). Prints the
//! times and ratios; asserts only that the outputs agree, never a time.

mod harness;

use cosmetic::colour::{converted, ColourSpace};
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::landmarks::{read_landmarks, Landmarks, Origin};
use cosmetic::warp::resize;
use cosmetic::Image;
use cosmetic_ofx::ffi::*;
use cosmetic_ofx::params::Values;
use glam::Vec2;
use harness::scene::{image_of, write_pts, FaceScene};
use harness::*;
use std::path::Path;
use std::time::{Duration, Instant};

fn face(stem: &str, w: usize, h: usize) -> (Image, Landmarks) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data");
    let img = read_image(&dir.join(format!("{stem}.png")), &ReadOptions::default()).unwrap();
    let img = converted(&img, ColourSpace::LinRec709);
    let lm = read_landmarks(&dir.join(format!("{stem}.pts")), Origin::ZeroBased, None).unwrap();
    let (sx, sy) = (w as f32 / img.width() as f32, h as f32 / img.height() as f32);
    let lm = lm.map(|p| Vec2::new((p.x + 0.5) * sx - 0.5, (p.y + 0.5) * sy - 0.5));
    (resize(&img, w, h), lm)
}

/// B: a 1080² face centred in a 1920×1080 plate (edge columns repeated).
fn plate() -> (Image, Landmarks) {
    let (f, lm) = face("biden_blue_room_2010", 1080, 1080);
    let off = (1920 - 1080) / 2;
    let img = Image::from_fn(1920, 1080, f.space, |x, y| f.get(x.saturating_sub(off).min(1079), y));
    (img, lm.map(|p| Vec2::new(p.x + off as f32, p.y)))
}

/// User + system CPU time of this process (all threads), from /proc/self/stat (ticks of
/// 1/100 s): load-independent, unlike wall time on a shared machine.
fn cpu() -> Duration {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks: u64 = fields.get(11..13).map_or(0, |f| f.iter().filter_map(|v| v.parse::<u64>().ok()).sum());
    Duration::from_millis(ticks * 10)
}

/// Wall and CPU time of `f`: the least wall time of `n` runs and the mean CPU time.
#[derive(Clone, Copy)]
struct Timing {
    wall: Duration,
    cpu: Duration,
}

fn best(n: usize, mut f: impl FnMut()) -> Timing {
    let c0 = cpu();
    let wall = (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .min()
        .unwrap();
    Timing { wall, cpu: (cpu() - c0) / n as u32 }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn show(what: &str, t: Timing) {
    eprintln!("  {what:<56} wall {:8.1} ms   CPU {:8.1} ms", ms(t.wall), ms(t.cpu));
}

#[test]
#[ignore = "speed report: run with --ignored --nocapture"]
fn report_1080p_render_against_the_cli_and_slider_rerenders() {
    let (b, lb) = plate();
    let (a, la) = face("obama_official_2012", 1024, 1024);
    let a_star = cosmetic::synth::paint(&a, &la, &cosmetic::synth::Look::EVENING).unwrap();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    eprintln!("load average before: {}", load.trim());

    // The CLI on EXR files, with the plugin's defaults as flags.
    let dir = temp_dir("speed");
    let f = |n: &str| dir.0.join(n).to_str().unwrap().to_string();
    for (n, img) in [("a.exr", &a), ("astar.exr", &a_star), ("b.exr", &b)] {
        write_image(Path::new(&f(n)), img, &WriteOptions::default()).unwrap();
    }
    write_pts(Path::new(&f("a.pts")), &la);
    write_pts(Path::new(&f("b.pts")), &lb);
    let cli_args: Vec<String> = [
        "cosmetic",
        "transfer",
        "--before",
        &f("a.exr"),
        "--after",
        &f("astar.exr"),
        "--target",
        &f("b.exr"),
        "--before-landmarks",
        &f("a.pts"),
        "--target-landmarks",
        &f("b.pts"),
        "-o",
        &f("out.exr"),
        "--lips-cover",
        "0.3",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let cli = best(2, || assert_eq!(cosmetic::cli::run(cli_args.clone()), 0));
    // The core call alone (no file I/O): what the CLI spends in the transfer.
    let params = cosmetic_ofx::process::core_params(&Values::defaults());
    let fa = cosmetic::pipeline::Face { image: a.clone(), landmarks: la.clone() };
    let fas = cosmetic::pipeline::Face { image: a_star.clone(), landmarks: la.clone() };
    let fb = cosmetic::pipeline::Face { image: b.clone(), landmarks: lb.clone() };
    let core = best(2, || drop(cosmetic::pipeline::transfer(&fa, &fas, &fb, &params).unwrap()));
    // The core's finishing steps alone (what a cached re-render runs in the core).
    let staged = cosmetic::pipeline::Staged::warped(&fa, &fas, &fb, &params).unwrap();
    let mut p2 = params.clone();
    let finish_only = best(3, || {
        p2.skin.amount -= 0.1;
        drop(staged.finish(&p2).unwrap());
    });
    let staged_bytes = staged.approx_bytes();
    drop(staged);

    // The plugin: a fresh instance per cold render (nothing cached).
    let mut cold = Timing { wall: Duration::MAX, cpu: Duration::ZERO };
    let mut last = None;
    for _ in 0..2 {
        let scene =
            FaceScene::new(kOfxImageEffectContextGeneral, (&b, &lb), Some((&a, &a_star, &la)), (0, 0));
        let t = best(1, || scene.render_ok());
        cold = Timing { wall: cold.wall.min(t.wall), cpu: cold.cpu + t.cpu / 2 };
        if let Some(old) = last.replace(scene) {
            old.destroy();
        }
    }
    let scene = last.unwrap();
    let want = read_image(Path::new(&f("out.exr")), &ReadOptions::default()).unwrap();
    let got = image_of(&scene.output, ColourSpace::LinRec709);
    let d = got
        .pixels()
        .iter()
        .zip(want.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()))
        .fold(0.0f32, f32::max);
    assert!(d <= 1e-5, "plugin vs CLI max abs {d}");

    // Slider changes on the same instance: only the finishing steps run.
    let mut amount = 0.9;
    let amount_rerender = best(3, || {
        amount -= 0.1;
        scene.inst.set_param("skinAmount", Value::Double(amount));
        scene.render_ok();
    });
    let mut cover = 0.0;
    let cover_rerender = best(3, || {
        cover += 0.2;
        scene.inst.set_param("lipsCover", Value::Double(cover));
        scene.render_ok();
    });
    // A texture drag. After each render the plugin solves, in the background at low
    // priority, each region's texture direction at the current amounts
    // (`plugin/src/background.rs`); a user moving from the cover slider to the texture
    // slider takes a moment (COSMETIC_SPEED_PAUSE_S, default 3 s), after which the first
    // step is a reuse by linearity (`cosmetic::poisson::SolveMemo`). With
    // COSMETIC_OFX_LEARN_TEXTURE=0, or before the job has finished, the first step
    // solves the drag's direction and later steps reuse it.
    let pause: u64 = std::env::var("COSMETIC_SPEED_PAUSE_S").ok().and_then(|v| v.parse().ok()).unwrap_or(3);
    std::thread::sleep(std::time::Duration::from_secs(pause));
    let mut texture = 1.0;
    let mut texture_step = || {
        texture -= 0.1;
        scene.inst.set_param("skinTexture", Value::Double(texture));
        scene.render_ok();
    };
    let texture_first = best(1, &mut texture_step);
    let texture_second = best(1, &mut texture_step);
    let texture_rerender = best(3, &mut texture_step);
    // Then the lips' slider, after the same pause: its direction, learnt at these
    // amounts, combines with the skin's (both regions' β now differ from 1).
    std::thread::sleep(std::time::Duration::from_secs(pause));
    let mut lips = 1.0;
    let lips_first = best(1, || {
        lips -= 0.1;
        scene.inst.set_param("lipsTexture", Value::Double(lips));
        scene.render_ok();
    });
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    eprintln!("1920×1080 Source, 1024² Before/After (wall: best of 2–3 runs; CPU: mean, all threads):");
    show("cosmetic transfer (CLI in-process, EXR read+write)", cli);
    show("pipeline::transfer (the CLI's transfer, no file I/O)", core);
    show("plugin cold render through the host", cold);
    eprintln!(
        "    ratio plugin / CLI: wall {:.3}, CPU {:.3}; plugin / pipeline::transfer: wall {:.3}, CPU {:.3}",
        ms(cold.wall) / ms(cli.wall),
        ms(cold.cpu) / ms(cli.cpu),
        ms(cold.wall) / ms(core.wall),
        ms(cold.cpu) / ms(core.cpu)
    );
    show("Staged::finish alone (core part of a re-render)", finish_only);
    show("re-render after a skinAmount change (cached)", amount_rerender);
    show("re-render after a lipsCover change (cached)", cover_rerender);
    show("re-render, first skinTexture step (after a pause: learnt in the background)", texture_first);
    show("re-render, second skinTexture step (by linearity, no solve)", texture_second);
    show("re-render, further skinTexture steps (by linearity, no solve)", texture_rerender);
    show("re-render, first lipsTexture step (after a pause: learnt in the background)", lips_first);
    eprintln!("  staged transfer held in the cache: {:.0} MB", staged_bytes as f64 / (1 << 20) as f64);
    eprintln!("  plugin vs CLI max abs: {d:.2e}");
    eprintln!("load average after: {}", load.trim());
    scene.destroy();
}
