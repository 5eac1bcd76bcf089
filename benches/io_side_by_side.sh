#!/bin/bash
# EXR speed side by side (issue 4 "Speed"): one read + one write of a 4096x2160 RGBA
# EXR (half and float; none, zip, piz) as a whole process, through
#   oiiotool   `oiiotool IN -o OUT` (OpenImageIO's own tool: same library as ours)
#   oiio       our OpenImageIO path   (io_bench roundtrip oiio IN OUT)
#   native     our exr-crate path     (io_bench roundtrip native IN OUT)
# run back to back per file, ROUNDS times, with /usr/bin/time (wall, user+sys CPU, peak
# RSS) and the 1-minute load average; then the RATIOS (best of ROUNDS, ours / oiiotool:
# the issue's target is oiio / oiiotool <= 1.1) and the OCIO conversion of a 4096x2160
# frame against its 150 ms target. With FULL=1 also the in-process split (read vs write,
# both backends) and the start-up cost of `cosmetic --help` / `--version`.
#
#   cargo build --release --features studio --example io_bench --bin cosmetic
#   ROUNDS=3 benches/io_side_by_side.sh [DIR]        # DIR default /tmp/io-bench (~440 MB)
set -eu
T=${CARGO_TARGET_DIR:-target}/release
E=$T/examples/io_bench
DIR=${1:-/tmp/io-bench}
ROUNDS=${ROUNDS:-3}
FILES="half_none half_zip half_piz float_none float_zip float_piz"
[ -f "$DIR/float_piz.exr" ] || "$E" make "$DIR"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
declare -A wall cpu
echo "uptime: $(uptime)"
echo "| file | tool | wall s | CPU s | RSS MB | load1 |"
echo "|---|---|---|---|---|---|"
for f in $FILES; do
  for r in $(seq "$ROUNDS"); do
    for tool in oiiotool oiio native; do
      case $tool in
        oiiotool) cmd=(oiiotool "$DIR/$f.exr" -o "$out/$f.exr") ;;
        *) cmd=("$E" roundtrip "$tool" "$DIR/$f.exr" "$out/$f.exr") ;;
      esac
      l=$(cut -d' ' -f1 /proc/loadavg)
      m=$(/usr/bin/time -f "%e %U %S %M" "${cmd[@]}" 2>&1 >/dev/null | tail -1)
      read -r w user sys rss <<<"$m"
      c=$(echo "$user + $sys" | bc)
      echo "| $f | $tool | $w | $c | $((rss / 1024)) | $l |"
      k="$f/$tool"
      if [ -z "${wall[$k]:-}" ] || [ "$(echo "$w < ${wall[$k]}" | bc)" = 1 ]; then wall[$k]=$w; fi
      if [ -z "${cpu[$k]:-}" ] || [ "$(echo "$c < ${cpu[$k]}" | bc)" = 1 ]; then cpu[$k]=$c; fi
      rm -f "$out/$f.exr"
    done
  done
done
ratio() { echo "scale=3; $1 / $2" | bc; }
echo
echo "RATIOS (best of $ROUNDS; target oiio / oiiotool <= 1.1), load1 now $(cut -d' ' -f1 /proc/loadavg)"
echo "| file | oiio / oiiotool wall | CPU | native / oiiotool wall | CPU |"
echo "|---|---|---|---|---|"
for f in $FILES; do
  o="$f/oiiotool"
  echo "| $f | $(ratio "${wall[$f/oiio]}" "${wall[$o]}") | $(ratio "${cpu[$f/oiio]}" "${cpu[$o]}") |" \
    "$(ratio "${wall[$f/native]}" "${wall[$o]}") | $(ratio "${cpu[$f/native]}" "${cpu[$o]}") |"
done
echo
"$E" ocio "$((ROUNDS + 2))"
[ "${FULL:-0}" = 1 ] || exit 0
echo
"$E" split "$DIR" "$ROUNDS"
echo
echo "| process | wall s | CPU s | RSS MB | load1 |"
echo "|---|---|---|---|---|"
for r in $(seq "$ROUNDS"); do
  for cmd in "$T/cosmetic --help" "$T/cosmetic --version"; do
    l=$(cut -d' ' -f1 /proc/loadavg)
    read -r w user sys rss <<<"$(/usr/bin/time -f "%e %U %S %M" $cmd 2>&1 >/dev/null | tail -1)"
    echo "| $cmd | $w | $(echo "$user + $sys" | bc) | $((rss / 1024)) | $l |"
  done
done
