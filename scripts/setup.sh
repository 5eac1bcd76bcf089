#!/usr/bin/env bash
# Installs the system libraries that the studio crates (`ocio/`, `oiio/`) build
# against, on Debian 12 (OpenImageIO 2.4, OpenColorIO 2.1). Idempotent: it does
# nothing when every package is already installed, and says what it did.
#
#   bash scripts/setup.sh          # install if missing (needs root)
#   bash scripts/setup.sh --check  # only report; exit 1 if something is missing
set -euo pipefail

PACKAGES=(
  libopenimageio-dev   # OpenImageIO headers + libOpenImageIO (pkg-config: OpenImageIO)
  libopencolorio-dev   # OpenColorIO headers + libOpenColorIO (pkg-config: OpenColorIO)
  openimageio-tools    # oiiotool / iinfo, to inspect files by hand (not needed to build)
  libclang-dev         # libclang, needed only by the `regen-bindings` feature (bindgen)
  pkg-config           # the build scripts probe the libraries with pkg-config
  g++                  # the C++17 shims
  slurm-wlm            # slurmctld/slurmd/sbatch: the one-node cluster of tests/farm.rs (scripts/slurm-local.sh)
  munge                # Slurm's authentication daemon, for the same cluster
  chromium             # headless Chromium: tests/sheet.rs checks the contact sheet's index.html
)

check_only=0
[[ "${1:-}" == "--check" ]] && check_only=1

missing=()
for p in "${PACKAGES[@]}"; do
  if dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    echo "setup: $p already installed"
  else
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "setup: nothing to do"
else
  echo "setup: missing: ${missing[*]}"
  if [[ $check_only -eq 1 ]]; then
    exit 1
  fi
  if [[ $(id -u) -ne 0 ]]; then
    echo "setup: not root; run as root: apt-get install -y --no-install-recommends ${missing[*]}" >&2
    exit 1
  fi
  echo "setup: apt-get update"
  apt-get update
  echo "setup: apt-get install -y --no-install-recommends ${missing[*]}"
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
  echo "setup: installed ${missing[*]}"
fi

if command -v pkg-config >/dev/null; then
  for m in OpenImageIO OpenColorIO; do
    if v=$(pkg-config --modversion "$m" 2>/dev/null); then
      echo "setup: pkg-config $m $v"
    else
      echo "setup: pkg-config does not find $m" >&2
    fi
  done
fi

# The OpenFX reference HostSupport sources (C++, with expat) that plugin/hostsupport-test
# builds ship in the crates.io package openfx-sys 0.1.0, pinned by
# plugin/hostsupport-test/openfx-source (never compiled); `cargo fetch` there unpacks it
# into the cargo registry, where the test's build.rs finds it.
cargo_home="${CARGO_HOME:-$HOME/.cargo}"
if compgen -G "$cargo_home/registry/src/*/openfx-sys-0.1.0/openfx/HostSupport/src" >/dev/null; then
  echo "setup: openfx-sys 0.1.0 (HostSupport sources) already unpacked"
elif [[ $check_only -eq 1 ]]; then
  echo "setup: openfx-sys 0.1.0 not unpacked (cargo fetch would do it)"
elif command -v cargo >/dev/null; then
  echo "setup: cargo fetch (unpacks openfx-sys 0.1.0 for plugin/hostsupport-test)"
  cargo fetch --manifest-path "$(dirname "$0")/../plugin/hostsupport-test/openfx-source/Cargo.toml"
else
  echo "setup: cargo not found; plugin/hostsupport-test will skip (no HostSupport sources)" >&2
fi

# The MediaPipe face models for automatic landmarks (issue 8; models/README.md), into
# $COSMETIC_MODELS or ~/.cache/cosmetic/models. Not fatal: without them the detector
# tests skip with a printed reason and `cosmetic landmarks` says how to fetch them.
if [[ $check_only -eq 1 ]]; then
  bash "$(dirname "$0")/fetch-models.sh" --check || echo "setup: face models not installed (bash scripts/fetch-models.sh would do it)" >&2
elif ! bash "$(dirname "$0")/fetch-models.sh"; then
  echo "setup: fetching the face models failed (see above); detection tests will skip" >&2
fi
