#!/usr/bin/env bash
# The powder-snow cloud on the real cases of ../shared/data (docs/performance.md, "The powder-snow
# cloud"): each case run dense-only and with `psa = true` (entrainment where the directory has
# it), the cloud's figures from the summaries and both wall times, side by side. Not part of CI.
#
#   bench/psa-cases.sh [LAWINE_BINARY] [--set key=value ...]
set -euo pipefail
bin="${1:-$(dirname "$0")/../target/release/lawine}"; shift || true
data="$(cd "$(dirname "$0")/../../shared/data" && pwd)"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
# h: cloud height [m] (max, 99th percentile of the cells), v_front: front speed [m/s], v_p99: peak
# speed [m/s], p: peak pressure [kPa], drho: max excess density [kg/m3], susp: share of the release
# mass suspended, beyond: cloud runout beyond the dense runout [m], wall times [s] and their ratio
printf '%-16s %-5s %6s %6s %6s %6s %6s %6s %6s %7s %7s %7s %7s %6s\n' case sim h_max h_p99 v_front v_p99 p_max p_p99 drho susp beyond dense_s coupl_s ratio
for c in avaKot:null avaAlr:null avaHelixChannel:ent; do
  name="${c%%:*}"; st="${c##*:}"
  ini="$(ls "$data/$name"/reference/"$st"/*_com1DFACfg.ini | head -n1)"
  for mode in dense psa; do
    d="$work/$name-$mode"; mkdir -p "$d"; cp -r "$data/$name/Inputs" "$d/"; chmod -R u+w "$d"
    extra=(); [ "$mode" = psa ] && extra=(--set psa=true "$@")
    t0=$(date +%s.%N); "$bin" run "$d" --ini "$ini" -q --no-report --set "sim_type_list=[\"$st\"]" "${extra[@]}" >/dev/null 2>&1; t1=$(date +%s.%N)
    echo "$t1 - $t0" | bc -l > "$d/wall"
  done
  python3 - "$work/$name-dense" "$work/$name-psa" "$name" "$st" <<'PY'
import json, glob, sys
dd, dp, name, st = sys.argv[1:5]
s = json.load(open(glob.glob(dp + '/Outputs/lawine/*_summary.json')[0]))
p = s['psa']
wd, wp = float(open(dd + '/wall').read()), float(open(dp + '/wall').read())
print(f"{name:<16} {st:<5} {p['max_height_m']:6.1f} {p['height_p99_m']:6.1f} {p['front_speed_ms']:6.1f} {p['speed_p99_ms']:6.1f} {p['max_pressure_kpa']:6.2f} {p['pressure_p99_kpa']:6.2f} {p['max_excess_density_kgm3']:6.3f} {100*p['snow_suspended_share_of_release']:6.2f}% {p['runout_beyond_dense_m']:7.0f} {wd:7.2f} {wp:7.2f} {wp/wd:6.2f}")
PY
done
