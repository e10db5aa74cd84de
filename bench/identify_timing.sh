#!/usr/bin/env bash
# Times nlh-identify on the EMPS measured record and on a twelve-record virtual-rig data set.
#   identify_timing.sh BUILD_DIR SOURCE_DIR WORK_DIR    -> WORK_DIR/identify.csv
# nlh-identify reports its own total time and number of simulations in report.json
# ("timing"); it does not split fitting, simulation and diagnosis, so neither does this.
set -euo pipefail
build=$1 root=$2 work=$3
identify=$build/apps/nlh-identify
rig=$build/apps/nlh-virtual-rig
[ -x "$identify" ] || { echo "identify_timing: $identify not built" >&2; exit 0; }
py=/usr/bin/python3
out=$work/identify.csv
echo "data,records,samples,process_cpu_s,wall_s,tool_seconds,simulations,effects_added,terms_dropped" >"$out"

measure() {  # measure SLUG LABEL ARGS...: runs nlh-identify, appends one row
  local slug=$1 name=$2
  shift 2
  local dir=$work/identify_$slug
  /usr/bin/time -f "%U %S %e" -o "$dir.time" "$identify" --no-plots "$@" --out "$dir" >"$dir.log"
  "$py" - "$dir" "$name" >>"$out" <<'EOF'
import json, sys
d, name = sys.argv[1], sys.argv[2]
user, system, wall = (float(x) for x in open(d + ".time").read().split()[-3:])
r = json.load(open(d + "/report.json"))
data = r.get("data", {})
records = data.get("records", [])
n = len(records)
ends = {}
for part in data.get("train", []) + data.get("holdout", []):
    ends[part["record"]] = max(ends.get(part["record"], 0), part["end"])
samples = sum(ends.values())
print(f"{name},{n},{samples},{user + system:.3f},{wall:.3f},{r['timing']['seconds']:.3f},"
      f"{r['timing']['simulations']},{' '.join(r.get('effects_added', [])) or '-'},"
      f"{' '.join(r.get('terms_dropped', [])) or '-'}")
EOF
}

# EMPS: force-driven, closed loop, gains from the benchmark description (tests/data/emps/README.md)
measure emps "EMPS record" --data "$root/tests/data/emps/estimation.csv" --controller 160.18,243.45,35.1507

# Twelve virtual-rig records: 4 frequencies x 3 base amplitudes of a linear + Coulomb harvester
if [ -x "$rig" ]; then
  "$rig" --out "$work/rig12" --mass 2 --effective-mass 2.5 --stiffness 1974 --c1 3 --fs 1 \
    --frequencies-hz 4,5,6,7 --amplitudes 0.002,0.004,0.008 --duration 6 --sample-rate 250 --ramp 1 --seed 5 \
    >"$work/rig12.log"
  measure rig12 "virtual rig (12 records)" --data "$work/rig12"
fi
