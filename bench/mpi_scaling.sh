#!/usr/bin/env bash
# train_estimator with 1 and with N MPI ranks (issue 22), alternating, ROUNDS rounds (default
# 3): per run the training images per wall-clock second, the CPU seconds (user + sys of every
# rank) per 1000 images, and the validation accuracy; then the medians and their ratios. The same
# seed and global batch (32) for every run: the figures of two runs with the same N agree.
#   bench/mpi_scaling.sh [N] [OUT]        e.g. bench/mpi_scaling.sh 2 bench/results/mpi
# OUT gets raw.txt and table.md; the run folders go to RUNS (default runs/mpi_scaling).
# The wall-clock ratio needs idle cores; on a shared machine the CPU times are what holds (the
# load average is printed with the table).
set -euo pipefail
cd "$(dirname "$0")/.."
ranks=${1:-2}
out=$(realpath -m "${2:-bench/results/mpi}")
mimic=$(realpath "${MIMIC:-build/bin/mimic}")
rounds=${ROUNDS:-3}
mpirun="mpirun --oversubscribe"
[ "$(id -u)" -eq 0 ] && mpirun="$mpirun --allow-run-as-root"
runs=$(realpath -m "${RUNS:-runs/mpi_scaling}")
mkdir -p "$out" "$runs"
raw="$out/raw.txt"
: > "$raw"
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
for round in $(seq 1 "$rounds"); do
  for n in 1 "$ranks"; do
    dir="$runs/np$n-$round"
    rm -rf "$dir"
    # bash's `time`: user and sys CPU of every process the job ran (the ranks are mpirun's children).
    TIMEFORMAT="%U %S"
    { time $mpirun -np "$n" "$mimic" -q run bench/mpi_estimator.yaml --run-dir "$dir" > "$dir.log" 2>&1; } 2> "$runs/time.txt"
    read -r user sys < "$runs/time.txt"
    # Training frames per epoch and the epochs' seconds (metrics.csv: training and validation).
    frames=$(sed -n 's/.*"train_frames": \([0-9.]*\).*/\1/p' "$dir/summary.json" | head -1)
    awk -F, -v n="$n" -v frames="$frames" -v user="$user" -v sys="$sys" -v dir="$dir" '
      NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
      { seconds += $col["seconds"]; epochs++; acc = $col["val_accuracy"] }
      END { images = frames * epochs
            printf "%d %.1f %.2f %.4f %s\n", n, images / seconds, (user + sys) / images * 1000, acc, dir }' \
      "$dir/02_train_estimator/metrics.csv" | tee -a "$raw"
  done
done
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
{
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc) cores; load average before $load_before, after $load_after"
  echo
  echo "| ranks | images/s (wall clock, epochs incl. validation) | CPU s per 1000 images (all ranks) | validation accuracy | runs |"
  echo "|---|---|---|---|---|"
  for n in 1 "$ranks"; do
    ips=$(awk -v n="$n" '$1 == n { print $2 }' "$raw" | median)
    cpu=$(awk -v n="$n" '$1 == n { print $3 }' "$raw" | median)
    acc=$(awk -v n="$n" '$1 == n { printf "%s ", $4 }' "$raw")
    all=$(awk -v n="$n" '$1 == n { printf "%s ", $2 }' "$raw")
    echo "| $n | $ips (runs: $all) | $cpu | $acc | $(awk -v n="$n" '$1 == n' "$raw" | wc -l) |"
  done
} | tee "$out/table.md"
