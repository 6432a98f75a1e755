#!/usr/bin/env bash
# The whole test suite on a fresh Debian machine: dependencies, release build + tests (once per SIMD
# target the CPU supports), the API reference, a clang 14 build of every target (no tests), an
# aarch64 cross-build with its core tests under qemu-user (tools/cross-aarch64.sh), the
# installed package built into a separate consumer project, the ASan+UBSan build + tests, the
# ThreadSanitizer build of the TBB-parallel tests (on a TSan-built oneTBB), and a short run of every
# fuzzer. The release (g++) and clang builds treat compiler warnings as errors, the API reference
# Doxygen's warnings.
# Usage: bash tools/run-tests.sh [--no-sanitizers]
#   BMM_CI_FUZZ_SECONDS  seconds per fuzz target (default 15; the documented long run is
#                        `bash tools/fuzz.sh`, 600 s per target)
set -euo pipefail
cd "$(dirname "$0")/.."
sanitizers=1
[ "${1:-}" = "--no-sanitizers" ] && sanitizers=0

bash tools/install-deps.sh
jobs=$(nproc)
stage_start=$SECONDS
stage_done() { echo "== $1: $((SECONDS - stage_start)) s"; stage_start=$SECONDS; }

echo "== release build and tests"
cmake --preset release -DBMM_WARNINGS_AS_ERRORS=ON
cmake --build --preset release -j "$jobs"
ctest --preset release
stage_done "release build and tests"

# The suite once more per SIMD target the CPU supports besides the widest (the default run above),
# forced by BMM_SIMD, as Highway runs its tests per target: in quick mode (BMM_TEST_QUICK: fewer seeds
# of the long statistical cases), without two long cases: the reference-tracking comparison
# (statistical; most of its time is the test's own 300k-particle reference filter) and the FIFO
# case's 10 s wait (no kernel in it).
per_target_exclude='^test_tracking_reference:|^test_cli_inputs:a FIFO'
targets=$(./build/release/tools/bmm --version | sed -n 's/^simd: \([a-z0-9]*\) (supported here: \([a-z0-9 ]*\);.*/\2/p')
widest=$(./build/release/tools/bmm --version | sed -n 's/^simd: \([a-z0-9]*\) .*/\1/p')
[ -n "$targets" ] && [ -n "$widest" ] || { echo "run-tests: cannot read the SIMD targets from bmm --version" >&2; exit 1; }
for t in $targets; do
  [ "$t" = "$widest" ] && continue
  echo "== release tests with BMM_SIMD=$t"
  BMM_SIMD=$t BMM_TEST_QUICK=1 ctest --preset release -E "$per_target_exclude"
done
stage_done "release tests per SIMD target ($targets)"

echo "== API reference (Doxygen, warnings fail it)"
cmake --build --preset release --target docs
stage_done "API reference"

echo "== clang 14 build of every target (library, tools, tests, bench, fuzz targets), warnings as errors"
cmake --preset clang-warnings  # the clang-release preset's targets at -O0: only the warnings are wanted
cmake --build --preset clang-warnings -j "$jobs"
stage_done "clang build"

echo "== aarch64: cross-build (g++-aarch64-linux-gnu, arm64 multiarch packages), core tests under qemu-user"
bash tools/cross-aarch64.sh
stage_done "aarch64 cross-build and tests under qemu"

echo "== install, then build a consumer against the installed package"
prefix="$PWD/build/install"
rm -rf "$prefix" build/consumer
cmake --install build/release --prefix "$prefix"
cmake -S tests/consumer -B build/consumer -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix"
cmake --build build/consumer
./build/consumer/consumer docs/cli-examples/dirs6.csv docs/cli-examples/views.csv  # README.md shows this program
./build/consumer/custom_stages  # a user's resampler, fitter and reducer in both filters
# The installed Python package imports from where it was installed, away from the build tree.
(cd /tmp && PYTHONPATH="$(echo "$prefix"/lib/python3*/dist-packages)" /usr/bin/python3 -c \
  "import bmm, sys; assert bmm.__file__.startswith('$prefix'), bmm.__file__; print('python: bmm', bmm.__version__, 'from', bmm.__file__)")
stage_done "install and consumer"

if [ "$sanitizers" = 1 ]; then
  echo "== AddressSanitizer + UndefinedBehaviorSanitizer build and tests"
  cmake --preset asan
  cmake --build --preset asan -j "$jobs"
  ctest --preset asan
  stage_done "ASan+UBSan"

  echo "== ThreadSanitizer: oneTBB from Debian's source built with TSan, then the parallel tests"
  bash tools/tsan-tbb.sh
  cmake --preset tsan
  cmake --build --preset tsan -j "$jobs"  # the library and the parallel tests only (the preset's targets)
  ctest --preset tsan
  stage_done "ThreadSanitizer"

  echo "== fuzzers (clang libFuzzer + ASan + UBSan): seed corpus replay, then ${BMM_CI_FUZZ_SECONDS:-15} s each"
  bash tools/fuzz.sh "${BMM_CI_FUZZ_SECONDS:-15}"
  ctest --preset fuzz  # each seed corpus replayed once more, as CTest tests
  stage_done "fuzz"
fi
echo "run-tests: all passed"
