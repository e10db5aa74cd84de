#!/usr/bin/env bash
# CI stage: builds the tests AND the apps (and the benchmarks, never run here: CI compiles
# them only here) with AddressSanitizer + UndefinedBehaviorSanitizer
# (clang 14: it builds them faster than GCC) into ${ASAN_BUILD_DIR:-build-asan} and runs
# the whole ctest suite there, so the tests that start apps as processes (NLH_BIN) exercise
# sanitized apps too. Any report aborts the offending process and fails the stage.
#   scripts/sanitize.sh                 # everything
#   scripts/sanitize.sh -R bad_input    # extra arguments go to ctest (e.g. a subset)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${ASAN_BUILD_DIR:-build-asan}
JOBS=${JOBS:-$(nproc)}
# -O0: a program compiles in a third to a quarter of its -O1 time, which more than pays for
# the slower test run (measured), and no optimisation removes a faulty access before ASan
# sees it; -g1 gives file:line in reports.
SAN="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
start=$(date +%s)
# clang's sanitizer runtimes; libomp because SUNDIALS' CMake package asks for OpenMP.
scripts/setup-debian.sh clang-14 libclang-rt-14-dev libomp-14-dev
CXX=$(command -v clang++-14 || command -v clang++)
# With SANITIZE_TARGETS the examples are not built, so their ctest cases are not registered.
examples=ON; [ -z "${SANITIZE_TARGETS:-}" ] || examples=OFF
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_CXX_COMPILER="$CXX" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O0 -g1" \
  -DCMAKE_CXX_FLAGS="$SAN" -DCMAKE_EXE_LINKER_FLAGS="$SAN" \
  -DNLH_PCH=ON -DNLH_BUILD_EXAMPLES="$examples" >/dev/null
# SANITIZE_TARGETS limits the build to some programs (CI: the fast tests plus every app,
# which the bad-input test runs as processes); tests of programs not built are skipped.
if [ -n "${SANITIZE_TARGETS:-}" ]; then
  # shellcheck disable=SC2086
  cmake --build "$BUILD_DIR" -j "$JOBS" --target $SANITIZE_TARGETS
  set -- -E _NOT_BUILT "$@"
else
  cmake --build "$BUILD_DIR" -j "$JOBS"
fi
built=$(date +%s)
# detect_leaks: LeakSanitizer runs at exit of every test and app process.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir "$BUILD_DIR" --output-on-failure --timeout 900 -j "$JOBS" "$@"
done_at=$(date +%s)
echo "sanitize: build $((built - start)) s, tests $((done_at - built)) s (ASan + UBSan, clang)"
