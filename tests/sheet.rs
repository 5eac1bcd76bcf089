//! `cosmetic sheet --styles DIR` (issue 5): the labelled grid, `index.html` with the
//! full-size images and each style's parameters, checked in headless Chromium when it
//! is installed (Debian `chromium`, scripts/setup.sh); bad folders leave nothing behind.

mod common;

use common::{cosmetic, data, file_names, Run};
use cosmetic::io::{read_image, write_image, ReadOptions, WriteOptions};
use cosmetic::style::{ExtractOptions, Style};
use cosmetic::synth::Look;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const ODD: &str = "a<b>&\"c\"'d";

/// `cosmetic sheet --styles FOLDER --target B --target-landmarks B.pts --cell 64 -o OUT`.
fn sheet_cli(folder: &Path, b: &Path, bpts: &Path, out: &Path) -> Run {
    cosmetic(&[
        "sheet",
        "--styles",
        folder.to_str().unwrap(),
        "--target",
        b.to_str().unwrap(),
        "--target-landmarks",
        bpts.to_str().unwrap(),
        "--cell",
        "64",
        "-o",
        out.to_str().unwrap(),
    ])
}

/// B (the Collins face as EXR + landmarks) and a folder of three styles, one with a
/// file name full of HTML-special characters and markup in its metadata.
fn setup() -> (tempfile::TempDir, PathBuf, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let a = common::face("eileen_collins_nasa");
    let b = dir.path().join("b.exr");
    write_image(&b, &a.image, &WriteOptions::default()).unwrap();
    let bpts = dir.path().join("b.pts");
    std::fs::copy(data("eileen_collins_nasa.pts"), &bpts).unwrap();
    let styles = dir.path().join("looks");
    std::fs::create_dir(&styles).unwrap();
    let options = ExtractOptions { resolution: 128, ..ExtractOptions::default() };
    for (name, look, source) in [
        ("evening", &Look::EVENING, "a.exr"),
        ("natural", &Look::NATURAL, "a.exr"),
        (ODD, &Look::NATURAL, "<i>a.exr</i> & more"),
    ] {
        let style = Style::extract(&a, &common::painted(&a, look), &options, [source, "astar.exr"]).unwrap();
        style.write(&styles.join(format!("{name}.style.exr"))).unwrap();
    }
    // Not a style: ignored by --styles.
    std::fs::write(styles.join("notes.txt"), "looks for the client").unwrap();
    (dir, b, bpts, styles)
}

#[test]
fn a_sheet_of_a_folder_has_a_grid_an_index_and_full_size_images() {
    let (dir, b, bpts, styles) = setup();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let sheet = out.join("sheet.png");
    let r = sheet_cli(&styles, &b, &bpts, &sheet);
    assert_eq!(r.code, 0, "{}", r.stderr);
    // Styles in name order after B; nothing else left in the folder (no staging files).
    assert_eq!(
        file_names(&out),
        [
            "index.html",
            "sheet.00-original.png",
            "sheet.01-a_b___c__d.png",
            "sheet.02-evening.png",
            "sheet.03-natural.png",
            "sheet.png"
        ]
    );
    let img = read_image(&sheet, &ReadOptions::default()).unwrap();
    // Four 64 px tiles in a 2 x 2 grid, 2 px gaps, 11 px labels.
    assert_eq!(img.dimensions(), (2 * 64 + 3 * 2, 2 * (64 + 11) + 3 * 2));
    let full = read_image(&out.join("sheet.02-evening.png"), &ReadOptions::default()).unwrap();
    assert_eq!(full.dimensions(), (195, 242));
    let original = read_image(&out.join("sheet.00-original.png"), &ReadOptions::default()).unwrap();
    assert_ne!(full.pixels(), original.pixels());

    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("a&lt;b&gt;&amp;&quot;c&quot;&#39;d"), "{html}");
    assert!(html.contains("&lt;i&gt;a.exr&lt;/i&gt; &amp; more"), "{html}");
    assert!(!html.contains("<b>") && !html.contains("<i>") && !html.contains("<script"), "{html}");
    assert!(html.contains("lips amount / texture / cover"), "{html}");
    check_in_chromium(&out, &[("sheet.png", img.dimensions())]);
}

#[test]
fn a_bad_style_folder_writes_nothing() {
    let (dir, b, bpts, styles) = setup();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let sheet = out.join("sheet.png");
    let run = |folder: &Path| sheet_cli(folder, &b, &bpts, &sheet);
    // A folder without styles.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let r = run(&empty);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("empty") && r.stderr.contains("no *.style.exr"), "{}", r.stderr);
    // A damaged style among good ones: named, and none of the set is written.
    std::fs::write(styles.join("broken.style.exr"), "not an EXR").unwrap();
    let r = run(&styles);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert!(r.stderr.contains("broken.style.exr"), "{}", r.stderr);
    assert!(file_names(&out).is_empty(), "{:?}", file_names(&out));
    // The sheet may not overwrite an input.
    std::fs::remove_file(styles.join("broken.style.exr")).unwrap();
    let r = sheet_cli(&styles, &b, &bpts, &dir.path().join("b.exr"));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("never overwritten"), "{}", r.stderr);
}

/// The first Chromium on PATH, or `None` with a printed reason.
fn chromium() -> Option<&'static str> {
    for c in ["chromium", "chromium-browser"] {
        if Command::new(c).arg("--version").output().is_ok_and(|o| o.status.success()) {
            return Some(c);
        }
    }
    eprintln!("skipped: headless Chromium check (chromium is not installed; scripts/setup.sh installs it)");
    None
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            out.push(u8::from_str_radix(&s[i + 1..i + 3], 16).unwrap());
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).unwrap()
}

/// Opens `dir/index.html` in headless Chromium through a harness page that reports,
/// once the page and all its images have loaded, every image (loaded or broken, its
/// natural size), every caption, every table cell, and any element the page must not
/// have (scripts, or markup smuggled in through a file name).
fn check_in_chromium(dir: &Path, extra: &[(&str, (usize, usize))]) {
    let Some(browser) = chromium() else { return };
    let harness = dir.join("harness.html");
    std::fs::write(
        &harness,
        r#"<!DOCTYPE html><html><body><iframe id="f" src="index.html"></iframe><pre id="out">pending</pre>
<script>
const f = document.getElementById('f');
f.addEventListener('load', () => {
  const d = f.contentDocument;
  const r = {
    images: [...d.images].map(i => ({ src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0,
                                      w: i.naturalWidth, h: i.naturalHeight })),
    captions: [...d.querySelectorAll('figcaption')].map(e => e.textContent),
    cells: [...d.querySelectorAll('td')].map(e => e.textContent),
    forbidden: d.querySelectorAll('script, b, i').length,
  };
  document.getElementById('out').textContent = 'RES' + 'ULT[' + encodeURIComponent(JSON.stringify(r)) + ']';
});
</script></body></html>"#,
    )
    .unwrap();
    let profile = tempfile::tempdir().unwrap();
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            // The harness reads the page in its iframe: both are file:// URLs.
            "--allow-file-access-from-files",
            "--virtual-time-budget=20000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("file://{}", harness.display()))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start chromium");
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        stdout.read_to_string(&mut s).unwrap();
        s
    });
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("chromium did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let dom = reader.join().unwrap();
    let at = dom.find("RESULT[").unwrap_or_else(|| panic!("no result in Chromium's DOM:\n{dom}")) + 7;
    let end = at + dom[at..].find(']').unwrap();
    let r: serde_json::Value = serde_json::from_str(&percent_decode(&dom[at..end])).unwrap();
    eprintln!("chromium: {r}");
    let images = r["images"].as_array().unwrap();
    for i in images {
        assert!(i["ok"].as_bool().unwrap(), "image did not load in Chromium: {i}");
    }
    let size = |src: &str| {
        let i = images.iter().find(|i| i["src"] == src).unwrap_or_else(|| panic!("{src} not on the page"));
        (i["w"].as_u64().unwrap() as usize, i["h"].as_u64().unwrap() as usize)
    };
    for (src, dims) in extra {
        assert_eq!(size(src), *dims, "{src}");
    }
    for f in
        ["sheet.00-original.png", "sheet.01-a_b___c__d.png", "sheet.02-evening.png", "sheet.03-natural.png"]
    {
        assert_eq!(size(&cosmetic::sheet_index::url_path(f)), (195, 242), "{f}");
    }
    assert_eq!(images.len(), 1 + 4);
    let captions: Vec<&str> = r["captions"].as_array().unwrap().iter().map(|c| c.as_str().unwrap()).collect();
    assert_eq!(captions, ["B (no make-up)", ODD, "evening", "natural"]);
    let cells: Vec<&str> = r["cells"].as_array().unwrap().iter().map(|c| c.as_str().unwrap()).collect();
    assert!(cells.contains(&"<i>a.exr</i> & more"), "{cells:?}");
    assert!(cells.contains(&"128x128"), "{cells:?}");
    assert_eq!(r["forbidden"], 0);
    std::fs::remove_file(harness).unwrap();
}
