//! The host icon (`Contents/Resources/org.cosmetic.CosmeticTransfer.png`), drawn in
//! code so the bundle has no binary asset of unknown origin: a face oval with eye
//! shadow and lips on a dark tile. Written as a minimal PNG (stored deflate blocks,
//! CRC-32 and Adler-32 computed here), so no image crate is needed.

/// Side of the square icon in pixels.
pub const SIZE: usize = 128;

/// RGBA8 pixels of the icon, row-major, top row first.
pub fn pixels() -> Vec<[u8; 4]> {
    let mut out = Vec::with_capacity(SIZE * SIZE);
    let c = SIZE as f32 / 2.0;
    for y in 0..SIZE {
        for x in 0..SIZE {
            // Pixel centre in [-1, 1].
            let u = (x as f32 + 0.5 - c) / c;
            let v = (y as f32 + 0.5 - c) / c;
            let cover = |d: f32| (0.5 - d * c).clamp(0.0, 1.0); // signed distance → coverage
            let mut px = [0.10, 0.09, 0.12];
            let mut put = |d: f32, col: [f32; 3]| {
                let a = cover(d);
                for i in 0..3 {
                    px[i] = px[i] * (1.0 - a) + col[i] * a;
                }
            };
            let ellipse = |cx: f32, cy: f32, rx: f32, ry: f32| {
                let (dx, dy) = ((u - cx) / rx, (v - cy) / ry);
                ((dx * dx + dy * dy).sqrt() - 1.0) * rx.min(ry)
            };
            put(ellipse(0.0, 0.02, 0.62, 0.8), [0.93, 0.74, 0.62]);
            put(ellipse(-0.26, -0.18, 0.2, 0.1), [0.55, 0.35, 0.62]);
            put(ellipse(0.26, -0.18, 0.2, 0.1), [0.55, 0.35, 0.62]);
            put(ellipse(-0.26, -0.16, 0.09, 0.05), [0.15, 0.1, 0.1]);
            put(ellipse(0.26, -0.16, 0.09, 0.05), [0.15, 0.1, 0.1]);
            put(ellipse(-0.38, 0.18, 0.12, 0.08), [0.95, 0.6, 0.6]);
            put(ellipse(0.38, 0.18, 0.12, 0.08), [0.95, 0.6, 0.6]);
            put(ellipse(0.0, 0.42, 0.24, 0.09), [0.78, 0.1, 0.2]);
            // Rounded tile: transparent outside.
            let (qx, qy) = (u.abs() - 0.8, v.abs() - 0.8);
            let tile = (qx.max(0.0).powi(2) + qy.max(0.0).powi(2)).sqrt() + qx.max(qy).min(0.0) - 0.18;
            let alpha = cover(tile);
            let to8 = |f: f32| (f.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
            out.push([to8(px[0]), to8(px[1]), to8(px[2]), to8(alpha)]);
        }
    }
    out
}

/// The icon as PNG file bytes.
pub fn png() -> Vec<u8> {
    encode_png(SIZE, SIZE, &pixels())
}

/// Encodes RGBA8 pixels as a PNG (filter 0 on every row, stored deflate blocks).
pub fn encode_png(width: usize, height: usize, rgba: &[[u8; 4]]) -> Vec<u8> {
    assert_eq!(rgba.len(), width * height);
    let mut raw = Vec::with_capacity(height * (1 + 4 * width));
    for row in rgba.chunks(width) {
        raw.push(0);
        raw.extend(row.iter().flatten());
    }
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend((width as u32).to_be_bytes());
    ihdr.extend((height as u32).to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]); // 8-bit, RGBA, deflate, no filter method, no interlace
    chunk(&mut png, b"IHDR", &ihdr);
    chunk(&mut png, b"IDAT", &zlib_stored(&raw));
    chunk(&mut png, b"IEND", &[]);
    png
}

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend((data.len() as u32).to_be_bytes());
    let start = out.len();
    out.extend(kind);
    out.extend(data);
    let crc = crc32(&out[start..]);
    out.extend(crc.to_be_bytes());
}

fn zlib_stored(data: &[u8]) -> Vec<u8> {
    let mut out = vec![0x78, 0x01];
    let blocks: Vec<&[u8]> = data.chunks(65535).collect();
    for (i, b) in blocks.iter().enumerate() {
        out.push((i + 1 == blocks.len()) as u8);
        let n = b.len() as u16;
        out.extend(n.to_le_bytes());
        out.extend((!n).to_le_bytes());
        out.extend(*b);
    }
    if blocks.is_empty() {
        out.extend([1, 0, 0, 0xff, 0xff]);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for &x in data {
        a = (a + x as u32) % 65521;
        b = (b + a) % 65521;
    }
    out.extend(((b << 16) | a).to_be_bytes());
    out
}

fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &byte in data {
        crc ^= byte as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_and_png_structure() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        let p = png();
        assert_eq!(&p[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&p[12..16], b"IHDR");
        assert_eq!(u32::from_be_bytes(p[16..20].try_into().unwrap()), SIZE as u32);
        assert_eq!(&p[p.len() - 8..p.len() - 4], b"IEND");
        // Corners transparent, centre opaque.
        let px = pixels();
        assert_eq!(px[0][3], 0);
        assert_eq!(px[SIZE * SIZE / 2 + SIZE / 2][3], 255);
    }

    #[test]
    fn an_independent_decoder_reads_it_back() {
        let img = image::load_from_memory_with_format(&png(), image::ImageFormat::Png)
            .expect("valid PNG")
            .to_rgba8();
        assert_eq!(img.dimensions(), (SIZE as u32, SIZE as u32));
        let px = pixels();
        assert!(img.pixels().zip(&px).all(|(a, b)| a.0 == *b));
    }
}
