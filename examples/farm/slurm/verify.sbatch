#!/usr/bin/env bash
# The last step (submit.sh makes it depend on the render array): every frame of the
# range present, readable and carrying this look's provenance, or exit ≠ 0 with the
# frames to render again in the log.
set -euo pipefail
echo "cosmetic verify: frames $FRAMES (job ${SLURM_JOB_ID:-?}) on $(hostname)"
exec "${COSMETIC:-cosmetic}" batch --verify \
  --style "$STYLE" --target "$PLATES" --target-landmarks "$LANDMARKS" -o "$OUTPUT" \
  --frames "$FRAMES" --jobs "${SLURM_CPUS_PER_TASK:-1}" "$@"
