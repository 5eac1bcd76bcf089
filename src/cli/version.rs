//! `cosmetic --version`: the crate version and which image-I/O and colour backends this
//! build has (issue 4: the studio build says which), with library versions.
//!
//! OpenColorIO is linked (it adds ~10 small libraries), so its version is the library's
//! own. OpenImageIO is loaded on first use (`cosmetic-oiio` README "Loaded on first
//! use"), so `--version` names the version it was built against and does not load it.

use std::sync::OnceLock;

const NATIVE: &str = "native (exr and image crates: EXR, PNG, JPEG, TIFF)";
const BUILTIN: &str = "built-in (srgb, lin_rec709, acescg, aces2065-1, raw)";

/// The text clap prints for `-V` / `--version` (after the program name).
pub(crate) fn text() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        format!("{}\nimage I/O: {}\ncolour: {}", env!("CARGO_PKG_VERSION"), io_backends(), colour_backends())
    })
}

#[cfg(feature = "oiio")]
fn io_backends() -> String {
    format!("{NATIVE}, {} (--io; loaded on first use)", crate::io::oiio::library())
}

#[cfg(not(feature = "oiio"))]
fn io_backends() -> String {
    format!("{NATIVE}; OpenImageIO not built in (cargo build --features oiio)")
}

#[cfg(feature = "ocio")]
fn colour_backends() -> String {
    format!("{BUILTIN}, {} (--ocio CONFIG or $OCIO)", crate::colour::ocio::library())
}

#[cfg(not(feature = "ocio"))]
fn colour_backends() -> String {
    format!("{BUILTIN}; OpenColorIO not built in (cargo build --features ocio)")
}
