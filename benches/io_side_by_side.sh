#!/bin/bash
# EXR speed side by side (issue 4 "Speed"): one read + one write of a 4096x2160 RGBA
# EXR (half and float; none, zip, piz) as a whole process, through
#   oiiotool   `oiiotool IN -o OUT` (OpenImageIO's own tool: same library as ours)
#   oiio       our OpenImageIO path   (io_bench roundtrip oiio IN OUT)
#   native     our exr-crate path     (io_bench roundtrip native IN OUT)
# run back to back per file, ROUNDS times, with /usr/bin/time (wall, user+sys CPU, peak
# RSS) and the 1-minute load average. Then the in-process split (read vs write) and the
# start-up cost of `cosmetic --help` with OIIO loaded vs not.
#
#   cargo build --release --features studio --example io_bench --bin cosmetic
#   ROUNDS=3 benches/io_side_by_side.sh [DIR]        # DIR default /tmp/io-bench (~600 MB)
set -eu
T=${CARGO_TARGET_DIR:-target}/release
E=$T/examples/io_bench
DIR=${1:-/tmp/io-bench}
ROUNDS=${ROUNDS:-3}
[ -f "$DIR/float_piz.exr" ] || "$E" make "$DIR"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| file | tool | wall s | CPU s | RSS MB | load1 |"
echo "|---|---|---|---|---|---|"
for f in half_none half_zip half_piz float_none float_zip float_piz; do
  for r in $(seq "$ROUNDS"); do
    for tool in oiiotool oiio native; do
      case $tool in
        oiiotool) cmd=(oiiotool "$DIR/$f.exr" -o "$out/$f.exr") ;;
        *) cmd=("$E" roundtrip "$tool" "$DIR/$f.exr" "$out/$f.exr") ;;
      esac
      l=$(cut -d' ' -f1 /proc/loadavg)
      m=$(/usr/bin/time -f "%e %U %S %M" "${cmd[@]}" 2>&1 >/dev/null | tail -1)
      read -r wall user sys rss <<<"$m"
      echo "| $f | $tool | $wall | $(echo "$user + $sys" | bc) | $((rss / 1024)) | $l |"
      rm -f "$out/$f.exr"
    done
  done
done
echo
"$E" split "$DIR" "$ROUNDS"
echo
echo "| process | wall s | CPU s | RSS MB | load1 |"
echo "|---|---|---|---|---|"
for r in $(seq "$ROUNDS"); do
  for cmd in "$T/cosmetic --help" "$T/cosmetic --version"; do
    l=$(cut -d' ' -f1 /proc/loadavg)
    read -r wall user sys rss <<<"$(/usr/bin/time -f "%e %U %S %M" $cmd 2>&1 >/dev/null | tail -1)"
    echo "| $cmd | $wall | $(echo "$user + $sys" | bc) | $((rss / 1024)) | $l |"
  done
done
