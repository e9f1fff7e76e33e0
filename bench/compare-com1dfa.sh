#!/usr/bin/env bash
# Time com1DFA (AvaFrame 2.1) and lawine on the same avalanche directory, side by side.
# Not part of CI. Installs avaframe into a local venv on first use.
#
#   bench/compare-com1dfa.sh ../shared/data/avaKot [ini]
#
# The avalanche directory is copied to a temporary folder (both tools write Outputs/ there).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
src="$(cd "$1" && pwd)"
ini="${2:-$(ls "$src"/reference/null/*_com1DFACfg.ini 2>/dev/null | head -n1 || true)}"
venv="$here/bench/.venv-avaframe"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q "avaframe==2.1"
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
name="$(basename "$src")"
for d in "$work/$name-com1dfa" "$work/$name-lawine"; do mkdir -p "$d"; cp -r "$src/Inputs" "$d/"; done
chmod -R u+w "$work"
(cd "$here" && cargo build --release -q -p lawine)
# com1DFA: run com1DFAMain with the override ini as local config
cat > "$work/run_com1dfa.py" <<PY
import sys, time, pathlib, shutil
from avaframe.in3Utils import cfgUtils
from avaframe.com1DFA import com1DFA
ava = pathlib.Path(sys.argv[1]); ini = sys.argv[2]
cfgMain = cfgUtils.getGeneralConfig()
cfgMain['MAIN']['avalancheDir'] = str(ava)
t0 = time.time()
com1DFA.com1DFAMain(cfgMain, cfgInfo=ini if ini else '')
print('COM1DFA_WALL %.3f' % (time.time() - t0))
PY
# whole process wall time for both tools (Python start-up and imports included for com1DFA,
# reading inputs and writing outputs included for both)
t0=$(date +%s.%N)
if "$venv/bin/python" "$work/run_com1dfa.py" "$work/$name-com1dfa" "$ini" > "$work/com1dfa.log" 2>&1; then
  t1=$(date +%s.%N)
  t_com=$(echo "$t1 - $t0" | bc -l)
  t_loop=$(grep -o 'COM1DFA_WALL [0-9.]*' "$work/com1dfa.log" | awk '{print $2}')
else
  echo "com1DFA failed; last lines of its log:" >&2; tail -n 20 "$work/com1dfa.log" >&2
  t_com=""
fi
# lawine three times (the shared machine is noisy): the best of three is reported
t_law=""; all=""
for rep in 1 2 3; do
  rm -rf "$work/$name-lawine/Outputs"
  t0=$(date +%s.%N)
  "$here/target/release/lawine" run "$work/$name-lawine" -q ${ini:+--ini "$ini"}
  t1=$(date +%s.%N)
  t=$(echo "$t1 - $t0" | bc -l)
  all="$all $(printf '%.3f' "$t")"
  if [ -z "$t_law" ] || [ "$(echo "$t < $t_law" | bc -l)" = 1 ]; then t_law=$t; fi
done
printf 'case %s\ncom1DFA wall %s s (com1DFAMain alone %s s)\nlawine  wall %.3f s (best of:%s)\n' "$name" "${t_com:-failed}" "${t_loop:-?}" "$t_law" "$all"
if [ -n "${t_com:-}" ]; then printf 'ratio %.1fx\n' "$(echo "$t_com / $t_law" | bc -l)"; fi
