#!/usr/bin/env bash
# Writes tests/test_costs.txt ("SECONDS<TAB>TEST NAME", costliest first) from the times
# ctest recorded in ${BUILD_DIR:-build}: ctest -j then starts the longest cases first
# (tests/set_test_costs.cmake.in). Run after a full `ctest --test-dir build -j2`.
set -euo pipefail
cd "$(dirname "$0")/.."
data=${BUILD_DIR:-build}/Testing/Temporary/CTestCostData.txt
if [ ! -s "$data" ]; then
  echo "test-costs: no $data: run ctest in ${BUILD_DIR:-build} first" >&2
  exit 1
fi
# CTestCostData.txt lines: "NAME RUNS AVERAGE_SECONDS" (the name may hold spaces), then "---".
sed -n '/^---$/q; s/^\(.*\) [0-9][0-9]* \([0-9.e+-][0-9.e+-]*\)$/\2\t\1/p' "$data" |
  sort -t "$(printf '\t')" -k1,1 -g -r | awk -F '\t' '{printf "%.1f\t%s\n", $1, $2}' >tests/test_costs.txt.tmp
mv tests/test_costs.txt.tmp tests/test_costs.txt
echo "test-costs: $(wc -l <tests/test_costs.txt) cases -> tests/test_costs.txt"
