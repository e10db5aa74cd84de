#!/usr/bin/env bash
# Installs the Debian 12 packages nlharvest needs (run as root, or with sudo available).
# Extra package names as arguments are installed too (the robustness stages add clang's).
#   scripts/setup-debian.sh
#   scripts/setup-debian.sh clang-14 libclang-rt-14-dev
set -euo pipefail
packages=(g++ cmake ninja-build pkg-config
  libeigen3-dev libsundials-dev catch2 libgnuplot-iostream-dev gnuplot-nox
  libboost-iostreams-dev libboost-system-dev libboost-filesystem-dev
  libcli11-dev nlohmann-json3-dev doxygen "$@")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
