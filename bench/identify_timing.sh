#!/usr/bin/env bash
# Times nlh-identify on the workloads of its speed targets, each on 2 threads, and prints each
# wall time against its target:
#   EMPS        the measured EMPS record, no flags (controller fitted from the record)        < 10 s
#   broadband   one force-driven multisine record of 90 000 samples (virtual rig)              < 30 s
#   stepped     12 stepped-sine base-driven records, 25 s at 200 Hz: the base rig (linear
#               spring, linear damping, Coulomb friction), then the same with one undeclared
#               effect each (hardening spring, quadratic damping, cubic damping, end stops, a
#               force offset: asymmetric friction) and with two at once                        < 15 s each
#   memory      3 force-driven multisine records of 40 000 samples with Dahl friction, and with
#               Bouc-Wen hysteresis, in place of Coulomb's                                     < 60 s each
#   chaotic     a bistable harvester driven across its wells at 5 Hz (60 s at 500 Hz), whose
#               free run no model follows: identified on shooting windows                      < 60 s
#   impact      an impact test at 10 kHz (40 001 samples): a 2 ms hammer pulse, then the decay of
#               a hardening structure whose frequency falls 5 % with its amplitude              < 15 s
#
#   identify_timing.sh BUILD_DIR SOURCE_DIR WORK_DIR    -> WORK_DIR/identify.csv (one row per workload)
#
# Wall time is the target's measure (2 cores); the process CPU time is beside it, since on a
# shared machine the wall time also counts other work. nlh-identify's own total and its number
# of simulations come from its report.json ("timing").
set -euo pipefail
build=$1 root=$2 work=$3
identify=$build/apps/nlh-identify
rig=$build/apps/nlh-virtual-rig
[ -x "$identify" ] || { echo "identify_timing: $identify not built" >&2; exit 0; }
[ -x "$rig" ] || { echo "identify_timing: $rig not built" >&2; exit 0; }
py=/usr/bin/python3
mkdir -p "$work"
out=$work/identify.csv
echo "workload,records,samples,target_wall_s,wall_s,process_cpu_s,met,simulations,effects_added,terms_dropped,unexplained_residual" >"$out"

measure() {  # measure SLUG LABEL TARGET_S ARGS...: runs nlh-identify, appends one row, prints one line
  local slug=$1 name=$2 target=$3
  shift 3
  local dir=$work/identify_$slug
  rm -rf "$dir"
  /usr/bin/time -f "%U %S %e" -o "$dir.time" "$identify" --no-plots --threads 2 "$@" --out "$dir" >"$dir.log" 2>"$dir.progress"
  "$py" - "$dir" "$name" "$target" >>"$out" <<'EOF'
import json, sys
d, name, target = sys.argv[1], sys.argv[2], float(sys.argv[3])
user, system, wall = (float(x) for x in open(d + ".time").read().split()[-3:])
r = json.load(open(d + "/report.json"))
data = r.get("data", {})
ends = {}
for part in data.get("train", []) + data.get("holdout", []):
    ends[part["record"]] = max(ends.get(part["record"], 0), part["end"])
met = "met" if wall < target else "not met"
print(f"{name},{len(ends)},{sum(ends.values())},{target:g},{wall:.2f},{user + system:.2f},{met},"
      f"{r['timing']['simulations']},{' '.join(r.get('effects_added', [])) or '-'},"
      f"{' '.join(r.get('terms_dropped', [])) or '-'},{str(r.get('unexplained_residual')).lower()}")
EOF
  tail -n 1 "$out" | awk -F, '{printf "identify_timing: %-44s %6s s wall (target < %s s: %s), %6s s CPU, %s simulations, added: %s\n", $1, $5, $4, $7, $6, $8, $9}'
}

base="--mass 2 --effective-mass 2.5 --c1 3 --fs 1 --stiffness 1974"

# 1. the measured EMPS record as a new user runs it (tests/data/emps/README.md)
measure emps "EMPS record (no flags)" 10 --data "$root/tests/data/emps/estimation.csv"

# 2. one broadband force-driven record: multisine 1-15 Hz, 300 s at 300 Hz = 90 000 samples
# shellcheck disable=SC2086
"$rig" --out "$work/broadband" $base --excitation multisine --drive force --band-hz 1,15 --amplitude 3 \
  --records 1 --duration 300 --sample-rate 300 --seed 21 >"$work/broadband.log"
measure broadband "multisine force record (90 000 samples)" 30 --data "$work/broadband"

# 3. twelve stepped-sine base-driven records: 4 frequencies x 3 amplitudes, 25 s at 200 Hz, with
#    no effect beyond the start model's and then with each undeclared effect (slug|label|rig flags)
stepped_sets=("stepped12|12 stepped-sine records (25 s at 200 Hz)|"
  "stepped12_hardening|12 stepped-sine records, hardening spring|--law cubic_stiffness.k3=2e6"
  "stepped12_quadratic|12 stepped-sine records, quadratic damping|--law quadratic_damping.c2=20"
  "stepped12_cubic_damping|12 stepped-sine records, cubic damping|--law cubic_damping.c3=200"
  "stepped12_end_stops|12 stepped-sine records, end stops|--law end_stops.gap=0.02 --law end_stops.kc=2e4"
  "stepped12_offset|12 stepped-sine records, asymmetric friction|--law force_offset.f0=0.5"
  "stepped12_two|12 stepped-sine records, hardening + quadratic damping|--law cubic_stiffness.k3=2e6 --law quadratic_damping.c2=20")
for set in "${stepped_sets[@]}"; do
  IFS='|' read -r slug label flags <<<"$set"
  # shellcheck disable=SC2086
  "$rig" --out "$work/$slug" $base $flags --excitation stepped-sine --frequencies-hz 4,5,6,7 \
    --amplitudes 0.002,0.004,0.008 --duration 25 --sample-rate 200 --ramp 2 --seed 5 >"$work/$slug.log"
  measure "$slug" "$label" 15 --data "$work/$slug"
done

# 4. laws with internal states: 3 force-driven multisine records of 40 000 samples (133.3 s at 300 Hz),
#    the memory law in place of Coulomb friction (which the start model declares)
memory="--mass 2 --effective-mass 2.5 --c1 3 --fs 0 --stiffness 1974 --excitation multisine --drive force \
--band-hz 1,15 --amplitude 3 --records 3 --duration 133.33 --sample-rate 300 --seed 31"
memory_sets=("memory_dahl|3 multisine records of 40 000 samples, Dahl|--law dahl_friction.fc=1 --law dahl_friction.z_ps=5e-4"
  "memory_bouc_wen|3 multisine records of 40 000 samples, Bouc-Wen|--law bouc_wen_hysteresis.fy=1 --law bouc_wen_hysteresis.z_y=1e-3 --law bouc_wen_hysteresis.n_excess=1 --law bouc_wen_hysteresis.u=0.5")
for set in "${memory_sets[@]}"; do
  IFS='|' read -r slug label flags <<<"$set"
  # shellcheck disable=SC2086
  "$rig" --out "$work/$slug" $memory $flags >"$work/$slug.log"
  measure "$slug" "$label" 60 --data "$work/$slug"
done

# 5. a chaotic record: a bistable harvester (wells at +-10 mm) driven across its wells at 5 Hz
"$rig" --out "$work/bistable" --stiffness -987 --k3 9.87e6 --c1 7.85 --excitation stepped-sine --frequencies-hz 5 \
  --amplitudes 0.003 --duration 60 --sample-rate 500 --seed 1 >"$work/bistable.log"
measure bistable "chaotic bistable record (30 000 samples)" 60 --data "$work/bistable"

# 6. an impact test: 1 kN for 2 ms on 1 kg at 32 Hz, 4 s at 10 kHz; the hardening spring raises
#    the frequency by 5 % at the first swing's 5 mm
"$rig" --out "$work/impact" --stiffness 4e4 --k3 2.2e8 --c1 2 --drive force --excitation impulse --amplitude 1000 \
  --pulse-width-s 0.002 --duration 4 --sample-rate 10000 --seed 4 >"$work/impact.log"
measure impact "impact test at 10 kHz (40 001 samples)" 15 --data "$work/impact"
