#!/bin/bash
# Side-by-side runs of the peers' matting.py (pymatting closed-form, `cf`) and our
# closed-form matting (examples/matting_npy.rs) on the same gen_data.py inputs
# (DATA/matting/N/{image,trimap,alpha}.npy: a wobbly soft disk over noise, exact α),
# alternating within each round so that both see the same machine load. Each round runs
# the peer, ours with our default ε (1e-7 of the normalised colour), and ours with
# `--peer-eps` (pymatting's ε = 1e-7 on the raw colours, i.e. the peer's system). Prints
# every run's JSON line, then one RATIO line per pair: seconds each, peer/rust, SAD/1000
# each (vs the exact α) and max |α_rust − α_peer|; at the end one BEST line per pair:
# the fastest round of each side and their ratio (benches/common/best_rounds.py).
#
#   VENV=$HOME/.venvs/peers; PEERS=../shared/peers   (defaults below)
#   "$VENV"/bin/python "$PEERS"/gen_data.py          (writes DATA/matting/512 and /1024)
#   cargo build --release --example matting_npy
#   ROUNDS=3 benches/matting_side_by_side.sh 512 1024
#
# Both sides time the α solve only (no I/O; the peer after its warm-up call on a 64²
# crop, ours one run). ONE_CORE=1 runs both pinned to CPU 0 (`taskset -c 0`,
# RAYON_NUM_THREADS=1): pymatting's Laplacian, ichol and CG are single-threaded, ours
# runs the assembly and the matrix–vector product on rayon's threads.
set -eu
ROUNDS=${ROUNDS:-3}
EXAMPLE=matting_npy
. "$(dirname "$0")/common/side_by_side.sh"
OUT=$(mktemp -d)
# ratio NAME PEER_JSON OURS_JSON PEER_ALPHA OURS_ALPHA: one line from the two runs.
ratio() {
  "$VENV"/bin/python -c '
import json, sys
import numpy as np
p, r = json.loads(sys.argv[2]), json.loads(sys.argv[3])
d = float(np.abs(np.load(sys.argv[4]).astype(np.float64) - np.load(sys.argv[5])).max())
print("RATIO %s: peer %.3f s, rust %.3f s, peer/rust %.2fx; SAD/1000 peer %.4f rust %.4f (%+.1f %%); max |a_rust - a_peer| %.2e"
      % (sys.argv[1], p["seconds"], r["seconds"], p["seconds"] / r["seconds"], p["sad_k"], r["sad_k"],
         100 * (r["sad_k"] / p["sad_k"] - 1), d))
' "$@"
}
for n in "$@"; do
  d=$DATA/matting/$n
  io=(--image "$d/image.npy" --trimap "$d/trimap.npy" --gt "$d/alpha.npy")
  for r in $(seq "$ROUNDS"); do
    echo "# $n round $r load $(cut -d' ' -f1-3 /proc/loadavg)${PIN:+ one core}"
    p=$("${PIN[@]}" "$VENV"/bin/python matting.py --method cf "${io[@]}" --out "$OUT/peer.npy" | tail -1)
    o=$("${PIN[@]}" "$E" "${io[@]}" --out "$OUT/ours.npy")
    q=$("${PIN[@]}" "$E" "${io[@]}" --peer-eps --out "$OUT/ours_peer_eps.npy")
    echo "$p"; echo "$o"; echo "$q"
    ratio "cf/$n (our eps)" "$p" "$o" "$OUT/peer.npy" "$OUT/ours.npy"
    ratio "cf/$n (peer eps)" "$p" "$q" "$OUT/peer.npy" "$OUT/ours_peer_eps.npy"
    echo "cf/$n (our eps)|$p|$o" >> "$LOG"
    echo "cf/$n (peer eps)|$p|$q" >> "$LOG"
  done
done
"$VENV"/bin/python "$BENCHES"/common/best_rounds.py "$LOG" sad_k
rm -rf "$LOG" "$OUT"
