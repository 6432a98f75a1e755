#!/usr/bin/env bash
# The whole test suite on a fresh Debian machine: dependencies, release build + tests, the installed
# package built into a separate consumer project, and the ASan+UBSan build + tests.
# Usage: bash tools/run-tests.sh [--no-sanitizers]
set -euo pipefail
cd "$(dirname "$0")/.."
sanitizers=1
[ "${1:-}" = "--no-sanitizers" ] && sanitizers=0

bash tools/install-deps.sh
jobs=$(nproc)

echo "== release build and tests"
cmake --preset release
cmake --build --preset release -j "$jobs"
ctest --preset release

echo "== install, then build a consumer against the installed package"
prefix="$PWD/build/install"
rm -rf "$prefix" build/consumer
cmake --install build/release --prefix "$prefix"
cmake -S tests/consumer -B build/consumer -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix"
cmake --build build/consumer
./build/consumer/consumer

if [ "$sanitizers" = 1 ]; then
  echo "== AddressSanitizer + UndefinedBehaviorSanitizer build and tests"
  cmake --preset asan
  cmake --build --preset asan -j "$jobs"
  ctest --preset asan
fi
echo "run-tests: all passed"
