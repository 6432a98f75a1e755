#!/usr/bin/env bash
# Regenerates every figure in docs/figures/ from scratch with a built bmm (it builds nothing):
#
#   tools/figures.sh path/to/bmm [OUT_DIR]       (OUT_DIR defaults to docs/figures)
#
# Fig. 1: EGI plots of B(K, V) with mode at the identity, v3 = (0,0,0,1), k1 = k2 = -900 and
#         k3 in {-900, -480, 0} (paper sec. II), n = 100000 rotations of p = (1,1,1)/sqrt 3.
# Fig. 2: an 8-component mixture, two components per fold of a 4-fold symmetry about z, reduced one
#         component at a time with Runnalls' merge (bmm egi --reduce N, N = 8..1).
# Fig. 3: MAP error over the views of `bmm synth valve|filter --seed 1` for the best SMC and M+R
#         settings of Table II, beside the baselines (bmm fuse --filter raw|average|histogram): the raw
#         measurement, the quaternion average and the histogram filter on a 300,000-rotation grid.
# Fig. 4: MAP error over the views of the 20 synthetic bunny and mug sequences (SMC, view model,
#         view kappa -27 for the bunny and -120 for the mug, as in the paper); fig4_*_baselines.png:
#         the per-view mean and median over the 20 sequences of SMC and of the histogram filter with
#         the same view model (raw and average need rotation measurements: none here).
# Tracking: MAP error over the views of a tumbling valve (bmm synth valve --seed 1 --motion tumble,
#         5-15 deg a view, process noise KP = -2000, heavy noise with 10% outlier views, 40 views),
#         SMC and M+R (p_G, kappa -400, alpha (.9, .1)) with the prediction against the same filters
#         on the file without the motion columns (static) and the raw measurement.
# Everything is seeded: the same bmm gives the same PNGs. Needs python3 (reads the synth truth).
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 path/to/bmm [OUT_DIR]" >&2; exit 2; }
bmm=$(realpath "$1")
out=$(realpath -m "${2:-$(dirname "$0")/../docs/figures}")
mkdir -p "$out"
# Outputs are named relative to OUT_DIR, so the JSON summaries hold no absolute paths.
cd "$out"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# SMC particles of Fig. 4 (the paper: 100000); FIG4_PARTICLES=10000 for a quick run.
fig4_particles=${FIG4_PARTICLES:-100000}

# --- Fig. 1 ----------------------------------------------------------------------------------------
# V's columns: v1 = (0,1,0,0), v2 = (0,0,1,0), v3 = (0,0,0,1) (rotations about z), v4 = identity.
for k3 in -900 -480 0; do
  cat > "$work/fig1.json" <<JSON
{"kappa": [-900, -900, $k3], "V": [[0,1,0,0],[0,0,1,0],[0,0,0,1],[1,0,0,0]]}
JSON
  name=fig1_k3_${k3#-}
  [ "$k3" = 0 ] || name=fig1_k3_m${k3#-}
  "$bmm" egi "$work/fig1.json" -n 100000 --seed 1 --title "Fig. 1: k = (-900, -900, $k3), v3 = (0,0,0,1)" \
    -o "$name.png" > "$name.json"
done

# --- Fig. 2 ----------------------------------------------------------------------------------------
# Component (j, s), j = 0..3 the fold, s = +-1: mode R_z(90 j + 10 s deg), K = (-600, -600, -150) with
# v3 the rotation about z (v_i = mode * e_i, e_i = (0,1,0,0), (0,0,1,0), (0,0,0,1)). Weights: the
# folds 0.4, 0.3, 0.2, 0.1 ("roughly" symmetric, so the merge order is not decided by rounding),
# split 0.6 / 0.4 within a fold.
python3 - fig2_mixture.json <<'PY'
import json, math, sys
def mul(a, b):
    w1, x1, y1, z1 = a; w2, x2, y2, z2 = b
    return [w1*w2 - x1*x2 - y1*y2 - z1*z2, w1*x2 + x1*w2 + y1*z2 - z1*y2,
            w1*y2 - x1*z2 + y1*w2 + z1*x2, w1*z2 + x1*y2 - y1*x2 + z1*w2]
components = []
for j, fold in enumerate([0.4, 0.3, 0.2, 0.1]):
    for s, share in ((1, 0.6), (-1, 0.4)):
        t = math.radians(90 * j + 10 * s) / 2
        q = [math.cos(t), 0, 0, math.sin(t)]
        V = [mul(q, e) for e in ([0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1])] + [q]
        components.append({"weight": fold * share, "kappa": [-600, -600, -150], "V": V})
json.dump({"components": components}, open(sys.argv[1], "w"), indent=1)
PY
for n in 8 7 6 5 4 3 2 1; do
  "$bmm" egi fig2_mixture.json --reduce $n -n 100000 --seed 1 \
    --title "Fig. 2: reduced to $n component$([ $n = 1 ] || echo s) (Runnalls)" -o "fig2_reduce_$n.png" \
    > "fig2_reduce_$n.json"
done

# --- Fig. 3 ----------------------------------------------------------------------------------------
truth_of() {  # the true orientation W,X,Y,Z from a synth truth.json
  python3 -c 'import json,sys; print(",".join(repr(v) for v in json.load(open(sys.argv[1]))[sys.argv[2]]))' "$@"
}
for object in valve filter; do
  d=$work/$object
  "$bmm" synth $object --seed 1 --out-dir "$d" > /dev/null
  truth=$(truth_of "$d/truth.json" orientation)
  # Table II's best settings: M+R N_max = 1, alpha (.95, .05), kappa -60; SMC M = 100000, (.90, .10), -27.
  "$bmm" fuse "$d/sequence.csv" --model gaussian --filter mr --nmax 1 --alpha 0.95,0.05 --kappa -60 \
    --truth "$truth" --seed 1 > "$d/mr.csv"
  "$bmm" fuse "$d/sequence.csv" --model gaussian --filter smc --particles 100000 --alpha 0.9,0.1 --kappa -27 \
    --truth "$truth" --seed 1 > "$d/smc.csv"
  # The baselines: raw and average use no model (and no seed); the histogram filter the p_G of M+R.
  "$bmm" fuse "$d/sequence.csv" --filter raw --truth "$truth" > "$d/raw.csv"
  "$bmm" fuse "$d/sequence.csv" --filter average --truth "$truth" > "$d/average.csv"
  "$bmm" fuse "$d/sequence.csv" --model gaussian --filter histogram --alpha 0.95,0.05 --kappa -60 \
    --truth "$truth" > "$d/histogram.csv"
  curves=("$d/raw.csv:raw measurement" "$d/average.csv:quaternion average"
          "$d/histogram.csv:histogram (G=300000, k=-60)" "$d/smc.csv:SMC (M=100000, k=-27)"
          "$d/mr.csv:M+R (Nmax=1, k=-60)")
  files=(mr.csv smc.csv raw.csv average.csv histogram.csv truth.json)
  if [ $object = filter ]; then
    # The 4-fold symmetric model p_S with SMC (Table III) and with the histogram filter.
    "$bmm" fuse "$d/sequence.csv" --model symmetric --filter smc --particles 100000 \
      --alpha 0.45,0.15,0.15,0.15,0.1 --kappa -60 --truth "$truth" --seed 1 > "$d/smc_sym.csv"
    "$bmm" fuse "$d/sequence.csv" --model symmetric --filter histogram \
      --alpha 0.45,0.15,0.15,0.15,0.1 --kappa -60 --truth "$truth" > "$d/histogram_sym.csv"
    curves+=("$d/smc_sym.csv:SMC p_S (k=-60)")
    files+=(smc_sym.csv histogram_sym.csv)
    if cmp -s "$d/histogram.csv" "$d/histogram_sym.csv"; then
      # The same grid rotation in every view (seed 1): one curve, so that neither hides the other.
      curves[2]="$d/histogram.csv:histogram p_G = p_S (G=300000, k=-60)"
    else
      curves+=("$d/histogram_sym.csv:histogram p_S (k=-60)")
    fi
  fi
  "$bmm" plot-errors "${curves[@]}" --log-y --legend-below --title "Fig. 3: $object (bmm synth $object --seed 1)" \
    -o "fig3_$object.png" > "fig3_$object.json"
  mkdir -p "fig3_$object"
  for f in "${files[@]}"; do cp "$d/$f" "fig3_$object/"; done
done

# --- Fig. 4 ----------------------------------------------------------------------------------------
for object in bunny mug; do
  d=$work/$object
  # The paper: kappa -27 off the viewing circle for the bunny, -120 for the mug.
  view_kappa=-27
  [ $object = bunny ] || view_kappa=-120
  "$bmm" synth $object --seed 1 --out-dir "$d" > /dev/null
  curves=()
  for seq in "$d"/seq_*.csv; do
    name=$(basename "$seq" .csv)
    index=$((10#${name#seq_}))
    truth=$(python3 -c 'import json,sys; print(",".join(repr(v) for v in json.load(open(sys.argv[1]))["sequences"][int(sys.argv[2])]["orientation"]))' "$d/truth.json" $index)
    "$bmm" fuse "$seq" --model views --directions "$d/directions.csv" --filter smc --particles "$fig4_particles" \
      --view-kappa $view_kappa --truth "$truth" --seed 1 > "$d/fused_$name.csv"
    "$bmm" fuse "$seq" --model views --directions "$d/directions.csv" --filter histogram \
      --view-kappa $view_kappa --truth "$truth" > "$d/histogram_$name.csv"
    curves+=("$d/fused_$name.csv:${name#seq_}")
  done
  "$bmm" plot-errors "${curves[@]}" --no-legend --title "Fig. 4: $object, 20 sequences (SMC, M=$fig4_particles, k=$view_kappa)" \
    -o "fig4_$object.png" > "fig4_$object.json"
  # Per view, the mean and the median over the 20 sequences, as CSVs view,error_deg for plot-errors.
  python3 - "$d" <<'PY'
import csv, glob, os, statistics, sys
d = sys.argv[1]
for prefix in ("fused", "histogram"):
    per_view = {}
    for path in sorted(glob.glob(os.path.join(d, prefix + "_seq_*.csv"))):
        for row in csv.DictReader(open(path)):
            per_view.setdefault(int(row["view"]), []).append(float(row["error_deg"]))
    for stat, f in (("mean", statistics.fmean), ("median", statistics.median)):
        with open(os.path.join(d, f"{prefix}_{stat}.csv"), "w") as out:
            out.write("view,error_deg\n")
            for v in sorted(per_view):
                out.write(f"{v},{f(per_view[v])!r}\n")
PY
  "$bmm" plot-errors "$d/fused_mean.csv:SMC, mean of 20" "$d/fused_median.csv:SMC, median of 20" \
    "$d/histogram_mean.csv:histogram (G=300000), mean of 20" "$d/histogram_median.csv:histogram (G=300000), median of 20" \
    --log-y --title "Fig. 4: $object, SMC (M=$fig4_particles) vs histogram, k=$view_kappa" \
    -o "fig4_${object}_baselines.png" > "fig4_${object}_baselines.json"
done
# --- Tracking --------------------------------------------------------------------------------------
d=$work/tracking
"$bmm" synth valve --seed 1 --views 40 --motion tumble --process-kappa -2000 --noise heavy --outlier-fraction 0.1 \
  --out-dir "$d" > /dev/null
cut -d, -f1-5 "$d/sequence.csv" > "$d/static.csv"
for filter in smc mr; do
  model=(--model gaussian --kappa -400 --alpha 0.9,0.1 --filter $filter --truth-file "$d/truth.csv" --seed 1)
  "$bmm" fuse "$d/sequence.csv" "${model[@]}" --process-kappa -2000 > "$d/${filter}.csv"
  "$bmm" fuse "$d/static.csv" "${model[@]}" > "$d/${filter}_static.csv"
done
"$bmm" fuse "$d/sequence.csv" --filter raw --truth-file "$d/truth.csv" > "$d/raw.csv"
"$bmm" plot-errors "$d/raw.csv:raw measurement" "$d/smc_static.csv:SMC, static" "$d/mr_static.csv:M+R, static" \
  "$d/smc.csv:SMC with prediction (KP=-2000, k=-400)" "$d/mr.csv:M+R with prediction (KP=-2000, k=-400)" --log-y --legend-below \
  --title "Tracking: a tumbling valve (synth --seed 1)" -o tracking_valve.png > tracking_valve.json
mkdir -p tracking_valve
for f in smc.csv mr.csv smc_static.csv mr_static.csv raw.csv truth.csv truth.json; do cp "$d/$f" tracking_valve/; done

ls -l "$out"/*.png
