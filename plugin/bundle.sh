#!/usr/bin/env bash
# Builds the release plugin and lays out the OFX bundle:
#   $TARGET/ofx/CosmeticTransfer.ofx.bundle/Contents/Info.plist
#   $TARGET/ofx/CosmeticTransfer.ofx.bundle/Contents/Linux-x86-64/CosmeticTransfer.ofx
#   $TARGET/ofx/CosmeticTransfer.ofx.bundle/Contents/Resources/org.cosmetic.CosmeticTransfer.png
# where $TARGET is $CARGO_TARGET_DIR or the workspace's target/. Install by copying
# the bundle into an OFX plugin path (e.g. /usr/OFX/Plugins or $OFX_PLUGIN_PATH).
# FEATURES=detect builds in face detection (landmarks for clips without a file).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
target="${CARGO_TARGET_DIR:-$root/target}"
name=CosmeticTransfer
id=org.cosmetic.CosmeticTransfer

case "$(uname -s)-$(uname -m)" in
  Linux-x86_64) arch=Linux-x86-64; lib=libcosmetic_ofx.so ;;
  Linux-aarch64) arch=Linux-arm64; lib=libcosmetic_ofx.so ;;
  Darwin-*) arch=MacOS; lib=libcosmetic_ofx.dylib ;;
  *) echo "bundle.sh: unsupported platform $(uname -s)-$(uname -m)" >&2; exit 1 ;;
esac

cd "$root"
cargo build --release -p cosmetic-ofx --lib ${FEATURES:+--features "$FEATURES"}
cargo build --release -p cosmetic-ofx --example write_icon

built="$target/release/$lib"
[ -f "$built" ] || { echo "bundle.sh: $built was not built" >&2; exit 1; }

# The host finds the plugin through these two C symbols (nih-plug checks the same).
if command -v nm >/dev/null 2>&1; then
  for sym in OfxGetPlugin OfxGetNumberOfPlugins; do
    nm -D --defined-only "$built" | grep -qw "$sym" || { echo "bundle.sh: $built does not export $sym" >&2; exit 1; }
  done
fi

bundle="$target/ofx/$name.ofx.bundle"
rm -rf "$bundle"
mkdir -p "$bundle/Contents/$arch" "$bundle/Contents/Resources"
cp "$built" "$bundle/Contents/$arch/$name.ofx"
"$target/release/examples/write_icon" "$bundle/Contents/Resources/$id.png"

cat > "$bundle/Contents/Info.plist" <<PLIST
<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE plist PUBLIC "-//Apple//DTD PLIST 1.0//EN" "http://www.apple.com/DTDs/PropertyList-1.0.dtd">
<plist version="1.0">
<dict>
	<key>CFBundleDevelopmentRegion</key>
	<string>English</string>
	<key>CFBundleExecutable</key>
	<string>$name.ofx</string>
	<key>CFBundleIdentifier</key>
	<string>$id</string>
	<key>CFBundleInfoDictionaryVersion</key>
	<string>6.0</string>
	<key>CFBundleName</key>
	<string>$name</string>
	<key>CFBundlePackageType</key>
	<string>BNDL</string>
	<key>CFBundleShortVersionString</key>
	<string>1.0</string>
	<key>CFBundleVersion</key>
	<string>1.0</string>
	<key>CSResourcesFileMapped</key>
	<true/>
</dict>
</plist>
PLIST

echo "$bundle"
