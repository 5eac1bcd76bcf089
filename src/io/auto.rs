//! Which library `--io auto` uses for an EXR that both can handle (issue 4 "Speed":
//! "`--io auto` picks the faster backend per format where both can do the job").
//!
//! Both backends read and write scan-line RGB(A) EXR of every lossless compression to
//! identical pixels, windows and attributes (tests/studio.rs), so the choice is speed
//! only. It comes from `benches/io_side_by_side.sh` / `examples/io_bench.rs split` on a
//! 4096×2160 RGBA plate, both backends back to back in one process (README.md "Studio
//! I/O speed" has the table): OpenImageIO for [`OIIO_FASTER`], the `exr` crate for the
//! rest. Formats other than EXR have one capable backend (PNG/JPEG/TIFF the
//! `image` crate for the native grid and metadata the core expects; DPX and the rest only
//! OpenImageIO), and `--layer` / DWA need OpenImageIO, as before.
//!
//! OpenImageIO is loaded on first use (~0.3 s CPU: `cosmetic-oiio` README), so `auto`
//! takes it for a faster case only when that load is already paid or the image is large
//! enough for the saving to cover it ([`MIN_PIXELS`]).

use super::ExrCompression;

/// A read or a write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Read,
    Write,
}

/// (operation, half samples, compression) where OpenImageIO 2.4 measured faster than the
/// `exr` crate by a clear margin (≥ 1.4× wall, `io_bench split`, README.md "Studio I/O
/// speed"): PIZ reads (1.43–1.57× half, 1.55–2.08× float) and PIZ writes (1.3–3.2×).
/// ZIP writes went to OpenImageIO until the `exr` crate path compressed its blocks in
/// parallel (`super::exr_zip`); since then a ZIP round trip of a 4096×2160 RGBA plate
/// is faster natively (float 3.5–3.9 s against 4.3 s, half 1.7 s against 2.0–2.1 s,
/// `benches/io_side_by_side.sh`, 2026-12-13), so ZIP stays native. Uncompressed and ZIP
/// reads are 1.1–2.2× faster natively; RLE, ZIPS, PXR24 and B44 were not measured and
/// stay native.
pub const OIIO_FASTER: [(Op, bool, ExrCompression); 4] = [
    (Op::Read, true, ExrCompression::Piz),
    (Op::Read, false, ExrCompression::Piz),
    (Op::Write, true, ExrCompression::Piz),
    (Op::Write, false, ExrCompression::Piz),
];
/// Pixels from which a faster OpenImageIO case pays for loading OpenImageIO (0.3 s CPU)
/// out of its own saving: an estimate (~0.05 s saved per Mpx, so ~6 Mpx, under one
/// 4096×2160 frame); the savings in README.md "Studio I/O speed" were measured at load
/// average 15–19, so re-derive this from `benches/io_side_by_side.sh` on a quiet machine.
pub const MIN_PIXELS: usize = 6_000_000;

/// Whether `--io auto` sends this EXR operation to OpenImageIO. `loaded`: OpenImageIO is
/// already in the process (a batch that used it once keeps using it where faster).
pub fn prefers_oiio(op: Op, half: bool, compression: ExrCompression, pixels: usize, loaded: bool) -> bool {
    OIIO_FASTER.contains(&(op, half, compression)) && (loaded || pixels >= MIN_PIXELS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faster_cases_only_and_only_when_worth_loading() {
        let big = 4096 * 2160;
        assert!(prefers_oiio(Op::Read, false, ExrCompression::Piz, big, false));
        assert!(prefers_oiio(Op::Read, true, ExrCompression::Piz, big, false));
        assert!(!prefers_oiio(Op::Read, true, ExrCompression::Zip, big, true));
        assert!(!prefers_oiio(Op::Write, false, ExrCompression::None, big, true));
        assert!(prefers_oiio(Op::Write, false, ExrCompression::Piz, big, false));
        assert!(!prefers_oiio(Op::Write, true, ExrCompression::Zip, big, true));
        // A 1024² still: not worth 0.3 s of loading, unless OIIO is loaded anyway.
        assert!(!prefers_oiio(Op::Write, false, ExrCompression::Piz, 1024 * 1024, false));
        assert!(prefers_oiio(Op::Write, false, ExrCompression::Piz, 1024 * 1024, true));
    }
}
