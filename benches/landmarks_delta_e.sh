#!/usr/bin/env bash
# Issue 8 quality item: on every case of ../shared/data/synthetic/, `transfer` with the
# detected landmarks against `transfer` with the given ones (A.pts, B.pts), both scored
# by `cosmetic compare --case` (mean ΔE2000 over the face against truth.exr). Goal:
# detected ≤ given + 0.3 per case. Each case runs with its own parameters (case.json
# "params", as scripts/eval_cases.sh: the truth was made with them); PARAMS=default runs
# every case on the built-in defaults instead. The `dense` column is `transfer --mesh
# dense` (the detected 468-point meshes drive the warp). Outputs in SCRATCH (deleted unless KEEP=1).
#
#   benches/landmarks_delta_e.sh [SCRATCH]     (default /tmp/cosmetic-landmarks-de)
#   PROFILE=test benches/landmarks_delta_e.sh  (reuse the test build instead of release)
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=../scripts/case-flags.sh
source scripts/case-flags.sh
S=${1:-/tmp/cosmetic-landmarks-de}
PROFILE=${PROFILE:-release}
cargo build --profile "$PROFILE" --features detect --bin cosmetic
dir=$PROFILE; [[ $PROFILE == test || $PROFILE == dev ]] && dir=debug
C=${CARGO_TARGET_DIR:-target}/$dir/cosmetic
CASES=${CASES:-../shared/data/synthetic}
[[ -d $CASES ]] || { echo "skipped: $CASES is absent"; exit 0; }
mkdir -p "$S"
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "parameters: ${PARAMS:-case}"
if [[ ${PARAMS:-case} == case ]] && ! command -v jq >/dev/null; then
  echo "jq is needed to read case.json (or PARAMS=default)" >&2
  exit 2
fi
printf '%-24s %9s %9s %9s %7s %7s\n' case given detected dense det-giv den-giv
for d in "$CASES"/c*; do
  n=$(basename "$d")
  flags=()
  if [[ ${PARAMS:-case} == case ]]; then
    mapfile -t flags < <(case_flags "$d/case.json")
  fi
  "$C" transfer --before "$d/A.exr" --after "$d/Astar.exr" --target "$d/B.exr" "${flags[@]}" \
    --before-landmarks "$d/A.pts" --target-landmarks "$d/B.pts" -o "$S/$n.given.exr" 2>/dev/null
  "$C" transfer --before "$d/A.exr" --after "$d/Astar.exr" --target "$d/B.exr" "${flags[@]}" \
    -o "$S/$n.detected.exr" 2>/dev/null
  "$C" transfer --before "$d/A.exr" --after "$d/Astar.exr" --target "$d/B.exr" "${flags[@]}" \
    --mesh dense -o "$S/$n.dense.exr" 2>/dev/null
  g=$("$C" compare "$S/$n.given.exr" --case "$d" | sed -n 's/.*"face_mean": \([0-9.]*\).*/\1/p')
  t=$("$C" compare "$S/$n.detected.exr" --case "$d" | sed -n 's/.*"face_mean": \([0-9.]*\).*/\1/p')
  e=$("$C" compare "$S/$n.dense.exr" --case "$d" | sed -n 's/.*"face_mean": \([0-9.]*\).*/\1/p')
  awk -v n="$n" -v g="$g" -v t="$t" -v e="$e" \
    'BEGIN { printf "%-24s %9s %9s %9s %+7.3f %+7.3f\n", n, g, t, e, t - g, e - g }'
done
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
[[ ${KEEP:-0} == 1 ]] || rm -rf "$S"
