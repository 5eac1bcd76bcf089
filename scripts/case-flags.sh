# Sourced by scripts/eval_cases.sh and benches/landmarks_delta_e.sh: the one mapping of a
# synthetic case's parameters (case.json "params", the ones its truth was made with) to
# `cosmetic transfer` flags, e.g. {"lips_cover": 0.6} → --lips-cover 0.6.
#
#   source scripts/case-flags.sh
#   mapfile -t flags < <(case_flags CASE/case.json)      # one word per line
case_flags() {
  jq -r '.params | to_entries[] | "--\(.key | gsub("_"; "-"))\n\(.value)"' "$1"
}
