//! The second host: CosmeticTransfer rendered through the OpenFX reference HostSupport
//! library (loaded from a bundle folder by HostSupport's plugin cache, driven by its
//! C++ suites, variadic `paramGetValue*` and messages included) equals
//! `cosmetic transfer` on the same case (max abs ≤ 1e-5). The case is the first
//! shared synthetic one (`../shared/data/synthetic/c01-*`) or, when that is absent,
//! the repository's own test faces.

use cosmetic::colour::{converted, ColourSpace};
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::Image;
use cosmetic_ofx_hostsupport_test::{render, OfxImage, AVAILABLE};
use std::path::{Path, PathBuf};

/// The cdylib cargo built for the `cosmetic-ofx` dependency (or `$COSMETIC_OFX_PLUGIN`).
fn plugin_binary() -> PathBuf {
    if let Some(p) = std::env::var_os("COSMETIC_OFX_PLUGIN") {
        return PathBuf::from(p);
    }
    let exe = std::env::current_exe().unwrap();
    let name = format!("{}cosmetic_ofx{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX);
    exe.ancestors()
        .skip(1)
        .take(2)
        .map(|d| d.join(&name))
        .find(|p| p.is_file())
        .unwrap_or_else(|| panic!("{name} not found next to {}: build cosmetic-ofx", exe.display()))
}

/// OFX layout (rows bottom-up, RGBA) of a top-down core image placed at (x0, y0).
fn ofx(img: &Image, x0: i32, y0: i32) -> OfxImage {
    let (w, h) = img.dimensions();
    let mut rgba = Vec::with_capacity(w * h * 4);
    for r in (0..h).rev() {
        for c in 0..w {
            let p = img.get(c, r);
            rgba.extend([p[0], p[1], p[2], 1.0]);
        }
    }
    OfxImage { x1: x0, y1: y0, x2: x0 + w as i32, y2: y0 + h as i32, rgba }
}

fn case() -> (PathBuf, Option<tempdir::Dir>) {
    let shared =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/synthetic/c01-natural-clean");
    if shared.join("B.exr").is_file() {
        return (shared, None);
    }
    eprintln!("{} absent: using the repository's test faces", shared.display());
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data");
    let dir = tempdir::Dir::new("faces");
    let face = |stem: &str| {
        let img = read_image(&data.join(format!("{stem}.png")), &ReadOptions::default()).unwrap();
        converted(&img, ColourSpace::LinRec709)
    };
    let a = face("obama_official_2012");
    let la = cosmetic::landmarks::read_landmarks(
        &data.join("obama_official_2012.pts"),
        cosmetic::landmarks::Origin::ZeroBased,
        None,
    )
    .unwrap();
    let a_star = cosmetic::synth::paint(&a, &la, &cosmetic::synth::Look::EVENING).unwrap();
    write_image(&dir.0.join("A.exr"), &a, &WriteOptions::default()).unwrap();
    write_image(&dir.0.join("Astar.exr"), &a_star, &WriteOptions::default()).unwrap();
    write_image(&dir.0.join("B.exr"), &face("eileen_collins_nasa"), &WriteOptions::default()).unwrap();
    std::fs::copy(data.join("obama_official_2012.pts"), dir.0.join("A.pts")).unwrap();
    std::fs::copy(data.join("eileen_collins_nasa.pts"), dir.0.join("B.pts")).unwrap();
    (dir.0.clone(), Some(dir))
}

mod tempdir {
    pub struct Dir(pub std::path::PathBuf);
    impl Dir {
        pub fn new(tag: &str) -> Dir {
            let d = std::env::temp_dir().join(format!("cosmetic-hs-{tag}-{}", std::process::id()));
            std::fs::create_dir_all(&d).unwrap();
            Dir(d)
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[test]
fn hostsupport_renders_like_the_cli() {
    if !AVAILABLE {
        eprintln!("skipped: openfx-sys 0.1.0 is not unpacked in the cargo registry (run `cargo fetch`, as scripts/setup.sh does)");
        return;
    }
    let (dir, _keep) = case();
    let f = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let work = tempdir::Dir::new("work");
    // The bundle layout HostSupport's plugin cache scans for.
    let bin = work.0.join("plugins/CosmeticTransfer.ofx.bundle/Contents/Linux-x86-64");
    std::fs::create_dir_all(&bin).unwrap();
    std::fs::copy(plugin_binary(), bin.join("CosmeticTransfer.ofx")).unwrap();

    let out = work.0.join("cli.exr");
    let args = [
        "cosmetic",
        "transfer",
        "--before",
        &f("A.exr"),
        "--after",
        &f("Astar.exr"),
        "--target",
        &f("B.exr"),
        "--before-landmarks",
        &f("A.pts"),
        "--target-landmarks",
        &f("B.pts"),
        "-o",
        out.to_str().unwrap(),
        "--texture",
        "0.6",
        "--lips-cover",
        "0.3",
    ];
    assert_eq!(cosmetic::cli::run(args), 0);
    let want = read_image(&out, &ReadOptions::default()).unwrap();

    let read = |n: &str| read_image(&dir.join(n), &ReadOptions::default()).unwrap();
    let (a, a_star, b) = (read("A.exr"), read("Astar.exr"), read("B.exr"));
    let params = [
        ("sourceLandmarks", f("B.pts")),
        ("beforeLandmarks", f("A.pts")),
        ("afterLandmarks", f("A.pts")),
        ("skinTexture", "0.6".to_string()),
        ("eyesTexture", "0.6".to_string()),
        ("lipsTexture", "0.6".to_string()),
        ("lipsCover", "0.3".to_string()),
    ];
    let r = render(
        &work.0.join("plugins"),
        "org.cosmetic.CosmeticTransfer",
        "OfxImageEffectContextGeneral",
        &ofx(&b, 0, 0),
        Some((&ofx(&a, 0, 0), &ofx(&a_star, 0, 0))),
        &params,
        1.0,
    )
    .unwrap();
    eprintln!("HostSupport log:\n{}", r.log);
    assert_eq!(r.status, 0, "render status {} (kOfxStatOK = 0): {}", r.status, r.log);
    let (w, h) = b.dimensions();
    let mut d = 0.0f32;
    for row in 0..h {
        for c in 0..w {
            let o = ((h - 1 - row) * w + c) * 4;
            let p = want.get(c, row);
            for (got, want) in r.output.rgba[o..o + 3].iter().zip(p) {
                d = d.max((got - want).abs());
            }
        }
    }
    eprintln!("max |HostSupport render − cosmetic transfer| = {d:.2e}");
    assert!(d <= 1e-5, "max abs {d}");
}
