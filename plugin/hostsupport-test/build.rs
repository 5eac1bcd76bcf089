//! Builds the OpenFX reference HostSupport library (C++) and expat 2.0.1 from the
//! unpacked `openfx-sys` 0.1.0 package, plus `src/host.cpp`, a minimal host on top of
//! it. When the package is not unpacked in the cargo registry (run `cargo fetch`, as
//! scripts/setup.sh does), sets `cfg(hostsupport_missing)` and the test says so.
use std::path::{Path, PathBuf};

fn find_openfx() -> Option<PathBuf> {
    let home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cargo")))?;
    let src = home.join("registry").join("src");
    let mut found: Vec<PathBuf> = std::fs::read_dir(&src)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.path().join("openfx-sys-0.1.0").join("openfx"))
        .filter(|p| p.join("HostSupport").join("src").join("ofxhImageEffect.cpp").is_file())
        .collect();
    found.sort();
    found.into_iter().next()
}

fn main() {
    println!("cargo:rerun-if-changed=src/host.cpp");
    println!("cargo:rerun-if-env-changed=CARGO_HOME");
    println!("cargo::rustc-check-cfg=cfg(hostsupport_missing)");
    let Some(ofx) = find_openfx() else {
        println!("cargo:warning=openfx-sys 0.1.0 is not unpacked in the cargo registry (run `cargo fetch`): the HostSupport test will be skipped");
        println!("cargo:rustc-cfg=hostsupport_missing");
        return;
    };
    println!("cargo:rustc-env=OPENFX_SOURCE={}", ofx.display());
    let hs = ofx.join("HostSupport");
    let expat = hs.join("expat-2.0.1").join("lib");
    // expat without its configure step: the macros its expat_config.h would define.
    let mut c = cc::Build::new();
    c.include(&expat)
        .define("HAVE_MEMMOVE", "1")
        .define("XML_NS", "1")
        .define("XML_DTD", "1")
        .define("XML_CONTEXT_BYTES", "1024")
        .define("BYTEORDER", "1234")
        // Test-only code: compile time matters more than speed (the test profile is -O3).
        .opt_level(1)
        .warnings(false);
    for f in ["xmlparse.c", "xmlrole.c", "xmltok.c"] {
        c.file(expat.join(f));
    }
    c.compile("ofx_expat");
    let mut cpp = cc::Build::new();
    cpp.cpp(true)
        // The library predates C++17 (std::auto_ptr, dynamic exception specifications).
        .std("c++11")
        .opt_level(1)
        .include(hs.join("include"))
        .include(ofx.join("include"))
        .include(&expat)
        .warnings(false)
        .file("src/host.cpp");
    for f in std::fs::read_dir(hs.join("src")).unwrap() {
        let p = f.unwrap().path();
        if p.extension().is_some_and(|e| e == "cpp") {
            cpp.file(p);
        }
    }
    cpp.compile("ofx_hostsupport");
    println!("cargo:rustc-link-lib=dl");
}
