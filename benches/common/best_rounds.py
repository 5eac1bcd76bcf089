"""BEST lines of the benches/*_side_by_side.sh scripts: per pair, the fastest round of
each side (the least disturbed estimate of both on a machine whose speed drifts between
runs) and their ratio.

usage: best_rounds.py LOG [KEY ...]
LOG: one line per round, `NAME|PEER_JSON|RUST_JSON`; each KEY (a field of both JSON
lines, e.g. sad_k) is printed from the last round of the pair (deterministic on both sides).
"""
import json
import sys

best = {}
for line in open(sys.argv[1]):
    name, p, r = line.rstrip("\n").split("|")
    p, r = json.loads(p), json.loads(r)
    bp, br, n, _ = best.get(name, (p["seconds"], r["seconds"], 0, None))
    best[name] = (min(bp, p["seconds"]), min(br, r["seconds"]), n + 1, (p, r))
for name, (p, r, n, (lp, lr)) in best.items():
    extra = "".join("; %s peer %.4g rust %.4g" % (k, lp[k], lr[k]) for k in sys.argv[2:])
    print("BEST %s: peer %.3f s, rust %.3f s, peer/rust %.2fx (fastest of %d rounds each)%s"
          % (name, p, r, p / r, n, extra))
