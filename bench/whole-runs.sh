#!/usr/bin/env bash
# Whole `lawine run` wall times of two binaries on one avalanche directory, alternating
# (report included, as in compare-com1dfa.sh): the only fair way to compare on a noisy machine.
#
#   bench/whole-runs.sh ROUNDS OLD_BINARY NEW_BINARY [../shared/data/avaKot]
set -euo pipefail
rounds="$1"; a="$2"; b="$3"; src="$(cd "${4:-$(dirname "$0")/../../shared/data/avaKot}" && pwd)"
ini="$(ls "$src"/reference/null/*_com1DFACfg.ini | head -n1)"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
for _ in $(seq "$rounds"); do
  for bin in "$a" "$b"; do
    rm -rf "$work/d"; mkdir -p "$work/d"; cp -r "$src/Inputs" "$work/d/"; chmod -R u+w "$work/d"
    t0=$(date +%s.%N); "$bin" run "$work/d" --ini "$ini" -q >/dev/null 2>&1; t1=$(date +%s.%N)
    printf '%s %.3f s\n' "$bin" "$(echo "$t1 - $t0" | bc -l)"
  done
done
