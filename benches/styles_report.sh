#!/usr/bin/env bash
# Issue 5 speed report (README "Performance"): side by side in one run,
#  1. `style apply` on a 4096x2160 half-float EXR plate (read + transfer + write) against
#     `style apply --amount 0` on the same plate (γ = 0 short-circuits to read + write: the
#     same I/O path, style file included); target ratio <= 2;
#  2. `batch` over 48 frames of 1920x1080 at --jobs 1 and --jobs 2: frames/s, scaling
#     (target >= 1.8);
#  3. `sheet` with 24 styles (1024 px) on a 1024² face (target < 10 s).
# Wall and user CPU from /usr/bin/time, load average before each step. Plates are made by
# the project's own examples (make_bench_pair, make_bench_plate) in SCRATCH, deleted at
# the end (KEEP=1 keeps them).
#
#   benches/styles_report.sh [SCRATCH]      (default /tmp/cosmetic-styles-bench)
#   ONLY="apply batch sheet" REPS=2 benches/styles_report.sh
set -euo pipefail
cd "$(dirname "$0")/.."
S=${1:-/tmp/cosmetic-styles-bench}
ONLY=${ONLY:-apply batch sheet}
REPS=${REPS:-2}
cargo build --release --bin cosmetic --example make_bench_pair --example make_bench_plate
BIN=${CARGO_TARGET_DIR:-target}/release
C=$BIN/cosmetic
mkdir -p "$S/out"
[[ -f $S/pair/b.exr ]] || "$BIN/examples/make_bench_pair" "$S/pair" 1024
[[ -f $S/look.style.exr ]] || "$C" style extract --before "$S/pair/a.exr" --after "$S/pair/astar.exr" \
  --before-landmarks "$S/pair/a.pts" -o "$S/look.style.exr"

# One timed command: prints LABEL, wall and user+sys CPU seconds, peak RSS, load average.
t() {
  local label=$1; shift
  local load; load=$(cut -d' ' -f1-3 /proc/loadavg)
  /usr/bin/time -f "%e %U %S %M" -o "$S/time.txt" "$@" 2>"$S/stderr.txt" >/dev/null || {
    cat "$S/stderr.txt" >&2; exit 1; }
  read -r wall user sys rss <"$S/time.txt"
  printf '%-28s wall %7.2f s  cpu %7.2f s  peak RSS %6d MiB  (load %s)\n' "$label" "$wall" \
    "$(echo "$user + $sys" | bc)" $((rss / 1024)) "$load"
  echo "$wall" >"$S/last_wall"
}
ratio() { echo "scale=2; $1 / $2" | bc; }

if [[ $ONLY == *apply* ]]; then
  [[ -f $S/4k/plate.1001.exr ]] || "$BIN/examples/make_bench_plate" "$S/4k" 4096 2160 1
  echo "== style apply, 4096x2160 half EXR (ZIP), 1024 px style"
  for r in $(seq "$REPS"); do
    args=(style apply --style "$S/look.style.exr" --target "$S/4k/plate.1001.exr"
          --target-landmarks "$S/4k/plate.1001.pts" --half)
    t "read+write (--amount 0)" "$C" "${args[@]}" -o "$S/out/io.exr" --amount 0; io=$(cat "$S/last_wall")
    t "read+transfer+write" "$C" "${args[@]}" -o "$S/out/apply.exr"; full=$(cat "$S/last_wall")
    echo "   ratio (wall) $(ratio "$full" "$io")"
  done
fi

if [[ $ONLY == *batch* ]]; then
  [[ -f $S/hd/plate.1048.exr ]] || "$BIN/examples/make_bench_plate" "$S/hd" 1920 1080 48
  echo "== batch, 48 frames of 1920x1080 half EXR"
  for r in $(seq "$REPS"); do
    for j in 1 2; do
      rm -rf "$S/out/b$j"; mkdir -p "$S/out/b$j"
      t "batch --jobs $j" "$C" batch --style "$S/look.style.exr" --target "$S/hd/plate.####.exr" \
        --target-landmarks "$S/hd/plate.####.pts" --frames 1001-1048 -o "$S/out/b$j/b.####.exr" --half --jobs $j
      eval "w$j=$(cat "$S/last_wall")"
      echo "   $(echo "scale=2; 48 / $(cat "$S/last_wall")" | bc) frames/s"
    done
    echo "   scaling 1 -> 2 threads (wall) $(ratio "$w1" "$w2")"
  done
fi

if [[ $ONLY == *sheet* ]]; then
  echo "== sheet, 24 styles (1024 px) on a 1024² face"
  mkdir -p "$S/looks"
  for i in $(seq -w 1 24); do ln -sf ../look.style.exr "$S/looks/look$i.style.exr"; done
  for r in $(seq "$REPS"); do
    rm -rf "$S/out/sheet"; mkdir -p "$S/out/sheet"
    t "sheet (24 styles)" "$C" sheet --styles "$S/looks" --target "$S/pair/b.exr" \
      --target-landmarks "$S/pair/b.pts" -o "$S/out/sheet/sheet.png"
  done
fi

[[ ${KEEP:-0} == 1 ]] || rm -rf "$S"
