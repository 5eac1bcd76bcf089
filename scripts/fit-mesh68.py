#!/usr/bin/env python3
"""Fits the 468 -> 68 table (src/detect/mesh68/table.rs) to dlib's points of
shared/data/faces/ and reports how well it generalises, leave-one-face-out.

Input: for every FACE.png of FACES_DIR with FACE.pts (dlib, 0-based), the mesh written by
`cosmetic landmarks FACE.png --dense MESH_DIR/FACE.json` (a build with --features detect).

Model (per iBUG point i): p_i ~ sum_j w_ij v_j over K candidate mesh vertices with
sum_j w_ij = 1 (an affine combination: the table commutes with any move, turn or scale
of the face). Candidates: the K vertices nearest the point's mean position in an
eye-levelled frame (outer eye corners 33/263 at (-1/2, 0)) over the training faces.
Weights: least squares in units of each face's IOD plus a ridge lambda*|w - e|^2 towards
the nearest vertex alone (e), with the constraint, by the Lagrange (KKT) system. K = 1
is the best single vertex of the 20 nearest (an integer table). K and lambda are chosen,
separately for the jaw (0-16) and the inner 51 points, by leave-one-out over the
training faces. Reported per face, mean distance to dlib's points in % of dlib's IOD:
  seed  the topology-chosen single vertices (SEED_68 in src/detect/mesh68.rs);
  loo   nested leave-one-out (the face left out of candidates, K, lambda and weights);
  ints  the best single-vertex table, leave-one-out;
  fit   the final table (fitted on all faces) on the faces it was fitted to.

  for f in FACES/*.png; do cosmetic landmarks $f --dense MESH/$(basename $f .png).json; done
  python3 scripts/fit-mesh68.py FACES MESH [--write src/detect/mesh68/table.rs]
"""
import json
import math
import os
import re
import sys

KS = [1, 2, 3, 4, 6, 8]
LAMBDAS = [1e-4, 1e-3, 1e-2]
GROUPS = [range(0, 17), range(17, 68)]
EYE_R, EYE_L = range(36, 42), range(42, 48)


def read_pts(path):
    text = open(path).read()
    body = text[text.index("{") + 1:text.index("}")]
    return [tuple(map(float, l.split())) for l in body.strip().splitlines()]


def seed_table(root):
    src = open(os.path.join(root, "src/detect/mesh68.rs")).read()
    body = src[src.index("pub const SEED_68"):]
    body = body[body.index("= [") + 3:body.index("];")]
    body = re.sub(r"//[^\n]*", "", body)
    idx = [int(x) for x in re.findall(r"\d+", body)]
    assert len(idx) == 68
    return [[(j, 1.0)] for j in idx]


def centroid(pts, r):
    return (sum(pts[i][0] for i in r) / len(r), sum(pts[i][1] for i in r) / len(r))


def load(faces, meshes):
    out = []
    for n in sorted(os.listdir(faces)):
        if not n.endswith(".png"):
            continue
        stem = n[:-4]
        pts, mesh = os.path.join(faces, stem + ".pts"), os.path.join(meshes, stem + ".json")
        if not (os.path.isfile(pts) and os.path.isfile(mesh)):
            continue
        truth = read_pts(pts)
        m = [tuple(p) for p in json.load(open(mesh))["points"]]
        a, b = centroid(truth, EYE_R), centroid(truth, EYE_L)
        iod = math.dist(a, b)
        # Eye-levelled frame of the mesh: outer corners 33 -> (-1/2, 0), 263 -> (1/2, 0).
        (ax, ay), (bx, by) = m[33], m[263]
        dx, dy = bx - ax, by - ay
        s = 1.0 / (dx * dx + dy * dy)
        mx, my = (ax + bx) / 2, (ay + by) / 2
        lev = lambda p: (((p[0] - mx) * dx + (p[1] - my) * dy) * s, (-(p[0] - mx) * dy + (p[1] - my) * dx) * s)
        out.append(dict(name=stem, mesh=m, truth=truth, iod=iod,
                        lmesh=[lev(p) for p in m], ltruth=[lev(p) for p in truth]))
    return out


def solve(a, b):
    n = len(b)
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(a[r][c]))
        a[c], a[p] = a[p], a[c]
        b[c], b[p] = b[p], b[c]
        for r in range(c + 1, n):
            f = a[r][c] / a[c][c]
            for k in range(c, n):
                a[r][k] -= f * a[c][k]
            b[r] -= f * b[c]
    x = [0.0] * n
    for r in reversed(range(n)):
        x[r] = (b[r] - sum(a[r][k] * x[k] for k in range(r + 1, n))) / a[r][r]
    return x


_orders = {}


def order(train, i):
    """Mesh vertices by distance from point i's mean levelled position (cached)."""
    key = (tuple(s["name"] for s in train), i)
    if key not in _orders:
        n = len(train)
        px = sum(s["ltruth"][i][0] for s in train) / n
        py = sum(s["ltruth"][i][1] for s in train) / n
        d = []
        for j in range(468):
            mx = sum(s["lmesh"][j][0] for s in train) / n
            my = sum(s["lmesh"][j][1] for s in train) / n
            d.append(((mx - px) ** 2 + (my - py) ** 2, j))
        _orders[key] = [j for _, j in sorted(d)]
    return _orders[key]


def fit_point(train, i, k, lam):
    o = order(train, i)
    if k == 1:
        sse = lambda j: sum(math.dist(s["mesh"][j], s["truth"][i]) ** 2 / s["iod"] ** 2 for s in train)
        return [(min(o[:20], key=sse), 1.0)]
    cand = o[:k]
    a = [[0.0] * (k + 1) for _ in range(k + 1)]
    b = [0.0] * (k + 1)
    for s in train:
        sc = 1.0 / s["iod"]
        for ax in (0, 1):
            row = [s["mesh"][j][ax] * sc for j in cand]
            y = s["truth"][i][ax] * sc
            for r in range(k):
                for c in range(k):
                    a[r][c] += 2 * row[r] * row[c]
                b[r] += 2 * row[r] * y
    for r in range(k):
        a[r][r] += 2 * lam
        a[r][k] = a[k][r] = 1.0
    b[0] += 2 * lam
    b[k] = 1.0
    return list(zip(cand, solve(a, b)))


def apply(row, mesh):
    return (sum(mesh[j][0] * w for j, w in row), sum(mesh[j][1] * w for j, w in row))


def error(s, rows, pts):
    pts = list(pts)
    return sum(math.dist(apply(rows[i], s["mesh"]), s["truth"][i]) for i in pts) / len(pts) / s["iod"]


def choose_hyper(train):
    best = []
    for g in GROUPS:
        cands = []
        for k in KS:
            for lam in (LAMBDAS[:1] if k == 1 else LAMBDAS):
                e = 0.0
                for out in range(len(train)):
                    rest = train[:out] + train[out + 1:]
                    rows = {i: fit_point(rest, i, k, lam) for i in g}
                    e += error(train[out], rows, g)
                cands.append((e, k, lam))
        best.append(min(cands)[1:])
    return best


def fit_table(train, hyper):
    return [fit_point(train, i, *(hyper[0] if i < 17 else hyper[1])) for i in range(68)]


def source(rows, hyper, faces):
    names = ", ".join(f["name"] for f in faces)
    s = ("//! Generated by `scripts/fit-mesh68.py` (its docstring gives the model and how it was\n"
         f"//! checked) from the dlib points of the {len(faces)} faces of `shared/data/faces/` ({names});\n"
         f"//! jaw K = {hyper[0][0]}, lambda = {hyper[0][1]:g}; inner K = {hyper[1][0]}, lambda = {hyper[1][1]:g}.\n"
         "//! Regenerate, do not edit by hand (then `cargo fmt`).\n\n"
         "/// Per iBUG 300-W point (in order): mesh vertices and weights summing to 1.\n"
         "pub const MESH_TO_68: [&[(u16, f32)]; 68] = [\n")
    for i, r in enumerate(rows):
        w = [(j, round(x, 6)) for j, x in r]
        big = max(range(len(w)), key=lambda k: abs(w[k][1]))
        w[big] = (w[big][0], round(1.0 - sum(x for k, (_, x) in enumerate(w) if k != big), 6))
        s += "    &[" + ", ".join(f"({j}, {x:.6})" for j, x in w) + f"], // {i}\n"
    return s + "];\n"


def main():
    args = sys.argv[1:]
    write = None
    if "--write" in args:
        k = args.index("--write")
        write = args[k + 1]
        del args[k:k + 2]
    faces = load(args[0], args[1])
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    seed = seed_table(root)
    hyper = choose_hyper(faces)
    table = fit_table(faces, hyper)
    print(f"{len(faces)} faces; chosen on all: jaw K {hyper[0][0]} lambda {hyper[0][1]:g}, "
          f"inner K {hyper[1][0]} lambda {hyper[1][1]:g}")
    print("mean error in % of dlib IOD (inner 51 / jaw 17)")
    print(f"{'face':<22} {'seed':>13} | {'loo':>13} | {'ints loo':>13} | {'fit':>13} | loo K,lambda jaw; inner")
    sums = [0.0] * 8
    off = [[0.0, 0.0], [0.0, 0.0]]
    for f, s in enumerate(faces):
        train = faces[:f] + faces[f + 1:]
        h = choose_hyper(train)
        loo = fit_table(train, h)
        ints = fit_table(train, [(1, 0.0), (1, 0.0)])
        e = []
        for rows in (seed, loo, ints, table):
            e += [100 * error(s, rows, range(17, 68)), 100 * error(s, rows, range(0, 17))]
        sums = [a + b for a, b in zip(sums, e)]
        for o, rows in zip(off, (seed, loo)):
            for i in range(17, 68):
                p = apply(rows[i], s["mesh"])
                o[0] += (p[0] - s["truth"][i][0]) / 51 / len(faces)
                o[1] += (p[1] - s["truth"][i][1]) / 51 / len(faces)
        print(f"{s['name']:<22} {e[0]:6.2f} {e[1]:6.2f} | {e[2]:6.2f} {e[3]:6.2f} | {e[4]:6.2f} {e[5]:6.2f} | "
              f"{e[6]:6.2f} {e[7]:6.2f} | {h[0][0]},{h[0][1]:g}; {h[1][0]},{h[1][1]:g}", flush=True)
    m = [x / len(faces) for x in sums]
    print(f"{'mean':<22} {m[0]:6.2f} {m[1]:6.2f} | {m[2]:6.2f} {m[3]:6.2f} | {m[4]:6.2f} {m[5]:6.2f} | "
          f"{m[6]:6.2f} {m[7]:6.2f}")
    print(f"mean inner residual (predicted - dlib), px: seed ({off[0][0]:.2f}, {off[0][1]:.2f}), "
          f"loo ({off[1][0]:.2f}, {off[1][1]:.2f})")
    if write:
        open(write, "w").write(source(table, hyper, faces))
        print("wrote", write)


if __name__ == "__main__":
    main()
