#!/usr/bin/env bash
# Runs every synthetic case with its own parameters (case.json "params") and scores the
# result with `cosmetic compare --case` (the same statistics as shared/tools/evaluate.py).
#
#   scripts/eval_cases.sh [extra transfer flags...]       e.g. --specular off, --features auto
#
# Environment: COSMETIC (binary; default $CARGO_TARGET_DIR/release/cosmetic or
# target/release/cosmetic), SYNTH (cases; default ../shared/data/synthetic beside the
# repository, else /work/shared/data/synthetic), OUT (scratch folder; default a temp dir).
# Prints one line per case: face mean ΔE00, leak spots (A's moles on B), B's mole spots,
# A's and B's highlight spots, and "B unchanged" face mean; "-" where a case has no spots.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bin="${COSMETIC:-${CARGO_TARGET_DIR:-$here/target}/release/cosmetic}"
synth="${SYNTH:-}"
if [ -z "$synth" ]; then
  for d in "$here/../shared/data/synthetic" /work/shared/data/synthetic; do
    if [ -d "$d" ]; then synth="$d"; break; fi
  done
fi
[ -x "$bin" ] || { echo "no binary at $bin: cargo build --release (or set COSMETIC)" >&2; exit 2; }
[ -d "$synth" ] || { echo "no synthetic cases found: set SYNTH=DIR" >&2; exit 2; }
command -v jq >/dev/null || { echo "jq is needed to read case.json" >&2; exit 2; }
# shellcheck source=case-flags.sh
source "$here/scripts/case-flags.sh"
out="${OUT:-$(mktemp -d)}"
mkdir -p "$out"

printf '%-24s %6s %6s %6s %6s %6s %6s\n' case face leak bmole aspec bspec B
for dir in "$synth"/c*/; do
  dir="${dir%/}"
  name="$(basename "$dir")"
  [ -f "$dir/case.json" ] || continue
  # case.json params → transfer flags (amount, texture, lips_cover, keep_features, ...).
  mapfile -t flags < <(case_flags "$dir/case.json")
  "$bin" transfer --before "$dir/A.exr" --after "$dir/Astar.exr" --target "$dir/B.exr" \
    --before-landmarks "$dir/A.pts" --target-landmarks "$dir/B.pts" \
    -o "$out/$name.exr" "${flags[@]}" "$@" >/dev/null 2>"$out/$name.log" \
    || { cat "$out/$name.log" >&2; exit 1; }
  json="$("$bin" compare "$out/$name.exr" --case "$dir")"
  pick() { jq -r "if has(\"$1\") then (.$1 | tostring) else \"-\" end" <<<"$json"; }
  printf '%-24s %6s %6s %6s %6s %6s %6s\n' "$name" "$(pick face_mean)" "$(pick leak_mean)" \
    "$(pick bmole_mean)" "$(pick aspec_mean)" "$(pick bspec_mean)" "$(pick untouched_face_mean)"
done
[ -n "${OUT:-}" ] || rm -rf "$out"
