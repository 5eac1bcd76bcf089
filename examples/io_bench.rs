//! EXR read/write speed: our OpenImageIO path vs our `exr`-crate path (issue 4 "Speed";
//! the process-level side by side with `oiiotool` is `benches/io_side_by_side.sh`).
//!
//! ```text
//! cargo build --release --features studio --example io_bench
//! io_bench make DIR                 # DIR/{half,float}_{none,zip,piz}.exr, 4096x2160 RGBA
//! io_bench split DIR [ROUNDS]       # in-process read and write times, both backends
//! io_bench roundtrip oiio|native IN OUT   # one read + one write (same type and compression)
//! io_bench ocio [ROUNDS]            # OCIO conversion of a 4096x2160 frame, rayon vs 1 thread
//! ```
//!
//! `split` runs the two backends back to back on each file (so both see the same machine
//! load), keeps the best of ROUNDS (default 3) wall times, and prints one line per file
//! and operation with the ratio native / oiio (> 1: OIIO faster). The table in
//! README.md "Studio I/O speed" and the `--io auto` choice (`io::Backend::Auto`) come
//! from it.
use cosmetic::colour::ColourSpace;
use cosmetic::io::{read_image, write_image, Backend, ExrCompression, ReadOptions, WriteOptions};
use cosmetic::Image;
use std::path::{Path, PathBuf};
use std::time::Instant;

const W: usize = 4096;
const H: usize = 2160;
const FILES: [(bool, ExrCompression); 6] = [
    (true, ExrCompression::None),
    (true, ExrCompression::Zip),
    (true, ExrCompression::Piz),
    (false, ExrCompression::None),
    (false, ExrCompression::Zip),
    (false, ExrCompression::Piz),
];

fn name(half: bool, c: ExrCompression) -> String {
    format!("{}_{}.exr", if half { "half" } else { "float" }, c.name())
}

/// A plate-like frame: smooth gradients and blobs (compressible) plus 1 % grain (so that
/// lossless codecs do real work), HDR values up to ~4, and a soft alpha.
fn plate() -> Image {
    let hash = |x: usize, y: usize, c: usize| {
        let mut h =
            (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        h ^= (c as u64 + 1).wrapping_mul(0x1656_67B1_9E37_79F9);
        h ^= h >> 29;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        ((h >> 40) as f32 / (1u64 << 24) as f32) - 0.5
    };
    let mut img = Image::from_fn(W, H, ColourSpace::LinRec709, |x, y| {
        let (u, v) = (x as f32 / W as f32, y as f32 / H as f32);
        let blob = (-((u - 0.6).powi(2) + (v - 0.4).powi(2)) * 20.0).exp() * 3.0;
        let base = [0.18 + 0.5 * u + blob, 0.12 + 0.3 * v + 0.8 * blob, 0.08 + 0.2 * u * v + 0.5 * blob];
        std::array::from_fn(|c| base[c] * (1.0 + 0.02 * hash(x, y, c)))
    });
    let alpha = (0..W * H).map(|i| ((i % W) as f32 / W as f32 * 1.5).min(1.0)).collect();
    img.set_alpha(Some(alpha)).expect("alpha of the right size");
    img
}

fn backend(s: &str) -> Backend {
    match s {
        "oiio" => Backend::Oiio,
        "native" => Backend::Native,
        _ => panic!("backend is oiio or native, not {s}"),
    }
}

fn options(path: &Path) -> (bool, ExrCompression) {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let (t, c) = stem.split_once('_').unwrap_or(("float", "zip"));
    (t == "half", ExrCompression::from_name(c).expect("file named TYPE_COMPRESSION.exr"))
}

fn best(rounds: usize, mut f: impl FnMut()) -> f64 {
    (0..rounds)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// CPU seconds (user + system, all threads) of this process so far, from /proc/self/stat
/// (clock ticks of 10 ms): a load-independent measure beside the wall times.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name: utime and stime are the 12th and 13th.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest.split_whitespace().filter_map(|v| v.parse().ok()).collect();
    (f.get(11).copied().unwrap_or(0.0) + f.get(12).copied().unwrap_or(0.0)) / 100.0
}

/// Best wall time and mean CPU time per round.
fn best_cpu(rounds: usize, mut f: impl FnMut()) -> (f64, f64) {
    let c = cpu_seconds();
    let w = best(rounds, &mut f);
    (w, (cpu_seconds() - c) / rounds as f64)
}

fn load1() -> String {
    std::fs::read_to_string("/proc/loadavg").unwrap_or_default().split(' ').next().unwrap_or("?").to_string()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("make") => {
            let dir = PathBuf::from(&args[1]);
            std::fs::create_dir_all(&dir).expect("create DIR");
            let img = plate();
            for (half, compression) in FILES {
                let p = dir.join(name(half, compression));
                let o = WriteOptions { half, compression, backend: Backend::Native, ..Default::default() };
                write_image(&p, &img, &o).expect("write");
                println!("{} {} bytes", p.display(), std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0));
            }
        }
        Some("roundtrip") => {
            let (b, input, output) = (backend(&args[1]), Path::new(&args[2]), Path::new(&args[3]));
            let (half, compression) = options(input);
            let img = read_image(input, &ReadOptions { backend: b, ..Default::default() }).expect("read");
            write_image(output, &img, &WriteOptions { half, compression, backend: b, ..Default::default() })
                .expect("write");
        }
        Some("split") => {
            let dir = PathBuf::from(&args[1]);
            let rounds = args.get(2).and_then(|r| r.parse().ok()).unwrap_or(3);
            let out = std::env::temp_dir().join(format!("io_bench-{}", std::process::id()));
            std::fs::create_dir_all(&out).expect("scratch dir");
            // Load OIIO once before timing (its start-up is measured by the script).
            let first = dir.join(name(true, ExrCompression::None));
            read_image(&first, &ReadOptions { backend: Backend::Oiio, ..Default::default() }).expect("read");
            println!("| file | op | native s (CPU s) | oiio s (CPU s) | native / oiio wall (CPU) | load1 |");
            println!("|---|---|---|---|---|---|");
            for (half, compression) in FILES {
                let p = dir.join(name(half, compression));
                let mut t = [[0.0; 2]; 2];
                let mut cpu = [[0.0; 2]; 2];
                for (i, b) in [Backend::Native, Backend::Oiio].into_iter().enumerate() {
                    let ro = ReadOptions { backend: b, ..Default::default() };
                    let mut img = None;
                    let (w, c) = best_cpu(rounds, || img = Some(read_image(&p, &ro).expect("read")));
                    t[0][i] = w;
                    cpu[0][i] = c;
                    let img = img.expect("read once");
                    let wo = WriteOptions { half, compression, backend: b, ..Default::default() };
                    let q = out.join(name(half, compression));
                    let (w, c) = best_cpu(rounds, || write_image(&q, &img, &wo).expect("write"));
                    t[1][i] = w;
                    cpu[1][i] = c;
                    let _ = std::fs::remove_file(&q);
                }
                for ((op, [n, o]), [nc, oc]) in ["read", "write"].iter().zip(t).zip(cpu) {
                    println!(
                        "| {} | {op} | {n:.3} ({nc:.2}) | {o:.3} ({oc:.2}) | {:.2} ({:.2}) | {} |",
                        name(half, compression),
                        n / o,
                        nc / oc.max(0.01),
                        load1()
                    );
                }
            }
            let _ = std::fs::remove_dir_all(&out);
        }
        Some("ocio") => {
            // OCIO's CPU apply is single-threaded; OcioColour::convert splits the frame
            // over rayon (src/colour/ocio.rs). Both against one serial apply.
            let rounds = args.get(1).and_then(|r| r.parse().ok()).unwrap_or(5);
            let cfg = cosmetic::colour::ocio::OcioColour::cosmetic().expect("cosmetic.ocio");
            let cpu = cosmetic_ocio::Config::cosmetic().expect("config");
            let frame = plate();
            println!("rayon threads: {}", rayon::current_num_threads());
            for (src, dst) in [("acescg", "srgb"), ("lin_rec709", "acescg"), ("srgb", "lin_rec709")] {
                let mut px = frame.pixels().to_vec();
                let (par, par_cpu) = best_cpu(rounds, || cfg.convert(&mut px, src, dst).expect("convert"));
                let one = cpu.cpu_processor(src, dst, cosmetic_ocio::Optimization::Lossless).expect("cpu");
                let mut px = frame.pixels().to_vec();
                let (serial, serial_cpu) = best_cpu(rounds, || one.apply_rgb(&mut px).expect("apply"));
                println!(
                    "{src} -> {dst}: {W}x{H} rayon {:.1} ms wall ({:.0} ms CPU), one thread {:.1} ms wall ({:.0} ms \
                     CPU), speed-up {:.2}x, load1 {}",
                    par * 1e3,
                    par_cpu * 1e3,
                    serial * 1e3,
                    serial_cpu * 1e3,
                    serial / par,
                    load1()
                );
            }
        }
        _ => eprintln!(
            "usage: io_bench make DIR | split DIR [ROUNDS] | roundtrip oiio|native IN OUT | ocio [ROUNDS]"
        ),
    }
}
