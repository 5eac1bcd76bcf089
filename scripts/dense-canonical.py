#!/usr/bin/env python3
"""Derives the canonical 468-point dense mesh (src/dense_mesh/canonical.rs).

For each face, `cosmetic landmarks FACE.png -o DIR/FACE.pts --dense DIR/FACE.json`
(the detected 68 points and the 468 mesh points of the same fit) is read; the
least-squares similarity that takes the face's 68 points onto the project's canonical
68-point shape (src/landmarks/canonical.rs) is applied to its 468 points, and the
mapped meshes are averaged. So the dense layout lives in the same unit frame as the
68-point canonical face and its forehead/border ring (src/mesh.rs).

Usage (the numbers committed were made so, with a `--features detect` build):
  for f in ../shared/data/faces/*.png; do n=$(basename $f .png)
    cosmetic landmarks $f -o DIR/$n.pts --dense DIR/$n.json; done
  python3 scripts/dense-canonical.py DIR > src/dense_mesh/canonical.rs
(the faces used are every DIR/*.json with its .pts; the file header lists them).
Pure Python (no numpy): 2-D similarities as complex numbers.
"""
import glob
import json
import os
import re
import sys

here = os.path.dirname(os.path.abspath(__file__))
src = open(os.path.join(here, "..", "src", "landmarks", "canonical.rs")).read()
canon = [complex(float(a), float(b)) for a, b in re.findall(r"\[([0-9.\-]+), ([0-9.\-]+)\]", src)]
assert len(canon) == 68, len(canon)


def read_pts(path):
    nums = []
    inside = False
    for line in open(path):
        line = line.strip()
        if line == "{":
            inside = True
        elif line == "}":
            inside = False
        elif inside:
            x, y = line.split()[:2]
            nums.append(complex(float(x), float(y)))
    return nums


def similarity(src_pts, dst_pts):
    """z -> a z + b minimising sum |a s + b - d|^2 (Umeyama 1991, in complex form)."""
    n = len(src_pts)
    cs = sum(src_pts) / n
    cd = sum(dst_pts) / n
    num = sum((s - cs).conjugate() * (d - cd) for s, d in zip(src_pts, dst_pts))
    den = sum(abs(s - cs) ** 2 for s in src_pts)
    a = num / den
    return a, cd - a * cs


faces = sorted(glob.glob(os.path.join(sys.argv[1], "*.json")))
acc = [0j] * 468
names = []
for f in faces:
    pts = read_pts(f[:-5] + ".pts")
    mesh = [complex(x, y) for x, y in json.load(open(f))["points"]]
    assert len(pts) == 68 and len(mesh) == 468, f
    a, b = similarity(pts, canon)
    for i, z in enumerate(mesh):
        acc[i] += a * z + b
    names.append(os.path.basename(f)[:-5])
mean = [z / len(faces) for z in acc]

print("//! The canonical dense mesh: MediaPipe Face Mesh's 468 points as the mean of our own")
print("//! detections, in the unit frame of the canonical 68-point face")
print("//! ([`crate::landmarks::canonical::CANONICAL_68`]).")
print("//!")
print("//! Made by `scripts/dense-canonical.py` (its header has the commands) from the")
print("//! detections on these faces of `shared/data/faces/`:")
for k in range(0, len(names), 4):
    print("//! " + ", ".join(names[k : k + 4]) + ("," if k + 4 < len(names) else "."))
print("//! Each face's 468 points are mapped by the similarity that fits its detected 68")
print("//! points onto the canonical 68, then averaged. Not MediaPipe's own canonical model.")
print()
print("pub const CANONICAL_DENSE: [[f32; 2]; 468] = [")
for z in mean:
    print(f"    [{z.real:.6f}, {z.imag:.6f}],")
print("];")
