#!/usr/bin/env bash
# Agreement of one lawine binary with the com1DFA 2.1 reference of a case of ../shared/data:
# runs the case (two threads) in a temporary copy, compares the peak files with the
# reference (`lawine compare`) and prints the footprint IoU of ppr >= 1 kPa (TP / (1 + FP),
# as fractions of the reference's area) and lawine's maxima. Not part of CI.
#
#   bench/agree-com1dfa.sh BINARY CASE [SIMTYPE]     # e.g. target/release/lawine avaAlr null
#
# Run it for an old and a new binary to see what a change that moves the outputs at rounding
# level does to the agreement (docs/performance.md, rounds 9-10).
set -euo pipefail
bin="$(realpath "$1")"; case="$2"; sim="${3:-null}"
src="$(cd "$(dirname "$0")/../../shared/data/$case" && pwd)"
w="$(mktemp -d)"; trap 'rm -rf "$w"' EXIT
cp -r "$src/Inputs" "$w/"; chmod -R u+w "$w"
ini="$(ls "$src"/reference/"$sim"/*_com1DFACfg.ini | head -n1)"
"$bin" run "$w" --ini "$ini" -q --no-report --threads 2 >/dev/null
ref="$src/reference/$sim"; [ -d "$ref/peakFiles" ] && ref="$ref/peakFiles"
"$bin" compare "$ref" "$w/Outputs/lawine/peakFiles" --out "$w/cmp" >/dev/null
python3 - "$w/cmp/aimec.json" "$case $sim" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))["comparison"]; a = c["areas"]
print(f'{sys.argv[2]}: IoU {a["tp_ratio"] / (1 + a["fp_ratio"]):.4f}  max ppr {c["max_ppr_b"]:.2f} kPa'
      f'  pft {c["max_pft_b"]:.3f} m  pfv {c["max_pfv_b"]:.2f} m/s')
PY
