#!/usr/bin/env bash
# CI stage: builds the libFuzzer harnesses of tests/fuzz with Debian's clang 14
# (ASan + UBSan) into ${FUZZ_BUILD_DIR:-build-fuzz} and runs each for
# ${FUZZ_SECONDS:-60} s from the seed corpus in tests/fuzz/corpus/<harness>
# (new inputs go to a scratch corpus in the build folder, not into the repo).
# Prints the executions per harness; fails on any crash, leak, timeout or
# sanitizer report, leaving the reproducer in the build folder.
#   scripts/fuzz.sh                      # all harnesses, 60 s each
#   FUZZ_SECONDS=10 scripts/fuzz.sh fuzz_record
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${FUZZ_BUILD_DIR:-build-fuzz}
SECONDS_EACH=${FUZZ_SECONDS:-60}
harnesses=("$@")
[ ${#harnesses[@]} -gt 0 ] || harnesses=(fuzz_record fuzz_parse fuzz_cli)

# clang 14 and its runtime (libFuzzer, sanitizers); the rest comes from scripts/setup-debian.sh.
scripts/setup-debian.sh clang-14 libclang-rt-14-dev
CXX=$(command -v clang++-14 || command -v clang++)

cmake -S tests/fuzz -B "$BUILD_DIR" -G Ninja -DCMAKE_CXX_COMPILER="$CXX" >/dev/null
cmake --build "$BUILD_DIR" -j "${JOBS:-$(nproc)}" --target "${harnesses[@]}"

# Runs harness $1 for SECONDS_EACH s; its exit code goes to $BUILD_DIR/$1.rc.
run_harness() {
  local h=$1 rc=0
  rm -f "$BUILD_DIR/$h.rc"
  mkdir -p "$BUILD_DIR/corpus/$h" "$BUILD_DIR/crashes/$h"
  # -close_fd_mask=3: the apps' error lines would flood the log; -timeout: a hang is a finding.
  "$BUILD_DIR/$h" -max_total_time="$SECONDS_EACH" -timeout=20 -rss_limit_mb=2048 -close_fd_mask=3 \
    -print_final_stats=1 -artifact_prefix="$BUILD_DIR/crashes/$h/" "$BUILD_DIR/corpus/$h" \
    "tests/fuzz/corpus/$h" >"$BUILD_DIR/$h.log" 2>&1 || rc=$?
  echo $rc >"$BUILD_DIR/$h.rc"
}
# Each libFuzzer run uses one core: up to JOBS harnesses run at once, each still for
# SECONDS_EACH s of its own core.
running=0
for h in "${harnesses[@]}"; do
  if [ $running -ge "${JOBS:-$(nproc)}" ]; then
    wait -n
    running=$((running - 1))
  fi
  run_harness "$h" &
  running=$((running + 1))
done
wait

summary=()
failed=0
for h in "${harnesses[@]}"; do
  work="$BUILD_DIR/corpus/$h"
  log="$BUILD_DIR/$h.log"
  rc=$(cat "$BUILD_DIR/$h.rc")
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  crashes=$(find "$BUILD_DIR/crashes/$h" -type f | wc -l)
  if [ "$rc" -ne 0 ]; then
    failed=1
    echo "fuzz: $h FAILED (exit $rc); the end of $log:"
    grep -E "ERROR|runtime error|invariant|SUMMARY|Test unit written|exited" "$log" | head -20 || true
    tail -5 "$log"
  fi
  summary+=("$(printf '%-12s %10s executions in %3s s, %s crash(es), corpus %s inputs' \
    "$h" "${execs:-?}" "$SECONDS_EACH" "$crashes" "$(find "$work" -type f | wc -l)")")
done
printf 'fuzz: %s\n' "${summary[@]}"
exit $failed
