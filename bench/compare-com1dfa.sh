#!/usr/bin/env bash
# Time com1DFA (AvaFrame 2.1, one core) and lawine (all cores) on the same avalanche
# directories, side by side in one run: whole process (Python start-up and imports included for
# com1DFA, reading inputs and writing outputs included for both). Not part of CI; installs
# AvaFrame into bench/.venv-avaframe on first use (bench/avaframe-venv.sh).
#
#   bench/compare-com1dfa.sh                  # every case of ../shared/data and the large case
#   bench/compare-com1dfa.sh DIR [INI]        # one avalanche directory (INI: com1DFA override)
#   bench/compare-com1dfa.sh --generated      # the seven `lawine topo` terrains, default keys
#
# The large case is avaAlr with a release 5 m thick instead of 1 m (`relThFromFile = False`,
# `relTh = 5`): 42 k particles instead of 8.4 k, on the same DEM.
# Environment: LAWINE (the binary, default target/release/lawine, built first), LAWINE_BASE (a
# second binary timed beside it in the same run, e.g. an older build: its ratio is printed too),
# REPS (lawine repetitions per timing, best kept, default 3), ROUNDS (com1DFA runs per case,
# default 1), TABLE (also append the rows, markdown).
# Interleaved: each round times lawine (and LAWINE_BASE) right before com1DFA and again right
# after it (base, then lawine: the mirror order), and compares com1DFA with the mean of the two,
# so that both tools are timed in the same minutes (these shared VMs' speed moves by up to 1.5x
# from minute to minute; docs/performance.md rounds 24 and 27). A row's ratio is the median of
# its rounds' ratios; "lawine before / after" shows how far the host moved during com1DFA's run.
# LAWINE is also timed on one thread (`--threads 1`, best of REPS, after the last round): its
# speed-up on two threads flags a row whose ratio measures the host, not lawine (~1.8x expected).
# Each avalanche directory is copied to a temporary folder (both tools write Outputs/ there).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
source "$here/bench/avaframe-venv.sh"
if [ -z "${LAWINE:-}" ]; then
  (cd "$here" && cargo build --release -q -p lawine)
  LAWINE="$here/target/release/lawine"
fi
reps="${REPS:-3}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cat > "$work/run_com1dfa.py" <<PY
import sys, time, pathlib
from avaframe.in3Utils import cfgUtils
from avaframe.com1DFA import com1DFA
ava = pathlib.Path(sys.argv[1]); ini = sys.argv[2]
cfgMain = cfgUtils.getGeneralConfig()
cfgMain['MAIN']['avalancheDir'] = str(ava)
t0 = time.time()
com1DFA.com1DFAMain(cfgMain, cfgInfo=ini if ini else '')
print('COM1DFA_WALL %.3f' % (time.time() - t0))
PY
now() { date +%s.%N; }
# best wall time of `reps` runs of binary $1 on directory $2 with ini $3 (threads $4: default all)
best_of() {
  local bin="$1" dir="$2" ini="$3" threads="${4:-}" best="" t0 t1 t
  for _ in $(seq "$reps"); do
    rm -rf "$dir/Outputs"
    t0=$(now)
    "$bin" run "$dir" -q ${ini:+--ini "$ini"} ${threads:+--threads "$threads"} > /dev/null 2>&1
    t1=$(now)
    t=$(echo "$t1 - $t0" | bc -l)
    if [ -z "$best" ] || [ "$(echo "$t < $best" | bc -l)" = 1 ]; then best=$t; fi
  done
  echo "$best"
}
particles() {
  python3 -c "import json,glob,sys; d=json.load(open(sorted(glob.glob(sys.argv[1]+'/Outputs/lawine/*_summary.json'))[0])); print(d['particles_start'])" "$1" 2>/dev/null || echo "?"
}
# median of the numbers given as arguments
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
# one case: name, source directory, ini
one() {
  local name="$1" src="$2" ini="$3" d="$work/$1"
  for t in com1dfa lawine; do mkdir -p "$d/$t"; cp -r "$src/Inputs" "$d/$t/"; done
  chmod -R u+w "$d"
  local rounds="${ROUNDS:-1}" r t0 t1 t_com t_loop="?" coms="" ratios="" rbases="" befores="" afters=""
  local lb la bb ba="" np
  for r in $(seq "$rounds"); do
    lb=$(best_of "$LAWINE" "$d/lawine" "$ini")
    bb=""; if [ -n "${LAWINE_BASE:-}" ]; then bb=$(best_of "$LAWINE_BASE" "$d/lawine" "$ini"); fi
    rm -rf "$d/com1dfa/Outputs" "$d/com1dfa/Work"
    t0=$(now)
    if "$avaframe_py" "$work/run_com1dfa.py" "$d/com1dfa" "$ini" > "$d/com1dfa.log" 2>&1; then
      t1=$(now)
      t_com=$(echo "$t1 - $t0" | bc -l)
      t_loop=$(grep -o 'COM1DFA_WALL [0-9.]*' "$d/com1dfa.log" | awk '{print $2}')
    else
      echo "$name: com1DFA failed; last lines of its log:" >&2; tail -n 20 "$d/com1dfa.log" >&2
      t_com=""
    fi
    if [ -n "$bb" ]; then ba=$(best_of "$LAWINE_BASE" "$d/lawine" "$ini"); fi
    la=$(best_of "$LAWINE" "$d/lawine" "$ini")
    befores="$befores $lb"; afters="$afters $la"
    if [ -n "$t_com" ]; then
      coms="$coms $t_com"
      ratios="$ratios $(echo "2 * $t_com / ($lb + $la)" | bc -l)"
      if [ -n "$bb" ]; then rbases="$rbases $(echo "2 * $t_com / ($bb + $ba)" | bc -l)"; fi
    fi
  done
  np=$(particles "$d/lawine")
  local t_one
  t_one=$(best_of "$LAWINE" "$d/lawine" "$ini" 1)
  local t_law ratio="-" rbase="-" com_s="-"
  t_law=$(echo "$(median $befores $afters)" | awk '{print $1}')
  if [ -n "$coms" ]; then
    com_s=$(printf '%.1f' "$(median $coms)")
    ratio=$(printf '%.1fx' "$(median $ratios)")
    if [ -n "$rbases" ]; then rbase=$(printf '%.1fx' "$(median $rbases)"); fi
  fi
  local row
  row=$(printf '| %s | %s | %s | %s | %.3f / %.3f | %s | %.3f | %.2fx | %s |' "$name" "$np" "$com_s" "$t_loop" \
    "$(median $befores)" "$(median $afters)" "$ratio" "$t_one" "$(echo "$t_one / $t_law" | bc -l)" "$rbase")
  echo "$row"
  if [ -n "${TABLE:-}" ]; then echo "$row" >> "$TABLE"; fi
}
header='| case | particles | com1DFA wall s | com1DFAMain s | lawine wall s before / after com1DFA (best of '"$reps"') | ratio | lawine one thread s | speed-up | LAWINE_BASE ratio |'
echo "$header"; echo '|---|---|---|---|---|---|---|---|---|'
if [ "${1:-}" = --generated ]; then
  # cases no session tuned for: the generated terrains of `lawine topo` (5 m cells, 1 m release,
  # com1DFA's and lawine's default configuration)
  for kind in inclined parabola helix bowl flat hockey pyramid; do
    "$LAWINE" topo "$kind" --out "$work/src-$kind" > "$work/topo.log" 2>&1 || { cat "$work/topo.log" >&2; exit 1; }
    one "topo $kind" "$work/src-$kind" ""
  done
  exit 0
fi
if [ $# -ge 1 ]; then
  src="$(cd "$1" && pwd)"
  one "$(basename "$src")" "$src" "${2:-$(ls "$src"/reference/null/*_com1DFACfg.ini 2>/dev/null | head -n1 || true)}"
  exit 0
fi
data="$here/../shared/data"
[ -d "$data" ] || { echo "compare-com1dfa.sh: $data not found: give an avalanche directory (bench/compare-com1dfa.sh DIR [INI])" >&2; exit 2; }
data="$(cd "$data" && pwd)"
for ref in "$data"/*/reference/*/; do
  ava="$(basename "$(dirname "$(dirname "$ref")")")"
  one "$ava $(basename "$ref")" "$data/$ava" "$(ls "$ref"*_com1DFACfg.ini | head -n1)"
done
# the large case: avaAlr's release 5 m thick
sed '0,/^\[GENERAL\]/s//[GENERAL]\nrelThFromFile = False\nrelTh = 5.0/' "$data/avaAlr/reference/null/avaAlr_com1DFACfg.ini" > "$work/avaAlr_relTh5.ini"
one "avaAlr relTh 5 m (large)" "$data/avaAlr" "$work/avaAlr_relTh5.ini"
