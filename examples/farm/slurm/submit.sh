#!/usr/bin/env bash
# Submits one look over a frame range to Slurm: a job array of CHUNKS tasks (task i runs
# `cosmetic batch --chunk i/CHUNKS`), then a dependent job that runs `cosmetic batch
# --verify` over the whole range once every task has ended. Prints the two job ids.
#
#   STYLE=look.style.exr PLATES='plates/b.####.exr' LANDMARKS='plates/b.####.pts' \
#   OUTPUT='graded/b.####.exr' FRAMES=1001-1240 CHUNKS=24 \
#     bash examples/farm/slurm/submit.sh [extra cosmetic batch flags, e.g. --amount 0.8]
#
# Settings (environment):
#   STYLE, PLATES, LANDMARKS, OUTPUT, FRAMES   as for `cosmetic batch` (--style, --target,
#                          --target-landmarks, -o, --frames); use absolute paths or paths
#                          valid from the submit folder on every node (shared storage)
#   CHUNKS                 array size: the frame list is cut into this many chunks
#   THREADS=1              frames at once in each task (`--jobs`, `--cpus-per-task`)
#   MEM_PER_FRAME_MB=800   peak memory (MiB) of one frame in flight: about 290 bytes per
#                          plate pixel, 620 MiB for 2K, 2.3 GiB for UHD
#                          (examples/farm/README.md "Memory": measured, how to measure)
#   MEM_BASE_MB=200        the process and the style(s) (measured: 72-80 MiB, style 1024)
#   LOGS=logs              per-task logs: LOGS/render-JOB_TASK.log, LOGS/verify-JOB.log
#   COSMETIC=cosmetic      the binary on the nodes
#   PARTITION, ACCOUNT     passed to sbatch when set
#   DEPENDENCY=afterany    afterany: verify runs even when a task failed and lists the
#                          frames to render again; afterok: verify only after success
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
: "${STYLE:?STYLE: the .style.exr file}" "${PLATES:?PLATES: the plate pattern (####)}"
: "${LANDMARKS:?LANDMARKS: the landmark pattern}" "${OUTPUT:?OUTPUT: the output pattern}"
: "${FRAMES:?FRAMES: e.g. 1001-1240}" "${CHUNKS:?CHUNKS: number of array tasks}"
THREADS=${THREADS:-1}
MEM_PER_FRAME_MB=${MEM_PER_FRAME_MB:-800}
MEM_BASE_MB=${MEM_BASE_MB:-200}
LOGS=${LOGS:-logs}
COSMETIC=${COSMETIC:-cosmetic}
DEPENDENCY=${DEPENDENCY:-afterany}
mkdir -p "$LOGS" "$(dirname "$OUTPUT")"

# The memory budget of one task: at most THREADS frames are in memory at once
# (`cosmetic batch --jobs`), plus the fixed part.
mem=$((MEM_BASE_MB + THREADS * MEM_PER_FRAME_MB))
common=()
[[ -n "${PARTITION:-}" ]] && common+=(--partition="$PARTITION")
[[ -n "${ACCOUNT:-}" ]] && common+=(--account="$ACCOUNT")

export STYLE PLATES LANDMARKS OUTPUT FRAMES CHUNKS COSMETIC
render=$(sbatch --parsable "${common[@]}" \
  --job-name=cosmetic-render --array=1-"$CHUNKS" \
  --cpus-per-task="$THREADS" --mem="${mem}M" \
  --output="$LOGS/render-%A_%a.log" --open-mode=append \
  "$here/render.sbatch" "$@")
render=${render%%;*}
verify=$(sbatch --parsable "${common[@]}" \
  --job-name=cosmetic-verify --dependency="$DEPENDENCY:$render" \
  --cpus-per-task="$THREADS" --mem="${mem}M" \
  --output="$LOGS/verify-%j.log" \
  "$here/verify.sbatch" "$@")
verify=${verify%%;*}
echo "render $render (array 1-$CHUNKS, ${THREADS} cpu, ${mem} MB each)"
echo "verify $verify ($DEPENDENCY:$render)"
