#!/usr/bin/env bash
# Regenerates the committed bindgen output of the studio crates from their shim
# headers: ocio/src/sys.rs from ocio/shim/cosmetic_ocio.h and oiio/src/sys.rs from
# oiio/shim/cosmetic_oiio.h. Needs libclang (apt: libclang-dev) and the C libraries.
#
#   bash scripts/regen-bindings.sh            # regenerate both
#   bash scripts/regen-bindings.sh ocio       # one crate
# Then review `git diff */src/sys.rs` and commit. `cargo test -p cosmetic-ocio
# --features regen-bindings` (same for oiio) fails while the committed file is stale.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-$PWD/target}"
crates=("${@:-ocio oiio}")
for c in ${crates[@]}; do
  cargo build -p "cosmetic-$c" --features regen-bindings
  out=$(ls -t "$target"/debug/build/cosmetic-"$c"-*/out/sys.rs | head -1)
  cp "$out" "$c/src/sys.rs"
  echo "regen-bindings: $out -> $c/src/sys.rs"
done
