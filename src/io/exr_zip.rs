//! OpenEXR ZIP and ZIPS scan-line compression of a whole file, block by block in
//! parallel.
//!
//! The `exr` crate compresses the blocks of a file on a small pool of its own, and on
//! this project's 2-core machine writing a 1024² float ZIP file took ~0.5 s longer
//! than writing it uncompressed, for ~0.5 s of deflate work (README "Performance";
//! issue 4 measured the crate's ZIP writes ~1.7× slower than OpenImageIO's). So the
//! writer asks the crate for an *uncompressed* single-part scan-line file, whose
//! chunks are one line each, and this module turns it into the ZIP (16 lines a block)
//! or ZIPS (1 line) file: the header is kept byte for byte except its `compression`
//! value, the blocks are compressed on rayon's pool, and the offset table is rebuilt.
//!
//! The block format is OpenEXR's (`ImfZip.cpp`; the `exr` crate's `compression::zip`):
//! the block's little-endian bytes (line by line, each line channel by channel, as
//! in the uncompressed file), split into the even-indexed bytes followed by the
//! odd-indexed ones, then each byte replaced by its difference to the previous one
//! plus 128 (mod 256), then zlib at level 4 (OpenEXR's default level). A block whose
//! compressed form is not smaller than its raw bytes is stored raw, which readers
//! recognise by its size. With miniz at level 4, as the `exr` crate uses, the result
//! is byte-identical to the crate's own ZIP writer (tested), only faster.

use rayon::prelude::*;

/// OpenEXR's `compression` attribute values (`ImfCompression.h`).
const NO_COMPRESSION: u8 = 0;
const ZIPS_COMPRESSION: u8 = 2;
const ZIP_COMPRESSION: u8 = 3;
/// The deflate level (OpenEXR's default, and the `exr` crate's).
const LEVEL: u8 = 4;

/// ZIP (16 scan lines per block) or ZIPS (one line per block).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Zip {
    /// ZIP: 16 lines per block.
    Lines16,
    /// ZIPS: one line per block.
    Single,
}

impl Zip {
    fn lines(self) -> usize {
        match self {
            Zip::Lines16 => 16,
            Zip::Single => 1,
        }
    }

    fn code(self) -> u8 {
        match self {
            Zip::Lines16 => ZIP_COMPRESSION,
            Zip::Single => ZIPS_COMPRESSION,
        }
    }
}

/// Reads a little-endian i32 at `at`.
fn i32_at(b: &[u8], at: usize) -> Option<i32> {
    Some(i32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// Where a single-part scan-line header keeps what the re-encoding changes or needs.
struct Layout {
    /// The `compression` value byte.
    compression: usize,
    /// The `chunkCount` value (an i32), when the header has one (the `exr` crate
    /// writes it even for single-part files).
    chunk_count: Option<usize>,
    /// The data window's first and last line.
    lines: (i32, i32),
    /// The end of the header: the offset table starts here.
    table: usize,
}

/// The [`Layout`] of a single-part scan-line file; `None` for anything else.
fn header_layout(b: &[u8]) -> Option<Layout> {
    const TILED: u32 = 0x200;
    const DEEP: u32 = 0x800;
    const MULTIPART: u32 = 0x1000;
    if b.get(..4)? != [0x76, 0x2f, 0x31, 0x01] {
        return None;
    }
    let flags = u32::from_le_bytes(b.get(4..8)?.try_into().ok()?);
    if flags & (TILED | DEEP | MULTIPART) != 0 || flags & 0xff != 2 {
        return None;
    }
    let cstr_end = |from: usize| b.get(from..)?.iter().position(|c| *c == 0).map(|n| from + n);
    let (mut compression, mut window, mut chunk_count) = (None, None, None);
    let mut pos = 8;
    loop {
        let name_end = cstr_end(pos)?;
        if name_end == pos {
            return Some(Layout { compression: compression?, chunk_count, lines: window?, table: pos + 1 });
        }
        let type_end = cstr_end(name_end + 1)?;
        let size = usize::try_from(i32_at(b, type_end + 1)?).ok()?;
        let value = type_end + 5;
        let name = &b[pos..name_end];
        let kind = &b[name_end + 1..type_end];
        if name == b"compression" && kind == b"compression" && size == 1 {
            compression = Some(value);
        }
        if name == b"chunkCount" && kind == b"int" && size == 4 {
            chunk_count = Some(value);
        }
        if name == b"dataWindow" && kind == b"box2i" && size == 16 {
            window = Some((i32_at(b, value + 4)?, i32_at(b, value + 12)?));
        }
        pos = value.checked_add(size).filter(|e| *e <= b.len())?;
    }
}

/// OpenEXR's ZIP transform and zlib of one block's raw little-endian bytes (module
/// docs); the raw bytes themselves when that is not smaller.
fn compress_block(raw: &[u8]) -> Vec<u8> {
    let n = raw.len();
    let mut t = vec![0u8; n];
    let (even, odd) = t.split_at_mut(n.div_ceil(2));
    for (i, pair) in raw.chunks(2).enumerate() {
        even[i] = pair[0];
        if let Some(&v) = pair.get(1) {
            odd[i] = v;
        }
    }
    // Predictor: each byte's difference to the previous one, plus 128 (ImfZip.cpp).
    let mut previous = t.first().copied().unwrap_or(0);
    for v in t.iter_mut().skip(1) {
        let d = v.wrapping_sub(previous).wrapping_add(128);
        previous = *v;
        *v = d;
    }
    let z = miniz_oxide::deflate::compress_to_vec_zlib(&t, LEVEL);
    if z.len() < n {
        z
    } else {
        raw.to_vec()
    }
}

/// The file `uncompressed` (a single-part scan-line EXR with no compression, as the
/// `exr` crate writes it: one line per chunk, in increasing order) re-encoded with
/// `zip`. `None` when the bytes are not such a file (the caller then keeps them).
pub(crate) fn recompress(uncompressed: &[u8], zip: Zip) -> Option<Vec<u8>> {
    let Layout { compression, chunk_count, lines: (y_min, y_max), table } = header_layout(uncompressed)?;
    if uncompressed[compression] != NO_COMPRESSION || y_max < y_min {
        return None;
    }
    let height = usize::try_from(i64::from(y_max) - i64::from(y_min) + 1).ok()?;
    // The line chunks: (y, data) in file order, checked against the offset table.
    let mut lines: Vec<&[u8]> = Vec::with_capacity(height);
    for i in 0..height {
        let at = table + 8 * i;
        let offset =
            usize::try_from(u64::from_le_bytes(uncompressed.get(at..at + 8)?.try_into().ok()?)).ok()?;
        let y = i32_at(uncompressed, offset)?;
        let size = usize::try_from(i32_at(uncompressed, offset + 4)?).ok()?;
        if i64::from(y) != i64::from(y_min) + i as i64 {
            return None;
        }
        lines.push(uncompressed.get(offset + 8..offset + 8 + size)?);
    }
    let per = zip.lines();
    let blocks: Vec<Vec<u8>> = lines.par_chunks(per).map(|group| compress_block(&group.concat())).collect();
    let mut out = Vec::with_capacity(uncompressed.len());
    out.extend_from_slice(&uncompressed[..table]);
    out[compression] = zip.code();
    if let Some(at) = chunk_count {
        out[at..at + 4].copy_from_slice(&i32::try_from(blocks.len()).ok()?.to_le_bytes());
    }
    let mut offset = (table + 8 * blocks.len()) as u64;
    for block in &blocks {
        out.extend_from_slice(&offset.to_le_bytes());
        offset += 8 + block.len() as u64;
    }
    for (k, block) in blocks.iter().enumerate() {
        let y = i32::try_from(i64::from(y_min) + (k * per) as i64).ok()?;
        out.extend_from_slice(&y.to_le_bytes());
        out.extend_from_slice(&i32::try_from(block.len()).ok()?.to_le_bytes());
        out.extend_from_slice(block);
    }
    Some(out)
}
