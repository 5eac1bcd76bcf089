#!/bin/bash
# Whole `cosmetic transfer` of a 1024² float-EXR face pair (issue 2 "Speed": under 1 s
# wall on this 2-core machine; issue 3 "Speed": every stage on, under 3 s), as a whole
# process: ROUNDS runs with `--timings` under /usr/bin/time, each with the 1-minute load
# average. Prints, per binary, the best and median wall, the CPU (user + sys) of the
# best run, its ratio to the target, and the per-stage split of the best run.
#
#   benches/transfer_speed.sh                       # default stages, target 1 s
#   STAGES=all benches/transfer_speed.sh            # + hair matting, B's features taken
#                                                   #   out and put back, texture 0.5 (the
#                                                   #   Eq. 2 solve): target 3 s
#   BASE=/path/to/old/cosmetic benches/transfer_speed.sh   # old and new run in turns;
#                                                   #   also prints old/new wall ratio
#
# Environment: COSMETIC (binary; default $CARGO_TARGET_DIR/release/cosmetic or
# target/release/cosmetic), BASE (a second binary to compare), ROUNDS (default 5),
# BENCH (folder with a.exr astar.exr b.exr a.pts b.pts; default /tmp/bench, made with
# `cargo run --release --example make_bench_pair -- DIR 1024` when missing), EXTRA
# (more transfer flags, e.g. "--compression none").
set -eu
here="$(cd "$(dirname "$0")/.." && pwd)"
new="${COSMETIC:-${CARGO_TARGET_DIR:-$here/target}/release/cosmetic}"
base="${BASE:-}"
rounds="${ROUNDS:-5}"
bench="${BENCH:-/tmp/bench}"
[ -x "$new" ] || { echo "no binary at $new: cargo build --release (or set COSMETIC)" >&2; exit 2; }
if [ ! -f "$bench/b.pts" ]; then
  (cd "$here" && cargo run --release --example make_bench_pair -- "$bench" 1024)
fi
case "${STAGES:-default}" in
  default) stages=(); target=1.0 ;;
  all) stages=(--hair auto --features auto --specular auto --match-exposure auto --keep-features 0.5 --texture 0.5); target=3.0 ;;
  *) echo "STAGES is default or all" >&2; exit 2 ;;
esac
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
bins=("$new")
[ -n "$base" ] && bins=("$base" "$new")
# shellcheck disable=SC2086
run() { # binary tag round
  local l
  l=$(cut -d' ' -f1 /proc/loadavg)
  /usr/bin/time -f "%e %U %S" -o "$out/$2.$3.time" "$1" --timings transfer \
    --before "$bench/a.exr" --after "$bench/astar.exr" --target "$bench/b.exr" \
    --before-landmarks "$bench/a.pts" --target-landmarks "$bench/b.pts" \
    -o "$out/$2.exr" "${stages[@]}" ${EXTRA:-} 2>"$out/$2.$3.log" >/dev/null \
    || { cat "$out/$2.$3.log" >&2; exit 1; }
  echo "$l" >"$out/$2.$3.load"
}
for r in $(seq "$rounds"); do
  for i in "${!bins[@]}"; do run "${bins[$i]}" "b$i" "$r"; done
done
echo "uptime: $(uptime)"
declare -A best
for i in "${!bins[@]}"; do
  tag="b$i"
  walls=$(for r in $(seq "$rounds"); do cut -d' ' -f1 "$out/$tag.$r.time"; done | sort -g)
  median=$(echo "$walls" | sed -n "$(( (rounds + 1) / 2 ))p")
  b=1
  for r in $(seq "$rounds"); do
    if awk -v a="$(cut -d' ' -f1 "$out/$tag.$r.time")" -v c="$(cut -d' ' -f1 "$out/$tag.$b.time")" \
      'BEGIN { exit !(a < c) }'; then b=$r; fi
  done
  read -r wall user sys <"$out/$tag.$b.time"
  best[$i]=$wall
  loads=$(for r in $(seq "$rounds"); do cat "$out/$tag.$r.load"; done | tr '\n' ' ')
  echo
  echo "== ${bins[$i]} (stages: ${STAGES:-default}${EXTRA:+; $EXTRA})"
  echo "best wall ${wall} s (target ${target} s: $(awk -v w="$wall" -v t="$target" 'BEGIN { printf "%.2f", w / t }')x of it)," \
    "CPU $(awk -v u="$user" -v s="$sys" 'BEGIN { printf "%.2f", u + s }') s (user $user, sys $sys)," \
    "median wall $median s over $rounds runs; load1 per run: $loads"
  grep -v "^cosmetic:" "$out/$tag.$b.log"
done
if [ -n "$base" ]; then
  echo
  echo "old/new best wall: $(awk -v a="${best[0]}" -v b="${best[1]}" 'BEGIN { printf "%.2f", a / b }')x"
fi
