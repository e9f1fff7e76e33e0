#!/usr/bin/env bash
# Run one avalanche directory's null case (or the SIMTYPE case) with two lawine binaries and compare every output
# file byte for byte (peak files, FT/FV/P/FM every 20 s, particles, mass and energy logs;
# the summary JSON and the report hold timings and are skipped). Not part of CI.
#
#   bench/same-outputs.sh OLD_BINARY NEW_BINARY [../shared/data/avaKot [SIMTYPE]]
#
# SIMTYPE (default null) picks the configuration in reference/SIMTYPE/ (e.g. res, ent).
#
# Prints "compared N files, M differ" and the files that differ; exit status 1 if any does.
set -euo pipefail
a="$1"; b="$2"; src="$(cd "${3:-$(dirname "$0")/../../shared/data/avaKot}" && pwd)"
sim="${4:-null}"
name="$(basename "$src") $sim"
ini="$(ls "$src"/reference/"$sim"/*_com1DFACfg.ini | head -n1)"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
for t in a b; do
  mkdir -p "$work/$t"; cp -r "$src/Inputs" "$work/$t/"; chmod -R u+w "$work/$t"
  bin="$a"; [ "$t" = b ] && bin="$b"
  "$bin" run "$work/$t" --ini "$ini" -q --no-report --t-steps 0:20 --particles --threads 2 >/dev/null 2>&1 || { echo "run with $bin failed" >&2; exit 2; }
done
n=0; bad=0
cd "$work/a/Outputs"
while IFS= read -r f; do
  n=$((n + 1))
  if ! cmp -s "$f" "$work/b/Outputs/$f"; then echo "differs: $f"; bad=$((bad + 1)); fi
done < <(find . -type f ! -name '*.json' ! -name '*.html' | sort)
echo "$name: compared $n files, $bad differ"
[ "$bad" = 0 ]
