# Shared set-up of the benches/*_side_by_side.sh peer comparisons; source it after
# setting EXAMPLE (the example binary's name):
#   ROUNDS=${ROUNDS:-2}; EXAMPLE=poisson_npy; . "$(dirname "$0")/common/side_by_side.sh"
# Sets BENCHES (the calling script's folder, absolute), VENV, PEERS, DATA, E (the
# example, absolute), PIN (taskset -c 0 with ONE_CORE=1, which also sets
# RAYON_NUM_THREADS=1), LOG (a temporary file), and cds into PEERS.
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}   # as the peers' bench.py
VENV=${VENV:-$HOME/.venvs/peers}
BENCHES=$(cd "$(dirname "$0")" && pwd)
PEERS=${PEERS:-$(cd "$BENCHES/../.." && pwd)/shared/peers}
DATA=${COSMETIC_PEERS_DATA:-/tmp/peers-data}
E=${E:-${CARGO_TARGET_DIR:-target}/release/examples/$EXAMPLE}
E=$(realpath "$E")
PIN=()
if [ "${ONE_CORE:-0}" = 1 ]; then PIN=(taskset -c 0); export RAYON_NUM_THREADS=1; fi
LOG=$(mktemp)
cd "$PEERS"
