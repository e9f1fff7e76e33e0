#!/usr/bin/env bash
# Alternating rounds of `stages` benchmark binaries (divan), for hosts whose speed changes from
# minute to minute: each round runs every binary once on BENCH, one after the other; printed per
# binary after the first, the median over the rounds of each round's ratio to the first binary,
# of the fastest sample and of the median sample, for each row (argument) of the benchmark.
# Pass the first binary twice (a copy under another name) to see the host's A/A noise.
# Not part of CI.
#
#   bench/bench-rounds.sh BENCH ROUNDS BIN [BIN ...]
#
# BIN: a bench executable, e.g. the `Executable benches/stages.rs (...)` path printed by
# `cargo bench -p lawine-dfa --bench stages --no-run`, copied away before the next build.
# BENCH: a divan filter, e.g. time_step, project_samos_block, pair_sums.
set -euo pipefail
[ $# -ge 3 ] || { sed -n 2,13p "$0"; exit 2; }
bench="$1" rounds="$2"; shift 2
rows="$(mktemp)"
trap 'rm -f "$rows"' EXIT
for r in $(seq "$rounds"); do
  i=0
  for b in "$@"; do
    i=$((i + 1))
    "$b" --bench "$bench" 2>&1 | sed "s/^/$r $i /" >> "$rows"
  done
done
python3 - "$rows" "$@" <<'PY'
import re, statistics as st, sys
unit = {'ns': 1e-6, 'µs': 1e-3, 'us': 1e-3, 'ms': 1.0, 's': 1e3}
# a divan row: "<tree> NAME  FASTEST UNIT │ SLOWEST UNIT │ MEDIAN UNIT │ ..."
pat = re.compile(r'^(\d+) (\d+) \W*(\S+)\s+([\d.]+) (\S+)\s+│\s+[\d.]+ \S+\s+│\s+([\d.]+) (\S+)')
t = {}
for line in open(sys.argv[1]):
    m = pat.match(line)
    if m and m.group(5) in unit and m.group(7) in unit:
        r, i, name = m.group(1), int(m.group(2)), m.group(3)
        t[(name, i, r)] = (float(m.group(4)) * unit[m.group(5)], float(m.group(6)) * unit[m.group(7)])
names = sorted({k[0] for k in t}, key=lambda n: (len(n), n))
bins = sys.argv[2:]
for name in names:
    rs = sorted({k[2] for k in t if k[0] == name and k[1] == 1}, key=int)
    print('%s: %s fastest min %.4f ms, median of medians %.4f ms (%d rounds)' % (
        name, bins[0], min(t[(name, 1, r)][0] for r in rs), st.median(t[(name, 1, r)][1] for r in rs), len(rs)))
    for i, b in enumerate(bins[1:], 2):
        pr = [r for r in rs if (name, i, r) in t]
        if not pr:
            continue
        f = st.median(t[(name, i, r)][0] / t[(name, 1, r)][0] for r in pr)
        md = st.median(t[(name, i, r)][1] / t[(name, 1, r)][1] for r in pr)
        print('  %s: median of the rounds\' ratios to the first: fastest %.3f, median %.3f' % (b, f, md))
PY
