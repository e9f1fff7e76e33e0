#!/usr/bin/env bash
# A probability analysis side by side (issue 16, item 6): the same 40-member latin-hypercube
# ensemble on one avalanche directory (relTh +-20 %, musamosatsmall +-30 %, peakVar ppr,
# peakLim 1 kPa), run by
#   1. lawine ensemble --jobs 2 (whole process, report included),
#   2. lawine.dask.ensemble on a LocalCluster of two worker processes (cluster start included),
#   3. AvaFrame 2.1's runAna4ProbAna with two processes (nCPU = 2; whole process, its plots
#      included), installed into bench/.venv-avaframe on first use,
#   4. lawine ensemble again (the machine is shared: the spread of 1 and 4 is the noise),
# then members per minute of each and the agreement of the probability maps (IoU of the
# P >= 0.95 areas, mean |dP| over the cells where either map has P > 0). Not part of CI.
#
#   bench/ensemble-vs-com1dfa.sh ../shared/data/avaKot [PYTHON_WITH_LAWINE_AND_DISTRIBUTED] [N]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
src="$(cd "$1" && pwd)"
py="${2:-$here/target/ci-venv/bin/python}"
n="${3:-40}"
ini="$(ls "$src"/reference/null/*_com1DFACfg.ini | head -n1)"
source "$here/bench/avaframe-venv.sh"
venv="$avaframe_venv"
avaf=""
work="$(mktemp -d)"
trap 'rm -rf "$work"; rm -f "$avaf/local_avaframeCfg.ini"' EXIT
name="$(basename "$src")"
for d in com1dfa lawine lawine2 dask; do mkdir -p "$work/$d"; cp -r "$src/Inputs" "$work/$d/"; done
chmod -R u+w "$work"
(cd "$here" && cargo build --release -q -p lawine)
law="$here/target/release/lawine"
cat > "$work/probAna.ini" <<EOF
[GENERAL]
peakVar = ppr
peakLim = 1.0
[PROBRUN]
varParList = relTh|musamosatsmall
variationType = percent|percent
variationValue = 20|30
samplingStrategy = 1
varParType = float|float
nSample = $n
sampleMethod = latin
sampleSeed = 12345
EOF
# com1DFA: the same probAna settings as the avalanche's expert config, the reference
# configuration's differences to com1DFA's defaults (simTypeList, dam) as overrides, and
# frictModel samosATAuto (com1DFA's default; probAna's own default override is samosAT)
mkdir -p "$work/com1dfa/Inputs/CFGs"
{ cat "$work/probAna.ini"; printf '[com1DFA_com1DFA_override]\ndefaultConfig = True\nfrictModel = samosATAuto\nsimTypeList = null\ndam = False\n[in1Data_computeFromDistribution_override]\ndefaultConfig = True\n'; } > "$work/com1dfa/Inputs/CFGs/probAnaCfg.ini"
avaf="$("$venv/bin/python" -c 'import avaframe, os; print(os.path.dirname(avaframe.__file__))')"
printf '[MAIN]\nnCPU = 2\n' > "$avaf/local_avaframeCfg.ini"
cat > "$work/com1dfa.py" <<'PY'
import sys
from avaframe import runAna4ProbAna
runAna4ProbAna.runProbAna(sys.argv[1])
PY
cat > "$work/run_dask.py" <<'PY'
import sys, time
from distributed import Client, LocalCluster
import lawine.dask
if __name__ == "__main__":  # the worker processes import this file again
    t0 = time.time()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cl, Client(cl) as c:
        t1 = time.time()
        e = lawine.dask.ensemble(c, sys.argv[1], sys.argv[2], sys.argv[3])
        t2 = time.time()
    print("DASK members %d ensemble %.3f s, with the cluster start %.3f s" % (len(e.members), t2 - t1, t2 - t0))
PY
secs() { local t0 t1; t0=$(date +%s.%N); "$@" > "$work/last.log" 2>&1 || { tail -n 30 "$work/last.log" >&2; return 1; }; t1=$(date +%s.%N); echo "$t1 - $t0" | bc -l; }
t_l1=$(secs "$law" ensemble "$work/lawine" --probana "$work/probAna.ini" --ini "$ini" --jobs 2 -q)
t_d=$(secs "$py" "$work/run_dask.py" "$work/dask" "$work/probAna.ini" "$ini"); dask_line=$(grep DASK "$work/last.log")
t_c=$(secs "$venv/bin/python" "$work/com1dfa.py" "$work/com1dfa")
t_l2=$(secs "$law" ensemble "$work/lawine2" --probana "$work/probAna.ini" --ini "$ini" --jobs 2 -q)
n_c=$(ls "$work"/com1dfa/Outputs/com1DFA/peakFiles/*_ppr.asc | wc -l)
printf 'case %s, %s members\n' "$name" "$n"
printf 'lawine ensemble --jobs 2   %8.1f s  %6.1f members/min  (first run)\n' "$t_l1" "$(echo "60 * $n / $t_l1" | bc -l)"
printf 'lawine ensemble --jobs 2   %8.1f s  %6.1f members/min  (after com1DFA)\n' "$t_l2" "$(echo "60 * $n / $t_l2" | bc -l)"
printf 'lawine.dask, 2 workers     %8.1f s  %6.1f members/min  (%s)\n' "$t_d" "$(echo "60 * $n / $t_d" | bc -l)" "$dask_line"
printf 'com1DFA runAna4ProbAna x2  %8.1f s  %6.1f members/min  (%s peak files)\n' "$t_c" "$(echo "60 * $n_c / $t_c" | bc -l)" "$n_c"
printf 'members/min ratio lawine/com1DFA: %.0fx (first run), %.0fx (after); dask/com1DFA %.0fx\n' \
  "$(echo "$t_c / $t_l1 * $n / $n_c" | bc -l)" "$(echo "$t_c / $t_l2 * $n / $n_c" | bc -l)" "$(echo "$t_c / $t_d * $n / $n_c" | bc -l)"
# the maps
"$venv/bin/python" - "$work" <<'PY'
import sys, glob, os, numpy as np
w = sys.argv[1]
def read(p):
    with open(p) as f:
        hdr = {}
        for _ in range(6):
            k, v = f.readline().split()
            hdr[k.lower()] = float(v)
        a = np.loadtxt(f)
    a[a == hdr["nodata_value"]] = np.nan
    return hdr, a
lw = sorted(glob.glob(os.path.join(w, "lawine/Outputs/lawine/probability/*_prob_ppr_lim1.asc")))
dk = sorted(glob.glob(os.path.join(w, "dask/Outputs/lawine/probability/*_prob_ppr_lim1.asc")))
cm = sorted(glob.glob(os.path.join(w, "com1dfa/Outputs/ana4Stats/*prob*ppr*lim1*.asc")))
print("maps: lawine", [os.path.basename(p) for p in lw], "com1DFA", [os.path.basename(p) for p in cm])
same = all(open(a, "rb").read() == open(b, "rb").read() for a, b in zip(lw, dk)) and len(lw) == len(dk) > 0
print("lawine CLI and lawine.dask probability rasters byte-identical:", same)
(hl, pl), (hc, pc) = read(lw[0]), read(cm[0])
if pl.shape != pc.shape or abs(hl["xllcorner"] - hc["xllcorner"]) > 1e-6 or abs(hl["yllcorner"] - hc["yllcorner"]) > 1e-6:
    print("grids differ:", pl.shape, pc.shape, hl, hc); sys.exit(0)
pl, pc = np.nan_to_num(pl), np.nan_to_num(pc)
a, b = pl >= 0.95, pc >= 0.95
iou = (a & b).sum() / max((a | b).sum(), 1)
u = (pl > 0) | (pc > 0)
print("P >= 0.95: lawine %d cells, com1DFA %d cells, IoU %.3f" % (a.sum(), b.sum(), iou))
print("mean |dP| over the %d cells where either P > 0: %.4f (max %.3f)" % (u.sum(), np.abs(pl - pc)[u].mean(), np.abs(pl - pc)[u].max()))
print("P > 0 areas: lawine %d, com1DFA %d cells, IoU %.3f" % ((pl > 0).sum(), (pc > 0).sum(), ((pl > 0) & (pc > 0)).sum() / u.sum()))
PY
