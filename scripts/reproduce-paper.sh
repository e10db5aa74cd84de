#!/usr/bin/env bash
# The main job: set up, build, and reproduce the paper into ${1:-out/paper}.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-debian.sh
scripts/build.sh
out=${1:-out/paper}
time build/apps/nlh-paper --out "$out"
echo "paper reproduced into $out"
