//! The built-in colour path against independent peers (issue 4 "Independent checks"):
//! `../shared/peers/colour.py` — colour-science 0.4.7 (Bradford) and PyOpenColorIO 2.6
//! with its built-in `ocio://cg-config-latest` — for sRGB ⇄ linear Rec.709 ⇄ ACEScg on
//! the same values, and OCIO's ACES config for ACEScg ⇄ ACES2065-1 against our matrices
//! (Debian's OCIO 2.1 has no built-in configs; the PyPI 2.6 one serves).
//!
//! Python comes from `$COSMETIC_PEERS_VENV`, else `~/.venvs/peers` (the peers' README),
//! else a venv this test makes once under Cargo's target tmp dir with the versions pinned
//! in `../shared/peers/requirements.txt` (pip from PyPI). Without `../shared/peers`, a
//! python3, or network for pip, the test is skipped with the reason printed.
//!
//! Tolerances: 1e-5 abs in gamut (input and output in [0, 1]) against colour-science
//! and against OCIO 2.6 at OPTIMIZATION_NONE, except OCIO into sRGB: our built-in sRGB
//! is IEC 61966-2-1 (toe slope 12.92, as colour-science), OCIO's ExponentWithLinear toe
//! has slope 12.9232, ≤ 9.8e-6 away (README "Colour": the sRGB toe), plus 1e-6 for
//! the f32 rounding of OCIO's unfused matrices times that slope. Out of gamut is reported, not
//! asserted: below zero our sRGB is odd-extended (mirror), while colour-science and the
//! cg-config continue the toe's straight line.

use cosmetic::colour::{linear_matrix, ColourSpace, Conversion};
use std::path::{Path, PathBuf};
use std::process::Command;

const PACKAGES: [&str; 4] = ["colour-science", "numpy", "opencolorio", "opencv-python-headless"];

fn peers_dir() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/peers");
    if p.join("colour.py").is_file() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent (the shared peers sit beside the checkout)", p.display());
        None
    }
}

fn has_modules(python: &Path) -> bool {
    Command::new(python)
        .args(["-c", "import colour, PyOpenColorIO, cv2, numpy"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

/// A Python with the peers' packages, or `None` with the reason printed.
fn python(peers: &Path) -> Option<PathBuf> {
    let home = std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".venvs/peers"));
    let made = Path::new(env!("CARGO_TARGET_TMPDIR")).join("peers-venv");
    let candidates = std::env::var_os("COSMETIC_PEERS_VENV").map(PathBuf::from).into_iter().chain(home);
    for venv in candidates.chain([made.clone()]) {
        let py = venv.join("bin/python");
        if has_modules(&py) {
            return Some(py);
        }
    }
    // Make one, pinned as the peers pin them.
    let pins = std::fs::read_to_string(peers.join("requirements.txt")).unwrap_or_default();
    let wanted: Vec<String> = PACKAGES
        .iter()
        .map(|p| {
            pins.lines()
                .find(|l| l.split("==").next().is_some_and(|n| n.trim().eq_ignore_ascii_case(p)))
                .map_or_else(|| p.to_string(), |l| l.trim().to_string())
        })
        .collect();
    let _ = std::fs::remove_dir_all(&made);
    let venv = Command::new("python3").arg("-m").arg("venv").arg(&made).output();
    if !venv.as_ref().is_ok_and(|o| o.status.success()) {
        eprintln!("skipped: cannot make a venv with python3 -m venv: {venv:?}");
        return None;
    }
    eprintln!("peers: installing {} into {}", wanted.join(" "), made.display());
    let pip = Command::new(made.join("bin/pip"))
        .args(["install", "--quiet", "--disable-pip-version-check", "--timeout", "20", "--retries", "1"])
        .args(&wanted)
        .output();
    let py = made.join("bin/python");
    match pip {
        Ok(o) if o.status.success() && has_modules(&py) => Some(py),
        Ok(o) => {
            let err = String::from_utf8_lossy(&o.stderr);
            eprintln!("skipped: pip could not install the peers (no network?): {}", err.trim());
            let _ = std::fs::remove_dir_all(&made);
            None
        }
        Err(e) => {
            eprintln!("skipped: cannot run pip: {e}");
            None
        }
    }
}

/// Writes an (h, w, 3) little-endian f32 `.npy` (NumPy format 1.0).
fn write_npy(path: &Path, h: usize, w: usize, px: &[[f32; 3]]) {
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({h}, {w}, 3), }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend(px.iter().flatten().flat_map(|v| v.to_le_bytes()));
    std::fs::write(path, bytes).unwrap();
}

/// Reads a little-endian f32 C-order `.npy` as RGB triples.
fn read_npy(path: &Path) -> Vec<[f32; 3]> {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&b[..6], b"\x93NUMPY");
    let (len, start) = match b[6] {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        _ => (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12),
    };
    let header = String::from_utf8_lossy(&b[start..start + len]);
    assert!(header.contains("'<f4'") && header.contains("False"), "{}: {header}", path.display());
    let data: Vec<f32> =
        b[start + len..].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

fn space(key: &str) -> ColourSpace {
    match key {
        "srgb" => ColourSpace::Srgb,
        "lin709" => ColourSpace::LinRec709,
        "acescg" => ColourSpace::AcesCg,
        _ => unreachable!(),
    }
}

/// The test values: a 64×64 grid of colours in [0, 1]³ (grey ramp, primaries, and a
/// scrambled cube), plus 1024 saturated values well outside [0, 1] (out of gamut).
fn values() -> (usize, usize, Vec<[f32; 3]>) {
    let (h, w) = (80, 64);
    let mut v = Vec::with_capacity(h * w);
    for i in 0..64 * 64 {
        let t = i as f32 / 4095.0;
        v.push(match i % 4 {
            0 => [t, t, t],
            1 => [t, (i * 7 % 64) as f32 / 63.0, (i * 13 % 64) as f32 / 63.0],
            2 => [(i * 29 % 4096) as f32 / 4095.0, t, (i * 31 % 4096) as f32 / 4095.0],
            _ => [(i * 37 % 4096) as f32 / 4095.0, (i * 41 % 4096) as f32 / 4095.0, t],
        });
    }
    for i in 0..(h - 64) * w {
        let t = i as f32 / 1023.0;
        v.push([-0.2 + 0.3 * t, 1.5 * t, 4.0 * (1.0 - t)]);
    }
    (h, w, v)
}

/// What the peers computed on [`values`]: their output folder and the JSON line. Run once
/// per test process (both tests share it; the venv is made at most once).
struct PeerRun {
    dir: PathBuf,
    info: serde_json::Value,
    input: Vec<[f32; 3]>,
}

fn peer_run() -> Option<&'static PeerRun> {
    static RUN: std::sync::OnceLock<Option<PeerRun>> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let peers = peers_dir()?;
        let py = python(&peers)?;
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("peers-colour");
        std::fs::create_dir_all(&dir).unwrap();
        let (h, w, input) = values();
        write_npy(&dir.join("in.npy"), h, w, &input);
        let out = Command::new(&py)
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/colour_check.py"))
            .arg(&peers)
            .arg(dir.join("in.npy"))
            .arg(&dir)
            .output()
            .expect("run python");
        assert!(out.status.success(), "colour_check.py failed: {}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stdout);
        let info = serde_json::from_str(stdout.lines().last().unwrap_or("")).expect("JSON line");
        Some(PeerRun { dir, info, input })
    })
    .as_ref()
}

fn in_gamut(p: [f32; 3]) -> bool {
    p.iter().all(|v| (0.0..=1.0).contains(v))
}

#[test]
fn builtin_colour_agrees_with_colour_science_and_ocio_2_6() {
    let Some(PeerRun { dir, info, input }) = peer_run() else { return };
    println!(
        "peers: colour-science {}, OpenColorIO {}, config {}",
        info["colour_science"], info["ocio"], info["config"]
    );

    println!("| src -> dst | in gamut px | vs colour-science | vs OCIO 2.6 NONE | vs OCIO 2.6 default | out of gamut vs colour-science |");
    println!("|---|---|---|---|---|---|");
    for (src, dst) in [
        ("srgb", "lin709"),
        ("lin709", "srgb"),
        ("lin709", "acescg"),
        ("acescg", "lin709"),
        ("srgb", "acescg"),
        ("acescg", "srgb"),
    ] {
        let conv = Conversion::new(space(src), space(dst));
        let ours: Vec<[f32; 3]> = input.iter().map(|p| conv.apply(*p)).collect();
        let load = |who: &str| read_npy(&dir.join(format!("{who}_{src}_{dst}.npy")));
        let (cs, oc, od) = (load("cs"), load("ocio"), load("ocio_default"));
        let keep: Vec<usize> =
            (0..input.len()).filter(|&i| in_gamut(input[i]) && in_gamut(ours[i])).collect();
        let max = |other: &[[f32; 3]], idx: &mut dyn Iterator<Item = usize>| {
            idx.flat_map(|i| (0..3).map(move |c| (i, c)))
                .map(|(i, c)| (ours[i][c] - other[i][c]).abs())
                .fold(0.0f32, f32::max)
        };
        let d_cs = max(&cs, &mut keep.iter().copied());
        let d_oc = max(&oc, &mut keep.iter().copied());
        let d_od = max(&od, &mut keep.iter().copied());
        let outside = max(&cs, &mut (0..input.len()).filter(|i| !keep.contains(i)));
        println!(
            "| {src} -> {dst} | {} | {d_cs:.2e} | {d_oc:.2e} | {d_od:.2e} | {outside:.2e} |",
            keep.len()
        );
        assert!(keep.len() > 1000, "{src} -> {dst}: only {} values in gamut", keep.len());
        assert!(d_cs <= 1e-5, "{src} -> {dst}: built-in vs colour-science {d_cs:e}");
        // Into sRGB, OCIO's toe (slope 12.9232 vs IEC's 12.92, README "Colour") costs up
        // to 9.8e-6 by itself, and OCIO at NONE applies the config's matrices one by one
        // (ACEScg → ACES2065-1 → Rec.709), whose f32 rounding the toe's slope multiplies:
        // measured 1.04e-5 for ACEScg → sRGB, against 5.5e-7 from colour-science (IEC).
        let tol = if dst == "srgb" { 9.8e-6 + 1e-6 } else { 1e-5 };
        assert!(d_oc <= tol, "{src} -> {dst}: built-in vs OCIO 2.6 (NONE) {d_oc:e}");
    }
}

#[test]
fn aces_matrices_agree_with_ocio_2_6_aces_config() {
    let Some(PeerRun { dir, info, input }) = peer_run() else { return };
    // The matrix OCIO applies (its ops, multiplied in f64) against ours (from primaries).
    let m = linear_matrix(ColourSpace::AcesCg, ColourSpace::Aces2065_1);
    let mut worst = 0.0f64;
    for r in 0..3 {
        for c in 0..3 {
            let theirs = info["aces_matrix"][r][c].as_f64().expect("matrix entry");
            worst = worst.max((theirs - m.row(r)[c]).abs());
        }
    }
    println!(
        "ACEScg -> ACES2065-1 in {} ({:?}): max |matrix entry difference| {worst:.2e}",
        info["config"], info["aces_ops"]
    );
    // Both come from the AP0/AP1 primaries; OCIO's are printed to ~1e-10.
    assert!(worst <= 1e-8, "{worst:e}");
    for (label, from, to) in [
        ("fwd", ColourSpace::AcesCg, ColourSpace::Aces2065_1),
        ("inv", ColourSpace::Aces2065_1, ColourSpace::AcesCg),
    ] {
        let conv = Conversion::new(from, to);
        let theirs = read_npy(&dir.join(format!("aces_{label}.npy")));
        let d = input
            .iter()
            .zip(&theirs)
            .flat_map(|(p, t)| {
                let o = conv.apply(*p);
                (0..3).map(move |c| (o[c] - t[c]).abs() / t[c].abs().max(1.0))
            })
            .fold(0.0f32, f32::max);
        println!(
            "{from} -> {to}: max |built-in - OCIO 2.6| / max(|v|, 1) = {d:.2e} over {} values",
            input.len()
        );
        assert!(d <= 1e-6, "{from} -> {to}: {d:e}");
    }
}
