#!/usr/bin/env bash
# The experiment the paper did not publish: Heuristic DDPG against DDPG with Gaussian and with
# OU noise, and against the heuristic alone (mu = 0), over several seeds, on the same trained
# CNN and the same demonstration (taken from a finished push_button run, so only the policy
# learning differs).
#
#   bench/compare_explorers.sh RUN_DIR [SEEDS] [EPISODES] [OUT]
#   e.g. bench/compare_explorers.sh runs/latest 5 100 bench/results/explorers
#
# The robot, camera and DDPG settings are RUN_DIR's own (its pipeline.yaml's `arm`, `camera` and
# `ddpg` components, its `imitate` task and its `heuristic`'s parameters), so the comparison runs
# on the task that run trained for. JOBS (env) runs that many at once (default: the cores). VARIANTS (env)
# chooses what to compare; a variant may carry its noise scale after a colon, for tuning the
# baselines: VARIANTS="gaussian_ddpg:0.1 gaussian_ddpg:0.3 ou_ddpg:0.1 ou_ddpg:0.3" ..., or one
# explorer parameter: "heuristic_ddpg:fade_power=3".
#
# TABLE_ONLY=1 (env) writes the tables and the picture from the runs already in OUT (e.g. while
# a sweep is still running) and starts or removes none.
#
# Writes OUT/<variant>-<seed>/ run folders (with <variant>-<seed>.log and .time: the run's user,
# sys and wall seconds), OUT/table.md (steps until the noise-free evaluation error stays <= 0.5
# cell with the button pressed, final errors, the error over the first 20 training episodes,
# presses; medians over seeds), OUT/runs.md (the same per run, with its CPU and wall seconds) and
# OUT/curves.png (mean and spread of the evaluation error per variant). The runs go seed by seed
# (every variant of seed 1, then of seed 2, ...); a finished run is not run again, so a sweep
# stopped (Ctrl-C, a deadline) continues where it was when started again with the same
# arguments, and the tables and the picture are written from the runs that finished.
#
#   mpirun -np N bench/compare_explorers.sh RUN_DIR ...   # the runs spread over N ranks, one table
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
# A top-level component of RUN_DIR's pipeline, as YAML lines (block style, two-space names).
component() {
  awk -v name="$1" '
    /^components:/ { inside = 1; next }
    /^[^ #]/ { inside = 0; grab = 0 }
    inside && $0 ~ "^  " name ":" { grab = 1; print; next }
    grab && /^  [^ #]/ { grab = 0 }
    grab { print }' "$run/pipeline.yaml"
}
arm=$(component arm)
camera=$(component camera)
ddpg=$(component ddpg)
# The run's task as it is (its reward terms belong to the task, the same for every explorer), or
# the default imitate; the run's heuristic parameters (e.g. the six-joint posture terms), which
# heuristic_ddpg and heuristic_alone use.
task=$(component imitate)
[ -n "$task" ] || task="  imitate: {interface: task, plugin: imitate}"
heuristic_params=$(component heuristic | sed -n 's/^    params: {\(.*\)}$/\1/p')
[ -n "$heuristic_params" ] && heuristic_params=", $heuristic_params"
for c in arm camera ddpg; do
  [ -n "${!c}" ] || { echo "compare_explorers: $run/pipeline.yaml has no '$c' component" >&2; exit 2; }
done
# The run's pipeline.yaml names files relative to its own folder (urdf/...); point at configs/.
arm=$(printf '%s\n' "$arm" | sed "s#urdf: urdf/#urdf: $(realpath configs/urdf)/#")

variants=${VARIANTS:-heuristic_ddpg gaussian_ddpg ou_ddpg heuristic_alone}
# Under mpirun: this process's rank and the job's size (scripts/lib/sweep.sh); below, each rank
# prepares and runs only its own share of the runs.
source scripts/lib/sweep.sh
SWEEP_NAME=compare_explorers
sweep_check_path OUT "$out"
listed=0
jobs=()
# Seed by seed, every variant of a seed before the next seed: a sweep stopped early (the
# deadline, Ctrl-C) has the same seeds for every variant, and its table compares like with like.
for seed in $(seq 1 "$seeds"); do
  for variant in $variants; do
    [ -z "${TABLE_ONLY:-}" ] || continue  # the tables from the runs there: none started, none removed
    name=${variant%%:*}
    scale=""; [ "$name" != "$variant" ] && scale=${variant#*:}
    case $name in
      heuristic_ddpg)  policy=ddpg; explorer=heuristic; with=false ;;
      gaussian_ddpg)   policy=ddpg; explorer=gaussian; with=false ;;
      ou_ddpg)         policy=ddpg; explorer=ou; with=false ;;
      heuristic_alone) policy=zero; explorer=heuristic_steady; with=true ;;  # H_t is the controller: no fade
      *) echo "compare_explorers: unknown variant '$name'" >&2; exit 2 ;;
    esac
    gaussian_sigma=0.2; ou_sigma=0.2; extra=""
    if [[ "$scale" == *=* ]]; then
      extra=", ${scale%%=*}: ${scale#*=}"  # for this variant's explorer only
    elif [ -n "$scale" ]; then
      gaussian_sigma=$scale; ou_sigma=$scale
    fi
    heuristic_extra=""; gaussian_extra=""; ou_extra=""
    case $explorer in
      heuristic|heuristic_steady) heuristic_extra=$extra ;;
      gaussian) gaussian_extra=$extra ;;
      ou) ou_extra=$extra ;;
    esac
    tag=${variant/:/_s}; tag=${tag/=/}
    dir="$out/$tag-$seed"
    # Every run has its index in this fixed order, finished or not, so that the ranks agree on
    # whose it is (scripts/lib/sweep.sh); each rank prepares only its own unfinished ones.
    listed=$((listed + 1))
    sweep_mine $((listed - 1)) || continue
    sweep_finished "$dir" && continue
    sweep_fresh "$dir"
    cat > "$out/$tag-$seed.yaml" <<YAML
name: $tag-$seed
seed: $seed
components:
$arm
$camera
$ddpg
  cnn: {interface: estimator, plugin: imitation_cnn, params: {grid: 5, weights: $weights}}
  zero: {interface: policy, plugin: zero}
  heuristic: {interface: explorer, plugin: heuristic, params: {fade: true$heuristic_params$heuristic_extra}}
  heuristic_steady: {interface: explorer, plugin: heuristic, params: {fade: false$heuristic_params$heuristic_extra}}
  gaussian: {interface: explorer, plugin: gaussian, params: {sigma: $gaussian_sigma$gaussian_extra}}
  ou: {interface: explorer, plugin: ou, params: {sigma: $ou_sigma$ou_extra}}
$task
stages:
  - stage: train_policy
    params: {task: imitate, robot: arm, camera: camera, estimator: cnn, policy: $policy, explorer: $explorer,
             demonstration: $demo, episodes: $episodes, eval_every: 2, eval_episodes: 1,
             evaluate_with_explorer: $with}
YAML
    jobs+=("$out/$tag-$seed.yaml|$dir")
  done
done
# Under mpirun (`mpirun -np N bench/compare_explorers.sh ...`, issue 22): one job, its runs spread
# over the ranks, rank 0 gathers the table once every rank has finished (scripts/lib/sweep.sh).
SWEEP_NAME=compare_explorers sweep_run "$mimic" "$out" "${jobs[@]}"
sweep_writer || exit 0

# The tables, from the runs that finished (summary.json "status": "ok"; a run stopped or still
# going is left out and named under the table), so that a sweep cut short still reports the
# seeds it has. Per run, from its train_policy metrics.csv (columns by name):
# - steps to the threshold: the training environment steps before the first noise-free
#   evaluation from which on every evaluation's true error is <= 0.5 cell and the button was
#   pressed in >= 90% of them ("never" if no such evaluation; the issue counts it as the budget);
# - the final evaluation's true error and presses, the best evaluation's error;
# - the mean true error over the first 20 training episodes (how the arm behaves while it
#   learns, explorer included);
# - the training episodes in which the button was pressed, and the evaluations' presses;
# - the tracking alone: the steps before the first evaluation from which on every one is within
#   0.5 cell, pressed or not (which half of the threshold a variant misses).
# OUT/table.md: medians over the seeds (the lower middle one for an even count); OUT/runs.md:
# every run, with its CPU and wall seconds.
stats_of() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i
                     e = col["eval_true_error_cells_mean"]; b = col["eval_button_success_rate"]
                     tr = col["true_error_cells_mean"]; tb = col["button_success_rate"]; next }
           NR <= 21 && $tr != "" { early += $tr; nearly++ }
           $tb != "" { train_presses += $tb }
           $e != "" { n++; step[n] = $2; err[n] = $e; press[n] = $b
                      if (n == 1 || $e + 0 < best) best = $e + 0 }
           END { reach = "never"; held = 0; presses = 0; good = 1; eval_presses = 0; track = "never"
                 for (i = n; i >= 1; i--) {
                   if (!(err[i] <= 0.5)) good = 0
                   presses += press[i]
                   if (good && presses >= 0.9 * (n - i + 1)) { reach = step[i]; held = n - i + 1 }
                   if (good) track = step[i]
                 }
                 for (i = 1; i <= n; i++) eval_presses += press[i]
                 printf "%s %d %s %s %s %s %g %g %d %s\n", reach, held, (n ? err[n] : "nan"), (n ? press[n] : "nan"),
                        (n ? best : "nan"), (nearly ? early / nearly : "nan"), train_presses, eval_presses, n, track }' "$1"
}
median() { sort -g | awk '{ a[NR] = $1 } END { print (NR ? a[int((NR + 1) / 2)] : "nan") }'; }
unfinished=()
{
  echo "| variant | runs | steps to <= 0.5 cell + button (median) | reached | final eval error, cells (median) | first 20 training episodes, cells (median) | training presses (median) | evaluations pressing (median) | tracking only: steps to <= 0.5 cell (median) | reached |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
  for variant in $variants; do
    tag=${variant/:/_s}; tag=${tag/=/}
    stats=""
    for d in "$out/$tag"-*/; do
      d=${d%/}
      [[ "${d##*-}" =~ ^[0-9]+$ ]] || continue
      if ! { [ -f "$d/summary.json" ] && grep -q '"status": "ok"' "$d/summary.json"; }; then
        unfinished+=("${d##*/}"); continue
      fi
      m="$d/01_train_policy/metrics.csv"
      [ -f "$m" ] || { unfinished+=("${d##*/}"); continue; }
      stats+="$(stats_of "$m")"$'\n'
    done
    runs=$(printf '%s' "$stats" | grep -c . || true)
    reached=$(printf '%s' "$stats" | awk '$1 != "never"' | grep -c . || true)
    med_steps=$(printf '%s' "$stats" | awk '{ print ($1 == "never" ? 1e18 : $1) }' | median | awk '{ print ($1 >= 1e18 ? "never" : $1) }')
    col() { printf '%s' "$stats" | awk -v c="$1" '{ print $c }' | median; }
    if [ "$runs" -eq 0 ]; then echo "| $tag | 0 | - | - | - | - | - | - | - | - |"; continue; fi
    tracked=$(printf '%s' "$stats" | awk '$10 != "never"' | grep -c . || true)
    med_track=$(printf '%s' "$stats" | awk '{ print ($10 == "never" ? 1e18 : $10) }' | median | awk '{ print ($1 >= 1e18 ? "never" : $1) }')
    echo "| $tag | $runs | $med_steps | $reached/$runs | $(col 3) | $(col 6) | $(col 7) | $(col 8) | $med_track | $tracked/$runs |"
  done
  [ ${#unfinished[@]} -eq 0 ] || echo $'\n'"Not finished, left out: ${unfinished[*]}"
} > "$out/table.md"
{
  echo "| run | steps to <= 0.5 cell + button | evaluations from there | final eval error, cells | final eval pressed | best eval error, cells | first 20 training episodes, cells | training presses | evaluations pressing | evaluations | tracking only: steps to <= 0.5 cell | user + sys CPU, s | wall, s |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
  for variant in $variants; do
    tag=${variant/:/_s}; tag=${tag/=/}
    for d in "$out/$tag"-*/; do
      d=${d%/}
      [[ "${d##*-}" =~ ^[0-9]+$ ]] && [ -f "$d/summary.json" ] && grep -q '"status": "ok"' "$d/summary.json" || continue
      [ -f "$d/01_train_policy/metrics.csv" ] || continue
      # The run's time (bash's `time`: user, sys, wall), when this script ran it.
      t="? ?"
      [ -f "$d.time" ] && t=$(tail -n 1 "$d.time" | awk 'NF == 3 { printf "%.1f %.1f", $1 + $2, $3 } NF != 3 { printf "? ?" }')
      stats_of "$d/01_train_policy/metrics.csv" | awk -v run="${d##*/}" -v t="$t" \
        '{ split(t, c, " "); printf "| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", run, $1, $2, $3, $4, $5, $6, $7, $8, $9, $10, c[1], c[2] }'
    done
  done
} > "$out/runs.md"
awk -F' [|] ' 'NR > 2 && $12 ~ /^[0-9.]+$/ { n++; cpu += $12; wall += $13 }
     END { if (n) printf "\n%d runs timed: %.0f s of user + sys CPU (%.1f min), %.0f s of wall summed over the runs\n", n, cpu, cpu / 60, wall }' "$out/runs.md" >> "$out/runs.md"
cat "$out/table.md"
# The picture, from the same finished runs (links in OUT/.curves/<variant>/, one per run).
rm -rf "$out/.curves"
for v in $variants; do
  t=${v/:/_s}; t=${t/=/}
  mkdir -p "$out/.curves/$t"
  for d in "$out/$t"-*/; do
    d=${d%/}
    [[ "${d##*-}" =~ ^[0-9]+$ ]] && [ -f "$d/summary.json" ] && grep -q '"status": "ok"' "$d/summary.json" || continue
    [ -f "$d/01_train_policy/metrics.csv" ] && ln -s "$d/01_train_policy/metrics.csv" "$out/.curves/$t/${d##*-}.csv"
  done
done
build/bin/bench_plot_curves "$out/curves.png" $(for v in $variants; do t=${v/:/_s}; t=${t/=/}; echo "$t=$out/.curves/$t/*.csv"; done) || true
echo "compare_explorers: $out/table.md, $out/runs.md, $out/curves.png"
