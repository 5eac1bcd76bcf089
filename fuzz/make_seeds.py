#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets into fuzz/corpus/<target>/ (fuzz/README.md).

The EXR seeds are written here byte by byte (OpenEXR 2 layout: magic, version, header
attributes, offset table, scan-line chunks) so that the seeds are small (a few hundred
bytes to a few KiB) and need no build: tiny plates in every pixel type, compression
and channel set `io::exr_file::read_from` handles, and a minimal valid style file
(64² pixels, the smallest resolution, every layer and `cosmetic/*` attribute
`Style::read_from` reads). The text targets start from the regression files and the
test data. Usage: `python3 fuzz/make_seeds.py` (from anywhere).
"""
import json
import os
import shutil
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
CORPUS = os.path.join(HERE, "corpus")

UINT, HALF, FLOAT = 0, 1, 2
NONE, RLE, ZIPS, ZIP = 0, 1, 2, 3
LINES = {NONE: 1, RLE: 1, ZIPS: 1, ZIP: 16}


def attr(name, kind, value):
    return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value


def chlist(channels):
    out = b""
    for name, kind in sorted(channels):
        out += name.encode() + b"\0" + struct.pack("<iB3xii", kind, 0, 1, 1)
    return out + b"\0"


def sample(kind, v):
    if kind == FLOAT:
        return struct.pack("<f", v)
    if kind == HALF:
        return struct.pack("<e", v)
    return struct.pack("<I", max(0, int(v * 1000)))


def zip_block(raw):
    # OpenEXR's ZIP: bytes split into even/odd halves, delta-predicted, then zlib.
    t = raw[0::2] + raw[1::2]
    d = bytearray(t)
    for i in range(len(t) - 1, 0, -1):
        d[i] = (t[i] - t[i - 1] + 128) & 0xFF
    return zlib.compress(bytes(d))


def exr(w, h, channels, value, compression=NONE, extra=b""):
    """A single-part scan-line EXR: `channels` = [(name, type)], `value(name, x, y)`."""
    chans = sorted(channels)
    header = (
        attr("channels", "chlist", chlist(chans))
        + attr("compression", "compression", bytes([compression]))
        + attr("dataWindow", "box2i", struct.pack("<4i", 0, 0, w - 1, h - 1))
        + attr("displayWindow", "box2i", struct.pack("<4i", 0, 0, w - 1, h - 1))
        + attr("lineOrder", "lineOrder", b"\0")
        + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
        + attr("screenWindowCenter", "v2f", struct.pack("<2f", 0.0, 0.0))
        + attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
        + extra
        + b"\0"
    )
    lines = LINES[compression]
    chunks = []
    for y0 in range(0, h, lines):
        raw = b""
        for y in range(y0, min(h, y0 + lines)):
            for name, kind in chans:
                raw += b"".join(sample(kind, value(name, x, y)) for x in range(w))
        data = raw
        if compression in (ZIP, ZIPS):
            z = zip_block(raw)
            data = z if len(z) < len(raw) else raw
        chunks.append(struct.pack("<ii", y0, len(data)) + data)
    start = 8 + len(header) + 8 * len(chunks)
    table, pos = b"", start
    for c in chunks:
        table += struct.pack("<Q", pos)
        pos += len(c)
    return b"\x76\x2f\x31\x01" + struct.pack("<I", 2) + header + table + b"".join(chunks)


def text(name, s):
    return attr(name, "string", s.encode())


def plate_value(name, x, y):
    c = name.split(".")[-1]
    return {"R": 0.2 + 0.1 * x, "G": 0.3 + 0.05 * y, "B": 0.1, "A": 1.0, "Y": 0.25}.get(c, 0.5)


def style_seed(res=64):
    # The canonical points: any 109 finite points inside the square (N_EXTENDED, src/mesh.rs).
    pts = [[8.0 + (i * 7) % 48, 8.0 + (i * 11) % 48] for i in range(109)]
    extra = (
        text("cosmetic/canonicalPoints", json.dumps(pts, separators=(",", ":")))
        + text("cosmetic/format", "cosmetic-style 1")
        + attr("cosmetic/resolution", "int", struct.pack("<i", res))
        + text("cosmetic/sourceAfter", "astar.exr")
        + text("cosmetic/sourceBefore", "a.exr")
        + text("cosmetic/workingSpace", "lin_rec709")
    )
    channels = [(f"{l}.{c}", FLOAT) for l in ("before", "after", "map") for c in "RGB"]
    channels += [(f"mask.{m}", FLOAT) for m in ("face", "skin", "eyes", "lips", "brows", "excluded")]

    def value(name, x, y):
        if name.startswith("mask."):
            return 1.0 if 16 <= x < 48 and 16 <= y < 48 else 0.0
        return 0.5

    return exr(res, res, channels, value, ZIP, extra)


def write(target, name, data):
    d = os.path.join(CORPUS, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def copy_dir(target, src, pattern=None):
    if not os.path.isdir(src):
        return
    for n in sorted(os.listdir(src)):
        p = os.path.join(src, n)
        if os.path.isfile(p) and (pattern is None or n.endswith(pattern)):
            d = os.path.join(CORPUS, target)
            os.makedirs(d, exist_ok=True)
            shutil.copy(p, os.path.join(d, n))


def main():
    rgb = [("R", FLOAT), ("G", FLOAT), ("B", FLOAT)]
    write("exr_image", "rgb_float_4x3.exr", exr(4, 3, rgb, plate_value))
    write("exr_image", "rgba_half_4x3.exr", exr(4, 3, [(c, HALF) for c in "RGBA"], plate_value))
    write("exr_image", "y_uint_3x2.exr", exr(3, 2, [("Y", UINT)], plate_value))
    write("exr_image", "rgb_zip_8x20.exr", exr(8, 20, rgb, plate_value, ZIP))
    write("exr_image", "rgb_zips_5x4.exr", exr(5, 4, [(c, HALF) for c in "RGB"], plate_value, ZIPS))
    write("exr_image", "layered_no_rgb_2x2.exr", exr(2, 2, [("diffuse.R", HALF), ("depth.Z", FLOAT)], plate_value))
    style = style_seed()
    write("style_file", "minimal_64.style.exr", style)
    write("exr_image", "minimal_64.style.exr", style)
    for t in ("pts", "landmark_json", "exr_image", "style_file", "preset", "frames", "ofx_params"):
        copy_dir(t, os.path.join(ROOT, "tests", "regression", t))
    copy_dir("pts", os.path.join(ROOT, "tests", "data"), ".pts")
    # JSON landmarks made from the test data's .pts files.
    for n in sorted(os.listdir(os.path.join(ROOT, "tests", "data"))):
        if n.endswith(".pts"):
            with open(os.path.join(ROOT, "tests", "data", n)) as f:
                body = f.read().split("{")[1].split("}")[0]
            pts = [[float(v) for v in line.split()] for line in body.strip().splitlines()]
            write("landmark_json", n[:-4] + ".json", json.dumps({"points": pts}).encode())
    write("preset", "full.toml", b"""# A look preset
style = "natural.style.exr"

[skin]
amount = 0.8
texture = 1.0
cover = 0.2

[eyes]
style = "evening.style.exr"
amount = 1.0

[lips]
amount = 0.5
cover = 0.0
""")
    write("frames", "pattern_range_chunk.txt", b"plate.####.exr\n1001-1100x2,1200\n2/4\n1050")
    write("frames", "printf_pattern.txt", b"shot_%04d.png\n1-10,20-30x3\n1/1\n-5")
    write("frames", "at_pattern.txt", b"b.@@@.exr\n10-1x-3\n3/3\n7")
    for name, data in (("zeros.bin", bytes(128)), ("path.bin", bytes(120) + b"/shots/a.%04d.pts")):
        write("ofx_params", name, data)
    print("seeds written under", CORPUS)


if __name__ == "__main__":
    main()
