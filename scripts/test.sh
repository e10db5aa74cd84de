#!/usr/bin/env bash
# Set up, build, run the whole test suite, then build and run a consumer
# project against the installed package (find_package(nlharvest)).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-debian.sh
scripts/build.sh
ctest --test-dir build --output-on-failure --timeout 900 -j "$(nproc)"
stage="$PWD/build/stage"
cmake --install build --prefix "$stage" >/dev/null
cmake -S tests/consumer -B build/consumer -G Ninja -DCMAKE_PREFIX_PATH="$stage" >/dev/null
cmake --build build/consumer >/dev/null
build/consumer/consumer
echo "all tests passed"
