#!/bin/sh
# Runs every fuzz target one after the other for SECONDS each (default 600), niced, in
# one process at a time (fuzz/README.md "Running it here"). Crashes, timeouts and OOMs
# do not stop a run (-fork=1 with -ignore_*): each lands in artifacts/<target>/ and the
# run goes on for its full time. Logs: $LOGS/<target>.log (default /tmp/cosmetic-fuzz).
# Usage: fuzz/run_all.sh [SECONDS] [TARGET...]
set -eu
cd "$(dirname "$0")"
secs=${1:-600}
[ $# -gt 0 ] && shift
targets=${*:-"exr_image style_file frames ofx_params pts landmark_json preset"}
logs=${LOGS:-/tmp/cosmetic-fuzz}
target_dir=${FUZZ_TARGET_DIR:-target}
mkdir -p "$logs"
[ -d corpus ] || python3 make_seeds.py
for t in $targets; do
    mkdir -p "corpus/$t" "artifacts/$t"
    echo "$(date -u +%H:%M:%S) $t: ${secs}s" >>"$logs/summary.txt"
    RUSTC_BOOTSTRAP=1 nice -n 19 cargo fuzz run "$t" --target-dir "$target_dir" "corpus/$t" -- \
        -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 -fork=1 \
        -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
        -artifact_prefix="artifacts/$t/" >"$logs/$t.log" 2>&1 || true
    echo "$(date -u +%H:%M:%S) $t done: $(grep -E '^#[0-9]+' "$logs/$t.log" | tail -n 1)" >>"$logs/summary.txt"
done
