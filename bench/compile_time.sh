#!/usr/bin/env bash
# Compile time and peak memory of one small user file (tests/consumer/main.cpp, the
# README example) with each umbrella header included, at -O2, one compiler at a time.
#   bench/compile_time.sh [OUT_CSV]      (default: stdout)
# Target: under 3 s through the light header nlharvest/simulate.hpp.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cxx=${CXX:-g++}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
out=${1:-/dev/stdout}
{
  echo "header,seconds,peak_memory_MB"
  for header in simulate.hpp harmonic_balance.hpp identify.hpp nlharvest.hpp; do
    # the example needs simulate.hpp; the heavier headers are included on top of it
    { echo "#include <nlharvest/$header>"; cat "$root/tests/consumer/main.cpp"; } >"$work/main.cpp"
    /usr/bin/time -f "%e %M" -o "$work/time" "$cxx" -std=c++17 -O2 -I"$root/include" -I/usr/include/eigen3 \
      -c "$work/main.cpp" -o "$work/main.o"
    read -r seconds kb <"$work/time"
    echo "nlharvest/$header,$seconds,$((kb / 1024))"
  done
} >"$work/compile_time.csv"
# the table goes to OUT_CSV (or stdout); the target is read back from the copy in $work, since
# reading /dev/stdout back blocks when stdout is a pipe
cat "$work/compile_time.csv" >"$out"
seconds=$(awk -F, '$1 == "nlharvest/simulate.hpp" {print $2}' "$work/compile_time.csv")
[ -z "$seconds" ] || awk -v s="$seconds" 'BEGIN { printf "target: README example through simulate.hpp in < 3 s: %s (%.2f s)\n", (s < 3 ? "met" : "NOT met"), s }' >&2
