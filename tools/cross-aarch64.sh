#!/usr/bin/env bash
# Cross-builds bmm for aarch64 on a Debian x86-64 machine and runs its core tests under qemu-user:
# Debian's g++-aarch64-linux-gnu, the arm64 multiarch packages of the compiled dependencies (oneTBB,
# cairo for the CLI; xsimd's CMake package is per architecture too), the header-only ones as they
# are, qemu-user-static to run what was built (the aarch64 preset, cmake/toolchains/aarch64-linux-gnu.cmake;
# CTest and the CLI tests start every aarch64 program through qemu, no binfmt registration needed).
# The SIMD target there is neon. The preset's tests: the math, sampling, mixture, filter, dispatch and
# CLI test programs, in quick mode (BMM_TEST_QUICK), under a time box.
# Usage: bash tools/cross-aarch64.sh [--no-tests]
#   BMM_AARCH64_TEST_SECONDS  time box of the test run under qemu (default 900)
set -euo pipefail
cd "$(dirname "$0")/.."
run_tests=1
[ "${1:-}" = "--no-tests" ] && run_tests=0

sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }

if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  echo "cross-aarch64: adding the arm64 architecture (dpkg --add-architecture arm64)"
  $sudo dpkg --add-architecture arm64
  $sudo apt-get update -qq
fi
packages=(g++-aarch64-linux-gnu qemu-user-static libtbb-dev:arm64 libxsimd-dev:arm64 libcairo2-dev:arm64)
missing=()
for p in "${packages[@]}"; do installed "$p" || missing+=("$p"); done
if ((${#missing[@]})); then
  echo "cross-aarch64: installing ${missing[*]}"
  if ! DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"; then
    $sudo apt-get update -qq
    for p in "${missing[@]}"; do
      DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "$p" ||
        echo "cross-aarch64: the package $p cannot be installed here" >&2
    done
  fi
fi
for p in g++-aarch64-linux-gnu qemu-user-static libtbb-dev:arm64 libxsimd-dev:arm64; do
  installed "$p" || { echo "cross-aarch64: $p is missing: the library cannot be cross-built without it" >&2; exit 1; }
done
if installed libcairo2-dev:arm64; then
  cmake --preset aarch64
  cmake --build --preset aarch64 -j "$(nproc)"
else
  # The CLI draws its PNGs with cairo: without the arm64 package, the library and the non-CLI tests
  # (the preset's target list names the tool, so every target of the reduced build is built).
  echo "cross-aarch64: libcairo2-dev:arm64 is missing: building without the bmm tool and its tests" >&2
  cmake --preset aarch64 -DBMM_BUILD_TOOLS=OFF
  cmake --build build/aarch64 -j "$(nproc)"
fi
if [ -x build/aarch64/tools/bmm ]; then qemu-aarch64-static build/aarch64/tools/bmm --version; fi
[ "$run_tests" = 1 ] || exit 0

seconds=${BMM_AARCH64_TEST_SECONDS:-900}
echo "cross-aarch64: the aarch64 tests under qemu-user, at most $seconds s"
status=0
timeout "$seconds" ctest --preset aarch64 || status=$?
if [ "$status" = 124 ]; then
  echo "cross-aarch64: the tests under qemu did not finish within $seconds s (BMM_AARCH64_TEST_SECONDS)" >&2
fi
exit "$status"
