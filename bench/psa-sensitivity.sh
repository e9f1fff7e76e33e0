#!/usr/bin/env bash
# Sensitivity of the powder-snow cloud on one real case (docs/performance.md): the suspension
# coefficient, the settling velocity, the injection density and the cloud cell size, each halved
# and doubled, against the defaults. Not part of CI.
#
#   bench/psa-sensitivity.sh [LAWINE_BINARY] [../shared/data/avaKot]
set -euo pipefail
bin="${1:-$(dirname "$0")/../target/release/lawine}"
src="$(cd "${2:-$(dirname "$0")/../../shared/data/avaKot}" && pwd)"
ini="$(ls "$src"/reference/null/*_com1DFACfg.ini | head -n1)"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
printf '%-28s %6s %6s %7s %6s %6s %6s %6s %7s %7s %6s\n' variant h_max h_p99 v_front v_p99 p_max p_p99 drho susp beyond wall_s
for v in default psa_susp_coeff=0.5e-4 psa_susp_coeff=2e-4 psa_settling_velocity=0.15 psa_settling_velocity=0.6 \
         psa_rho_inj=5 psa_rho_inj=20 psa_cell_size=5 psa_cell_size=20; do
  d="$work/$v"; mkdir -p "$d"; cp -r "$src/Inputs" "$d/"; chmod -R u+w "$d"
  set_v=(); [ "$v" != default ] && set_v=(--set "$v")
  t0=$(date +%s.%N)
  "$bin" run "$d" --ini "$ini" -q --no-report --set psa=true "${set_v[@]}" >/dev/null 2>&1
  t1=$(date +%s.%N)
  python3 - "$d" "$v" "$(echo "$t1 - $t0" | bc -l)" <<'PY'
import json, glob, sys
d, v, wall = sys.argv[1], sys.argv[2], float(sys.argv[3])
p = json.load(open(glob.glob(d + '/Outputs/lawine/*_summary.json')[0]))['psa']
print(f"{v:<28} {p['max_height_m']:6.1f} {p['height_p99_m']:6.1f} {p['front_speed_ms']:7.1f} {p['speed_p99_ms']:6.1f} {p['max_pressure_kpa']:6.2f} {p['pressure_p99_kpa']:6.2f} {p['max_excess_density_kgm3']:6.3f} {100*p['snow_suspended_share_of_release']:6.2f}% {p['runout_beyond_dense_m']:7.0f} {wall:6.2f}")
PY
done
