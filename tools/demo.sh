#!/usr/bin/env bash
# The main job on a fresh Debian machine: install, build the `bmm` tool, reproduce the paper's point on
# generated III-A data (both filters with the paper's best parametrization beside the raw measurements),
# then walk through the Bingham distribution (normalizer, sampling, fitting, product, KL, entropy).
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

# Per-view MAP errors of SMC and M+R beside the raw measurement's, for one generated object.
# $1 object, $2 model flags for both filters, $3 extra M+R flags.
experiment() {
  local object=$1 model=$2 mr_flags=$3
  bmm synth "$object" --seed 1 --out-dir "$object" >/dev/null
  local truth
  truth=$(sed -n 's/.*"orientation": \[\(.*\)\],*/\1/p' "$object/truth.json" | tr -d ' ')
  echo "\$ bmm synth $object --seed 1 --out-dir $object"
  echo "\$ bmm fuse $object/sequence.csv --filter smc $model --truth $truth"
  echo "\$ bmm fuse $object/sequence.csv --filter mr $mr_flags $model --truth $truth"
  # shellcheck disable=SC2086
  bmm fuse "$object/sequence.csv" --filter smc $model --truth "$truth" --seed 1 > "$object/smc.csv"
  # shellcheck disable=SC2086
  bmm fuse "$object/sequence.csv" --filter mr $mr_flags $model --truth "$truth" > "$object/mr.csv"
  sed -n 's/.*"error_deg": *\([^,]*\),*/\1/p' "$object/truth.json" > "$object/raw.txt"
  tail -n +2 "$object/smc.csv" | cut -d, -f6 > "$object/smc.txt"
  tail -n +2 "$object/mr.csv" | cut -d, -f6 > "$object/mr.txt"
  paste -d' ' "$object/raw.txt" "$object/smc.txt" "$object/mr.txt" | awk '
    BEGIN { printf "%5s %12s %12s %12s\n", "view", "raw (deg)", "SMC (deg)", "M+R (deg)" }
    { printf "%5d %12.2f %12.2f %12.2f\n", NR - 1, $1, $2, $3; if (NR > 10) { r += $1; s += $2; m += $3; n++ } }
    END { printf "last ten views, mean: raw %.2f, SMC %.2f, M+R %.2f deg\n", r / n, s / n, m / n }'
  echo
}

echo "# The paper's experiment III-A on generated data (bmm synth: noise with 68% of the errors below 4.4"
echo "# degrees; the filter object is seen +-90/180 degrees off about its symmetry axis in 7 of 20 views)."
echo "# Table II's best parametrization: p_G with kappa -60, alpha (0.95, 0.05); SMC with 100k particles,"
echo "# M+R with N_max = 1. The fused MAP error falls well below the single measurement's."
experiment valve "--model gaussian --kappa -60 --alpha 0.95,0.05" "--nmax 1"
echo "# The 4-fold symmetric filter object with the symmetric model p_S (M+R with N_max = 5, exact"
echo "# mixture-product weights): the raw measurements are up to 180 degrees off, the fused MAP is not."
experiment filter "--model symmetric --kappa -60" "--nmax 5"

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
