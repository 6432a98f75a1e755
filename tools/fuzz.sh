#!/usr/bin/env bash
# Fuzzes every libFuzzer target of tests/fuzz (or the ones named) for SECONDS each, two at a time on a
# 2-core machine (BMM_FUZZ_JOBS overrides). Default 600 s = the documented 10-minute run
# (docs/RELIABILITY.md); CI runs `bash tools/fuzz.sh 20`.
#
# Usage: bash tools/fuzz.sh [seconds-per-target] [fuzz_name ...]
#
# Builds the `fuzz` preset (clang 14, -fsanitize=fuzzer,address,undefined) into build/fuzz. The seed
# corpus tests/fuzz/corpus/<name>/ is only read; inputs libFuzzer finds go to build/fuzz/corpus/<name>/
# and a crashing, leaking or hanging input to build/fuzz/artifacts/<name>/ (its reproduction command is
# printed). Exit status 1 if any target found something.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
[[ "$seconds" =~ ^[0-9]+$ ]] || { echo "fuzz.sh: seconds-per-target must be a whole number, got '$seconds'" >&2; exit 2; }
jobs=${BMM_FUZZ_JOBS:-$(nproc)}

targets=("$@")
if ((${#targets[@]} == 0)); then
  for f in tests/fuzz/fuzz_*.cpp; do targets+=("$(basename "$f" .cpp)"); done
fi

cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j "$(nproc)" --target "${targets[@]}"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
bin=build/fuzz/tests/fuzz
mkdir -p build/fuzz/logs

run_one() {
  local name=$1 corpus=${1#fuzz_}
  local work=build/fuzz/corpus/$corpus artifacts=build/fuzz/artifacts/$corpus/
  mkdir -p "$work" "$artifacts"
  # The JSON and CSV readers get a dictionary (tests/fuzz/dict/): brackets, field names, huge numbers, ...
  local dict=()
  case $corpus in
    *_json | sweep_config | text) dict=(-dict=tests/fuzz/dict/json.dict) ;;
    *_csv) dict=(-dict=tests/fuzz/dict/csv.dict) ;;
  esac
  # -timeout: an input slower than 10 s is a hang; -rss_limit_mb: more than 2 GB is a finding too.
  # New inputs go into the first directory (the working copy), the seeds are only read.
  if "$bin/$name" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1 "${dict[@]}" \
       -artifact_prefix="$artifacts" "$work" "tests/fuzz/corpus/$corpus" > "build/fuzz/logs/$name.log" 2>&1; then
    local runs
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "build/fuzz/logs/$name.log" | grep -o '[0-9]*$' || echo "?")
    echo "fuzz: $name: ok, $runs inputs in ${seconds} s"
  else
    echo "fuzz: $name: FOUND A PROBLEM (log build/fuzz/logs/$name.log):"
    grep -E 'ERROR|SUMMARY|postcondition|terminate|what\(\)|Test unit written|runtime error' "build/fuzz/logs/$name.log" | head -n 12
    for a in "$artifacts"*; do [ -e "$a" ] && echo "  reproduce: $bin/$name $a"; done
    return 1
  fi
}

failed=0
running=0
for t in "${targets[@]}"; do
  run_one "$t" &
  running=$((running + 1))
  if ((running >= jobs)); then
    wait -n || failed=1
    running=$((running - 1))
  fi
done
while ((running > 0)); do
  wait -n || failed=1
  running=$((running - 1))
done
if ((failed)); then
  echo "fuzz: some targets found problems" >&2
  exit 1
fi
echo "fuzz: all ${#targets[@]} targets clean (${seconds} s each)"
