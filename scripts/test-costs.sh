#!/usr/bin/env bash
# Writes tests/test_costs.txt ("SECONDS<TAB>TEST NAME", costliest first) from measured
# case times: ctest -j then starts the longest cases first (tests/set_test_costs.cmake.in).
#   scripts/test-costs.sh            # the times of the last full ctest run in ${BUILD_DIR:-build}
#   scripts/test-costs.sh ctest.log  # the times in a saved ctest console output
set -euo pipefail
cd "$(dirname "$0")/.."
tab=$(printf '\t')
if [ $# -gt 0 ]; then
  # console lines: "  12/270 Test  #34: NAME ......   Passed   56.78 sec"
  sed -n 's/^ *[0-9][0-9]*\/[0-9][0-9]* Test  *#[0-9][0-9]*: \(.*\) \.\.*[ *]*[A-Za-z][A-Za-z ]* *\([0-9][0-9.]*\) sec$/\2\t\1/p' "$1"
else
  data=${BUILD_DIR:-build}/Testing/Temporary/CTestCostData.txt
  if [ ! -s "$data" ]; then
    echo "test-costs: no $data: run ctest in ${BUILD_DIR:-build} first" >&2
    exit 1
  fi
  # lines "NAME RUNS AVERAGE_SECONDS" (the name may hold spaces), then "---" and the failed cases
  sed -n '/^---$/q; s/^\(.*\) [0-9][0-9]* \([0-9.e+-][0-9.e+-]*\)$/\2\t\1/p' "$data"
fi | sort -t "$tab" -k1,1 -g -r | awk -F '\t' '{printf "%.1f\t%s\n", $1, $2}' >tests/test_costs.txt.tmp
if [ ! -s tests/test_costs.txt.tmp ]; then
  rm -f tests/test_costs.txt.tmp
  echo "test-costs: no case times found" >&2
  exit 1
fi
mv tests/test_costs.txt.tmp tests/test_costs.txt
echo "test-costs: $(wc -l <tests/test_costs.txt) cases -> tests/test_costs.txt"
