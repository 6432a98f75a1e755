#!/bin/bash
# Runs every benchmark program of a build and keeps each one's Google Benchmark JSON.
#
#   tools/bench.sh OUT_DIR [BUILD_DIR] [extra benchmark flags...]
#
# OUT_DIR/<program>.json and OUT_DIR/<program>.txt (console output) per program of
# BUILD_DIR/bench (default build/release). Tables of the medians: tools/bench_report.py OUT_DIR;
# against another run: tools/bench_report.py OUT_DIR --base OTHER_DIR.
# Benchmarks want an otherwise idle machine: other processes on the two cores show as noise.
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: tools/bench.sh OUT_DIR [BUILD_DIR] [benchmark flags...]" >&2
  exit 2
fi
out=$1
build=${2:-build/release}
shift $(( $# >= 2 ? 2 : 1 ))
flags=(--benchmark_repetitions=3 --benchmark_min_time=0.3 "$@")
programs=(bench_kernels bench_bingham bench_sampling bench_mixture bench_mixture_fit
          bench_engine_stages bench_filters bench_latency bench_baselines)
mkdir -p "$out"
for p in "${programs[@]}"; do
  bin="$build/bench/$p"
  if [ ! -x "$bin" ]; then
    echo "tools/bench.sh: $bin is missing (build the release preset first)" >&2
    exit 2
  fi
  echo "$(date -u +%T) $p" >&2
  "$bin" "${flags[@]}" --benchmark_out="$out/$p.json" --benchmark_out_format=json > "$out/$p.txt"
done
