#!/bin/bash
# Side-by-side runs of the peers' poisson.py (pyamg, screened DCT) and the Rust solver
# (examples/poisson_npy.rs) on the same gen_data.py inputs, interleaved so that both see
# the same machine load. Prints one JSON line per run.
#
#   VENV=$HOME/.venvs/peers; PEERS=../shared/peers   (defaults below)
#   "$VENV"/bin/python "$PEERS"/gen_data.py --sizes 1024x1024,2048x2048,2160x4096
#   (optional exact reference: poisson.py --method spsolve ... --out DIR/x_spsolve.npy,
#    and --method screened ... --out DIR/x_screened.npy)
#   cargo build --release --example poisson_npy
#   ROUNDS=2 benches/poisson_side_by_side.sh 1024x1024 2048x2048 2160x4096
set -eu
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}   # as the peers' bench.py
VENV=${VENV:-$HOME/.venvs/peers}
PEERS=${PEERS:-/work/shared/peers}
DATA=${COSMETIC_PEERS_DATA:-/tmp/peers-data}
E=${E:-${CARGO_TARGET_DIR:-target}/release/examples/poisson_npy}
ROUNDS=${ROUNDS:-2}
cd "$PEERS"
for s in "$@"; do
  d=$DATA/poisson/$s
  ref=$d/x_spsolve.npy; [ -f "$ref" ] || ref=$d/x_pyamg.npy
  refopt=(); [ -f "$ref" ] && refopt=(--ref "$ref")
  scr=(); [ -f "$d/x_screened.npy" ] && scr=(--ref "$d/x_screened.npy")
  for r in $(seq "$ROUNDS"); do
    echo "# $s round $r load $(cut -d' ' -f1 /proc/loadavg)"
    "$VENV"/bin/python poisson.py --method pyamg --g "$d/g.npy" --b "$d/b.npy" --mask "$d/mask.npy" | tail -1
    "$E" --g "$d/g.npy" --b "$d/b.npy" --mask "$d/mask.npy" "${refopt[@]}" --repeat 3
    "$VENV"/bin/python poisson.py --method screened --g "$d/g.npy" --b "$d/b.npy" --mask "$d/mask.npy" --lam 0.05 | tail -1
    "$E" --g "$d/g.npy" --b "$d/b.npy" --full --lam 0.05 "${scr[@]}" --repeat 3
  done
done
