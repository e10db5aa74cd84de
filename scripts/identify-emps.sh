#!/usr/bin/env bash
# The identification loop on the real EMPS record as a new user runs it: no
# flags (the position controller is fitted from the record), then copies the
# start model's residual surface to scripts/figures/ for the README.
#   scripts/identify-emps.sh [OUT_DIR]      (needs a build in ${BUILD_DIR:-build})
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BUILD_DIR:-build}/apps
out=${1:-out/emps}
"$BIN/nlh-identify" --data tests/data/emps/estimation.csv --out "$out"
cp "$out/residual_surface.png" scripts/figures/emps_residual_surface.png
