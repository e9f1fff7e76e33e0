#!/usr/bin/env bash
# The in-process stage times of binaries, alternating, for hosts whose speed changes from
# minute to minute: per binary the median wall time and the median (and minimum) of each stage of the runs'
# summaries (`stage_times_s`, field update parts included), and per binary after the first the
# median over the rounds of its round's ratio to the first binary. Not part of CI.
#
#   bench/stage-times.sh DIR ROUNDS THREADS BIN [BIN ...]     # INI=... for a com1DFA ini
#
# Each run is a whole `lawine run` on a copy of DIR's inputs (one copy per binary).
set -euo pipefail
[ $# -ge 4 ] || { sed -n 2,8p "$0"; exit 2; }
src="$1" rounds="$2" threads="$3"; shift 3
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
: > "$work/rows"
for i in $(seq "$#"); do mkdir -p "$work/$i"; cp -r "$src/Inputs" "$work/$i/"; done
chmod -R u+w "$work"
for _ in $(seq "$rounds"); do
  i=0
  for b in "$@"; do
    i=$((i + 1)); d="$work/$i"
    rm -rf "$d/Outputs"
    t0=$(date +%s.%N)
    "$b" run "$d" -q --threads "$threads" ${INI:+--ini "$INI"} > /dev/null 2>&1
    t1=$(date +%s.%N)
    python3 - "$i" "$t0" "$t1" "$d" >> "$work/rows" <<'PY'
import glob, json, sys
i, t0, t1, d = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
s = json.load(open(sorted(glob.glob(d + '/Outputs/lawine/*_summary.json'))[0]))['stage_times_s']
parts = s.pop('field_parts', {})
print(i, t1 - t0, ' '.join('%s=%.6f' % kv for kv in list(s.items()) + list(parts.items())))
PY
  done
done
python3 - "$work/rows" "$@" <<'PY'
import statistics as st, sys
rows = [l.split() for l in open(sys.argv[1])]
for i, b in enumerate(sys.argv[2:], 1):
    rs = [r for r in rows if r[0] == str(i)]
    stages = {}
    for r in rs:
        for kv in r[2:]:
            k, v = kv.split('=')
            stages.setdefault(k, []).append(float(v))
    walls = [float(r[1]) for r in rs]
    print('%s: wall median %.3f s (min %.3f);' % (b, st.median(walls), min(walls)),
          ' '.join('%s %.3f' % (k, st.median(v)) for k, v in stages.items() if st.median(v) >= 0.0005))
    print('%s: stage minima' % b, ' '.join('%s %.3f' % (k, min(v)) for k, v in stages.items() if st.median(v) >= 0.0005))
# the runs of one round are seconds apart: the median over the rounds of each round's ratio
# to the first binary follows the host's drift less than medians or minima of each binary
first = [r for r in rows if r[0] == '1']
for i, b in enumerate(sys.argv[3:], 2):
    rs = [r for r in rows if r[0] == str(i)]
    ratios = {}
    for a, r in zip(first, rs):
        ratios.setdefault('wall', []).append(float(r[1]) / float(a[1]))
        va = dict(kv.split('=') for kv in a[2:])
        for kv in r[2:]:
            k, v = kv.split('=')
            if k in ('forces', 'position', 'fields') and float(va[k]) > 0:
                ratios.setdefault(k, []).append(float(v) / float(va[k]))
    print('%s: median of the rounds\' ratios to %s:' % (b, sys.argv[2]),
          ' '.join('%s %.3f' % (k, st.median(v)) for k, v in ratios.items()))
PY
