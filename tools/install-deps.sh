#!/usr/bin/env bash
# Installs the Debian packages bmm builds with. Idempotent: installs only what is missing.
set -euo pipefail
# clang + libclang-rt-14-dev: the fuzz preset (libFuzzer, ASan, UBSan runtimes); dpkg-dev, xz-utils,
# debian-archive-keyring: tools/tsan-tbb.sh fetches and unpacks Debian's oneTBB source package;
# doxygen: the API reference (the `docs` target); python3-dev, pybind11-dev, python3-numpy,
# python3-pytest, python3-matplotlib: the Python package (tools/python), its tests (the docs' tutorial
# draws with matplotlib) and tools/figures.py; pkg-config, libcairo2-dev,
# fonts-dejavu-core: the PNG figures of bmm egi and plot-errors (cairo, found by pkg-config; their text
# in the sans-serif face, DejaVu Sans).
packages=(cmake ninja-build g++ clang libclang-rt-14-dev doxygen pkg-config
          libeigen3-dev libtbb-dev libxsimd-dev libpcg-cpp-dev libbenchmark-dev doctest-dev
          nlohmann-json3-dev libcli11-dev libopenmpi-dev openmpi-bin libcairo2-dev fonts-dejavu-core
          dpkg-dev xz-utils debian-archive-keyring
          python3-dev pybind11-dev python3-numpy python3-pytest python3-matplotlib)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  echo "install-deps: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all ${#packages[@]} packages present"
fi
