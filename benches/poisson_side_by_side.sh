#!/bin/bash
# Side-by-side runs of the peers' poisson.py (pyamg on the disk mask, the exact scipy DCT
# `screened` solve on the whole image) and the Rust solver (examples/poisson_npy.rs) on
# the same gen_data.py inputs, back to back so that both see the same machine load.
# Prints every run's JSON line, then one ratio line per pair: peer s / Rust s, both
# residuals, and both sides' max |x − exact| (exact = x_spsolve.npy / x_screened.npy);
# at the end one BEST line per pair: the fastest round of each side and their ratio.
#
#   VENV=$HOME/.venvs/peers; PEERS=../shared/peers   (defaults below)
#   "$VENV"/bin/python "$PEERS"/gen_data.py --sizes 1024x1024,2048x2048,2160x4096
#   (exact references: poisson.py --method spsolve ... --out DIR/x_spsolve.npy,
#    and --method screened ... --out DIR/x_screened.npy)
#   cargo build --release --example poisson_npy
#   ROUNDS=2 benches/poisson_side_by_side.sh 1024x1024 2048x2048 2160x4096
#
# ONE_CORE=1 runs both sides pinned to CPU 0 (`taskset -c 0`, RAYON_NUM_THREADS=1):
# single-core times, which a shared machine disturbs less than two-thread wall times
# (the peers' scipy.fft still starts two workers, on the one core).
set -eu
ROUNDS=${ROUNDS:-2}
EXAMPLE=poisson_npy
. "$(dirname "$0")/common/side_by_side.sh"
# ratio NAME PEER_JSON RUST_JSON: one line from the two JSON lines.
ratio() {
  "$VENV"/bin/python -c '
import json, sys
p, r = json.loads(sys.argv[2]), json.loads(sys.argv[3])
res = r.get("rel_residual_formula") or r["rel_residual"]
print("RATIO %s: peer %.3f s, rust %.3f s (cpu %.3f s), peer/rust %.1fx; rel. residual peer %.2e rust %s; max vs exact peer %s rust %s"
      % (sys.argv[1], p["seconds"], r["seconds"], r["cpu_seconds_per_run"], p["seconds"] / r["seconds"],
         p["rel_residual"], max(map(float, res)), p.get("max_vs_ref", "-"), r.get("max_vs_ref", "-")))
' "$@"
}
for s in "$@"; do
  d=$DATA/poisson/$s
  ref=$d/x_spsolve.npy; [ -f "$ref" ] || ref=$d/x_pyamg.npy
  refopt=(); [ -f "$ref" ] && refopt=(--ref "$ref")
  scr=(); [ -f "$d/x_screened.npy" ] && scr=(--ref "$d/x_screened.npy")
  for r in $(seq "$ROUNDS"); do
    echo "# $s round $r load $(cut -d' ' -f1-3 /proc/loadavg)${PIN:+ one core}"
    p=$("${PIN[@]}" "$VENV"/bin/python poisson.py --method pyamg --g "$d/g.npy" --b "$d/b.npy" --mask "$d/mask.npy" "${refopt[@]}" | tail -1)
    o=$("${PIN[@]}" "$E" --g "$d/g.npy" --b "$d/b.npy" --mask "$d/mask.npy" "${refopt[@]}" --repeat 3)
    echo "$p"; echo "$o"; ratio "dirichlet/$s vs pyamg" "$p" "$o"
    echo "dirichlet/$s vs pyamg|$p|$o" >> "$LOG"
    p=$("${PIN[@]}" "$VENV"/bin/python poisson.py --method screened --g "$d/g.npy" --b "$d/b.npy" --lam 0.05 | tail -1)
    o=$("${PIN[@]}" "$E" --g "$d/g.npy" --b "$d/b.npy" --full --lam 0.05 "${scr[@]}" --repeat 3)
    echo "$p"; echo "$o"; ratio "screened/$s vs scipy DCT" "$p" "$o"
    echo "screened/$s vs scipy DCT|$p|$o" >> "$LOG"
  done
done
"$VENV"/bin/python "$BENCHES"/common/best_rounds.py "$LOG"
rm -f "$LOG"
