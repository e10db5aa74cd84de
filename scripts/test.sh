#!/usr/bin/env bash
# Set up, build, run the whole test suite, then build and run a consumer
# project against the installed package (find_package(nlharvest)).
# Each stage's wall time is printed at the end (where CI spends its time).
set -euo pipefail
cd "$(dirname "$0")/.."
times=()
stage_start=$(date +%s)
# Records the wall time of the stage that just ended, under the name $1.
stage_done() {
  local now
  now=$(date +%s)
  times+=("$(printf '%-10s %5d s' "$1" $((now - stage_start)))")
  stage_start=$now
}
scripts/setup-debian.sh
stage_done setup
# No test runs the benchmarks, so the sanitizer stage compiles them (they must keep
# building) instead of this build, unless that stage is skipped.
bench=OFF; [ "${NLH_SANITIZE:-1}" != 0 ] || bench=ON
# -O2, not CMake's Release -O3: it compiles a test program 10-26 % faster (measured).
scripts/build.sh -DNLH_BUILD_BENCH="$bench" -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG"
stage_done build
ctest --test-dir build --output-on-failure --timeout 900 -j "$(nproc)"
stage_done ctest
stage="$PWD/build/stage"
cmake --install build --prefix "$stage" >/dev/null
cmake -S tests/consumer -B build/consumer -G Ninja -DCMAKE_PREFIX_PATH="$stage" >/dev/null
cmake --build build/consumer >/dev/null
build/consumer/consumer
stage_done consumer
# The API reference from the headers' doc comments; a doc warning fails the run.
cmake --build build --target doc
stage_done doc
# Robustness stages: the tests and apps under ASan + UBSan, then bounded
# libFuzzer runs (clang 14, installed by fuzz.sh). NLH_SANITIZE=0 / NLH_FUZZ=0 skip them.
# The sanitized stage covers the core, records, HB, paper, sweeps, bad input and numerical
# failure with every app (and compiles the benchmarks); the slow identification and rig-fit
# tests run unsanitized above (scripts/sanitize.sh alone sanitizes everything).
apps=$(ls apps/nlh-*.cpp | sed 's|apps/||; s|\.cpp||' | tr '\n' ' ')
benches=$(ls bench/bench_*.cpp | sed 's|bench/||; s|\.cpp||' | tr '\n' ' ')
[ "${NLH_SANITIZE:-1}" = 0 ] || SANITIZE_TARGETS="${SANITIZE_TARGETS:-test_core test_records test_harmonic_balance \
  test_paper test_apps_sweep test_bad_input test_numerical_failure $apps $benches}" scripts/sanitize.sh
stage_done sanitize
[ "${NLH_FUZZ:-1}" = 0 ] || FUZZ_SECONDS="${FUZZ_SECONDS:-20}" scripts/fuzz.sh
stage_done fuzz
printf 'test.sh: %s\n' "${times[@]}"
echo "all tests passed"
