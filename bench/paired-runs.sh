#!/usr/bin/env bash
# Time two lawine binaries on one avalanche directory, side by side, for hosts whose speed
# changes from minute to minute. Not part of CI.
#
#   bench/paired-runs.sh OLD NEW DIR [INI] [ROUNDS] [THREADS] [MODE]
#
# MODE `same` (default with THREADS 1): both binaries run at the same time, one per core, each
# round; MODE `alt` (default with more threads): one after the other, alternating. Each run is
# a whole `lawine run` (inputs copied to a temporary folder per binary). Prints every wall
# time, the best of each and the ratio NEW / OLD of the bests, of the sums and the median of
# each round's ratio (the two runs of a round see the host in the same state most often).
set -euo pipefail
[ $# -ge 3 ] || { sed -n 2,12p "$0"; exit 2; }
old="$1" new="$2" src="$3" ini="${4:-}" rounds="${5:-5}" threads="${6:-1}"
mode="${7:-$([ "$threads" = 1 ] && echo same || echo alt)}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for b in a b; do mkdir -p "$work/$b"; cp -r "$src/Inputs" "$work/$b/"; done
chmod -R u+w "$work"
one() { # binary, folder, time file
  rm -rf "$2/Outputs"
  /usr/bin/time -f %e -o "$3" "$1" run "$2" ${ini:+--ini "$ini"} --threads "$threads" -q > /dev/null 2>&1
}
ta=() tb=()
for _ in $(seq "$rounds"); do
  if [ "$mode" = same ]; then
    one "$old" "$work/a" "$work/ta" & one "$new" "$work/b" "$work/tb" & wait
  else
    one "$old" "$work/a" "$work/ta"; one "$new" "$work/b" "$work/tb"
  fi
  ta+=("$(tail -n1 "$work/ta")") tb+=("$(tail -n1 "$work/tb")")
done
echo "old: ${ta[*]}"
echo "new: ${tb[*]}"
python3 - "${ta[*]}" "${tb[*]}" <<'PY'
import sys
a, b = (list(map(float, s.split())) for s in sys.argv[1:3])
r = sorted(y / x for x, y in zip(a, b))
med = (r[(len(r) - 1) // 2] + r[len(r) // 2]) / 2
print('best old %.3f s, new %.3f s, ratio %.4f; sums ratio %.4f; median of the rounds\' ratios %.4f' % (min(a), min(b), min(b) / min(a), sum(b) / sum(a), med))
PY
