#!/usr/bin/env bash
# Closing the loop on data with an undeclared effect: for each candidate effect,
# the virtual rig records a base model (M z'' + c1 z' + fs sgn z' + k z = -m y'')
# plus that effect, with sensor noise; nlh-identify starts from the base model,
# which does not declare it. Prints one Markdown row per case from report.json.
#   scripts/identify-demo.sh [OUT_DIR]      (needs a build in ${BUILD_DIR:-build})
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BUILD_DIR:-build}/apps
out=${1:-out/identify-demo}
mkdir -p "$out"
base=(--mass 2 --effective-mass 2.5 --c1 3 --fs 1 --stiffness 1974
      --frequencies-hz 4,5,6 --amplitudes 0.002,0.004 --duration 10 --sample-rate 300)
cases=("none|"
       "cubic_stiffness k3=2e6|--k3 2e6"
       "cubic_damping c3=20|--c3 20"
       "quadratic_damping c2=20|--c2 20"
       "force_offset f0=0.5|--offset 0.5"
       "stribeck_friction fs_excess=1,vs=0.01|--stribeck 1,0.01"
       "end_stops kc=4000,gap=0.008|--end-stops 4000,0.008")
echo "| planted effect (true value) | effects added | recovered (± standard error) | held-out NRMSE before -> after [%] | unexplained residual | wall s |"
echo "|---|---|---|---|---|---|"
seed=10
for c in "${cases[@]}"; do
  label=${c%%|*}; flags=${c#*|}; seed=$((seed + 1))
  dir="$out/$(echo "${label%% *}" | tr -c 'a-z_\n' '_')"
  rm -rf "$dir"
  # shellcheck disable=SC2086
  "$BIN/nlh-virtual-rig" --out "$dir/records" "${base[@]}" $flags --seed "$seed" >/dev/null
  t0=$(date +%s.%N)
  "$BIN/nlh-identify" --data "$dir/records" --out "$dir/id" --no-plots >"$dir/summary.txt"
  t1=$(date +%s.%N)
  python3 - "$dir/id/report.json" "$label" "$t0" "$t1" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); label = sys.argv[2]; secs = float(sys.argv[4]) - float(sys.argv[3])
added = r["effects_added"]
errs = r.get("standard_errors_after", {})
rec = []
for eff in added:
    for name, value in r["parameters_after"].items():
        if name.startswith(eff + "."):
            se = errs.get(name)
            rec.append(f"{name} = {value:.6g}" + (f" ± {se:.2g}" if se is not None else ""))
print(f"| {label} | {', '.join(added) or 'none'} | {'; '.join(rec) or '-'} | "
      f"{r['error_before']['holdout']:.3g} -> {r['error_after']['holdout']:.3g} | "
      f"{str(r['unexplained_residual']).lower()} | {secs:.0f} |")
PY
done
