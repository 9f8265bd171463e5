#!/usr/bin/env bash
# The experiment the paper did not publish: Heuristic DDPG against DDPG with Gaussian and with
# OU noise, and against the heuristic alone (mu = 0), over several seeds, on the same trained
# CNN and the same demonstration (taken from a finished push_button run, so only the policy
# learning differs).
#
#   bench/compare_explorers.sh RUN_DIR [SEEDS] [EPISODES] [OUT]
#   e.g. bench/compare_explorers.sh runs/latest 5 40 bench/results/explorers
#
# Writes OUT/<variant>-<seed>/ run folders, OUT/table.md (steps until the noise-free evaluation
# error stays <= 0.5 cell with the button pressed, final errors; medians over seeds) and
# OUT/curves.png (mean and spread of the evaluation error per variant).
set -euo pipefail
cd "$(dirname "$0")/.."
run=$(realpath "${1:?usage: bench/compare_explorers.sh RUN_DIR [SEEDS] [EPISODES] [OUT]}")
seeds=${2:-5}
episodes=${3:-40}
out=$(realpath -m "${4:-bench/results/explorers}")
mimic=${MIMIC:-build/bin/mimic}
weights="$run/02_train_estimator/weights.bin"
demo="$run/03_demonstrate/demonstration.csv"
for f in "$weights" "$demo"; do
  [ -f "$f" ] || { echo "compare_explorers: $f not found: RUN_DIR must be a finished push_button run" >&2; exit 2; }
done
mkdir -p "$out"
urdf=$(realpath configs/urdf/mimic_arm.urdf)

variants="heuristic_ddpg gaussian_ddpg ou_ddpg heuristic_alone"
jobs=()
for variant in $variants; do
  case $variant in
    heuristic_ddpg)  policy=ddpg; explorer=heuristic; with=false ;;
    gaussian_ddpg)   policy=ddpg; explorer=gaussian; with=false ;;
    ou_ddpg)         policy=ddpg; explorer=ou; with=false ;;
    heuristic_alone) policy=zero; explorer=heuristic_steady; with=true ;;  # H_t is the controller: no fade
  esac
  for seed in $(seq 1 "$seeds"); do
    dir="$out/$variant-$seed"
    [ -f "$dir/summary.json" ] && grep -q '"status": "ok"' "$dir/summary.json" && continue
    rm -rf "$dir"
    mkdir -p "$dir"
    cat > "$out/$variant-$seed.yaml" <<YAML
name: $variant-$seed
seed: $seed
components:
  arm:
    interface: robot
    plugin: bullet_arm
    params: {urdf: $urdf, initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0], init_noise: 0.05}
  camera: {interface: camera, plugin: sim_camera, params: {scene: arm, noise: 3.0}}
  cnn: {interface: estimator, plugin: imitation_cnn, params: {grid: 5, weights: $weights}}
  ddpg:
    interface: policy
    plugin: ddpg
    params: {actor_hidden: [128, 128], critic_hidden: [128, 128], batch: 128, warmup: 500, actor_lr: 0.0003}
  zero: {interface: policy, plugin: zero}
  heuristic: {interface: explorer, plugin: heuristic}
  heuristic_steady: {interface: explorer, plugin: heuristic, params: {fade: false}}
  gaussian: {interface: explorer, plugin: gaussian, params: {sigma: 0.2}}
  ou: {interface: explorer, plugin: ou}
stages:
  - stage: train_policy
    params: {robot: arm, camera: camera, estimator: cnn, policy: $policy, explorer: $explorer,
             demonstration: $demo, episodes: $episodes, eval_every: 2, evaluate_with_explorer: $with}
YAML
    jobs+=("$out/$variant-$seed.yaml|$dir")
  done
done
echo "compare_explorers: ${#jobs[@]} runs to do in $out"
printf '%s\n' "${jobs[@]}" | xargs -P "$(nproc)" -I{} bash -c \
  'yaml=${1%%|*}; dir=${1##*|}; '"$mimic"' -q run "$yaml" --run-dir "$dir" > "$dir.log" 2>&1 || echo "failed: $dir (see $dir.log)"' _ {}

# The table: per run, the first evaluation after which every evaluation has error <= 0.5 cell
# and the button pressed; the final evaluation error.
{
  echo "| variant | runs | steps to <= 0.5 cell + button (median) | reached | final eval error, cells (median) |"
  echo "|---|---|---|---|---|"
  for variant in $variants; do
    stats=$(for d in "$out/$variant"-*/; do
      m="$d/01_train_policy/metrics.csv"
      [ -f "$m" ] || continue
      awk -F, 'NR > 1 && $11 != "" { n++; step[n] = $2; err[n] = $11; ok[n] = ($11 <= 0.5 && $13 == 1) }
               END { reach = "never"; for (i = n; i >= 1 && ok[i]; i--) reach = step[i];
                     printf "%s %s\n", reach, (n ? err[n] : "nan") }' "$m"
    done)
    runs=$(echo "$stats" | grep -c . || true)
    reached=$(echo "$stats" | awk '$1 != "never"' | grep -c . || true)
    med_steps=$(echo "$stats" | awk '{ print ($1 == "never" ? 1e18 : $1) }' | sort -g | awk '{ a[NR] = $1 } END { m = a[int((NR + 1) / 2)]; print (m >= 1e18 ? "never" : m) }')
    med_err=$(echo "$stats" | awk '{ print $2 }' | sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }')
    echo "| $variant | $runs | $med_steps | $reached/$runs | $med_err |"
  done
} > "$out/table.md"
cat "$out/table.md"
build/bin/bench_plot_curves "$out/curves.png" $(for v in $variants; do echo "$v=$out/$v-*/01_train_policy/metrics.csv"; done) || true
echo "compare_explorers: $out/table.md, $out/curves.png"
