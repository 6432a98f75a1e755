#!/usr/bin/env bash
# The main job on a fresh Debian machine: install, build the `bmm` tool, and walk through the Bingham
# distribution on generated data (normalizer, sampling, fitting, product, KL, entropy).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh >/dev/null
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target bmm_cli >/dev/null
export PATH="$PWD/build/release/tools:$PATH"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"

run() { echo "\$ $*"; "$@"; echo; }

echo "# 1. The normalization constant, exact for every k in [-1e12, 0] (paper eq. 4)"
run bmm normconst --kappa -900,-480,-27
run bmm normconst --kappa -100000,-100000,-100000

echo "# 2. A measurement-noise Bingham rotated 30 degrees about z (paper eq. 15 with kappa = -60)"
c=0.96592582628906831; s=0.25881904510252074
cat > "B.json" <<JSON
{"kappa": [-60, -60, -60], "V": [[0, 1, 0, 0], [0, 0, 1, 0], [-$s, 0, 0, $c], [$c, 0, 0, $s]]}
JSON
echo "\$ cat B.json"; cat "B.json"; echo
echo "\$ bmm sample B.json -n 100000 --seed 1 --method exact > samples.csv   (first 3 rows)"
bmm sample "B.json" -n 100000 --seed 1 --method exact > "samples.csv"
head -4 "samples.csv"; echo
echo "# 3. Fitting the 100,000 samples recovers kappa = -60 and the mode"
run bmm fit "samples.csv"
bmm sample "B.json" -n 100000 --seed 1 --method mh > "samples_mh.csv"
echo "\$ bmm fit samples_mh.csv   (same, from Glover's Metropolis-Hastings sampler)"
bmm fit "samples_mh.csv"; echo

echo "# 4. Fusing two measurements: the product of two Binghams and the log of its integral"
cat > "A.json" <<JSON
{"kappa": [-900, -480, 0], "V": [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 0, 0, 0]]}
JSON
run bmm product "A.json" "B.json"
run bmm kl "A.json" "B.json"
run bmm entropy "B.json"
