#!/usr/bin/env bash
# One task of the render array (submit.sh sets the array, CPUs, memory and logs):
# chunk SLURM_ARRAY_TASK_ID of CHUNKS of the frame list. Frames whose output exists are
# left alone (--skip-existing), so a requeued or resubmitted task carries on where the
# killed one stopped; outputs are written atomically, so a killed task leaves no partial
# frame (a temporary file it was writing is removed by the next run of that frame).
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?run as an array task (submit.sh)}"
chunks=${CHUNKS:-${SLURM_ARRAY_TASK_COUNT:?CHUNKS}}
echo "cosmetic render: task ${SLURM_ARRAY_TASK_ID}/${chunks} of job ${SLURM_ARRAY_JOB_ID} on $(hostname)" \
  "(restart ${SLURM_RESTART_COUNT:-0}, ${SLURM_CPUS_PER_TASK:-1} cpu)"
exec "${COSMETIC:-cosmetic}" batch \
  --style "$STYLE" --target "$PLATES" --target-landmarks "$LANDMARKS" -o "$OUTPUT" \
  --frames "$FRAMES" --chunk "$((SLURM_ARRAY_TASK_ID))/$chunks" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --skip-existing "$@"
