#!/usr/bin/env bash
# train_estimator under mpirun (issue 22): ranks x threads configurations, alternating, ROUNDS
# rounds (default 3). Per run: the training images per wall-clock second of the epochs
# (validation included), the CPU seconds (user + sys of every rank, the whole job) per 1000
# training images, and the validation accuracy; then the medians. The same seed and global batch
# (32) for every run: two runs of the same configuration give the same figures.
#   bench/mpi_scaling.sh [CONFIGS] [OUT]     e.g. bench/mpi_scaling.sh "1x1 2x1 1x2" bench/results/mpi
# A configuration is RANKSxTHREADS: "2x1" is mpirun -np 2 with one thread a rank (each rank bound
# to its core, OpenMPI's default), "1x2" one rank with two threads (not bound: --bind-to none).
# CHRT=1 runs every job at real-time priority (chrt -f 1, as root): the other processes of a
# shared machine wait, so the figures are near those of idle cores (keep such runs short).
# OUT gets raw.txt and table.md (with the load average); the run folders go to RUNS.
set -euo pipefail
cd "$(dirname "$0")/.."
configs=${1:-"1x1 2x1 1x2"}
out=$(realpath -m "${2:-bench/results/mpi}")
mimic=$(realpath "${MIMIC:-build/bin/mimic}")
rounds=${ROUNDS:-3}
mpirun="mpirun --oversubscribe"
[ "$(id -u)" -eq 0 ] && mpirun="$mpirun --allow-run-as-root"
prefix=()
[ -n "${CHRT:-}" ] && prefix=(chrt -f "$CHRT")
runs=$(realpath -m "${RUNS:-runs/mpi_scaling}")
mkdir -p "$out" "$runs"
raw="$out/raw.txt"
: > "$raw"
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
for round in $(seq 1 "$rounds"); do
  for config in $configs; do
    n=${config%x*} threads=${config#*x}
    dir="$runs/$config-$round"
    rm -rf "$dir"
    # The pipeline with the CNN's thread count set.
    sed "s/params: {grid: 5}/params: {grid: 5, threads: $threads}/" bench/mpi_estimator.yaml > "$runs/$config.yaml"
    bind=()
    [ "$n" -eq 1 ] && [ "$threads" -gt 1 ] && bind=(--bind-to none)
    # bash's `time`: user and sys CPU of every process the job ran (the ranks are mpirun's children).
    TIMEFORMAT="%U %S"
    { time "${prefix[@]}" $mpirun "${bind[@]}" -np "$n" "$mimic" -q run "$runs/$config.yaml" --run-dir "$dir" > "$dir.log" 2>&1; } 2> "$runs/time.txt"
    read -r user sys < "$runs/time.txt"
    frames=$(sed -n 's/.*"train_frames": \([0-9.]*\).*/\1/p' "$dir/summary.json" | head -1)
    awk -F, -v config="$config" -v frames="$frames" -v user="$user" -v sys="$sys" -v dir="$dir" '
      NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
      { seconds += $col["seconds"]; epochs++; acc = $col["val_accuracy"] }
      END { images = frames * epochs
            printf "%s %.1f %.2f %.4f %s\n", config, images / seconds, (user + sys) / images * 1000, acc, dir }' \
      "$dir/02_train_estimator/metrics.csv" | tee -a "$raw"
  done
done
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
first=${configs%% *}
base=$(awk -v c="$first" '$1 == c { print $2 }' "$raw" | median)
{
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc) cores; ${CHRT:+chrt -f $CHRT; }load average before $load_before, after $load_after"
  echo
  echo "| ranks x threads | images/s, epochs (median; the runs) | vs $first | CPU s per 1000 images, all ranks (median) | validation accuracy (the runs) |"
  echo "|---|---|---|---|---|"
  for config in $configs; do
    ips=$(awk -v c="$config" '$1 == c { print $2 }' "$raw" | median)
    cpu=$(awk -v c="$config" '$1 == c { print $3 }' "$raw" | median)
    acc=$(awk -v c="$config" '$1 == c { printf "%s ", $4 }' "$raw")
    all=$(awk -v c="$config" '$1 == c { printf "%s ", $2 }' "$raw")
    echo "| $config | $ips ($all) | $(awk -v a="$ips" -v b="$base" 'BEGIN { printf "%.2fx", a / b }') | $cpu | $acc |"
  done
} | tee "$out/table.md"
