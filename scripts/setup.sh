#!/usr/bin/env bash
# One-time machine set-up for the tests: the system libraries the studio crates
# (OpenImageIO, OpenColorIO through bindgen) build against. Idempotent; needs root
# (or sudo) only when something is missing. The default build needs only cargo.
set -euo pipefail
packages=(pkg-config libclang-dev libopenimageio-dev libopencolorio-dev openimageio-tools)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: system packages present (${packages[*]})"
  exit 0
fi
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "setup: installing ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
