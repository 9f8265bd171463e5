# shellcheck shell=bash
# Runs a list of `mimic run` jobs, spread over the ranks of an MPI job when started under mpirun
# (issue 22), on the cores otherwise; sourced by scripts/sweep and bench/compare_explorers.sh.
#
#   SWEEP_NAME=my_sweep sweep_run MIMIC OUT "PIPELINE.yaml|RUN_DIR|EXTRA ARGS" ...
#
# Each job is `MIMIC -q run PIPELINE.yaml --run-dir RUN_DIR EXTRA ARGS`, its output in
# RUN_DIR.log and its user, sys and wall seconds in RUN_DIR.time; a failed job is named on stderr
# and the others go on. JOBS (env) runs that many at once (default: the cores). Under mpirun
# (OpenMPI's or MPICH's environment) rank r takes jobs r, r + N, ..., one at a time, and every
# rank but 0 returns 1 when its share is done ("this rank is finished: exit"); rank 0 returns 0
# once every rank has finished its share (OUT/.<job>.rank<r>.done, named by the MPI job so that
# an earlier job's files are not taken for this one's; OUT must be a folder the ranks share), and
# then writes the tables alone.
sweep_rank=${OMPI_COMM_WORLD_RANK:-${PMI_RANK:-}}
sweep_ranks=${OMPI_COMM_WORLD_SIZE:-${PMI_SIZE:-1}}

# True when this process is one rank of several (under mpirun -np N, N > 1).
sweep_under_mpi() { [ -n "$sweep_rank" ] && [ "$sweep_ranks" -gt 1 ]; }

# True on the process that writes the tables: rank 0, or the only process.
sweep_writer() { [ -z "$sweep_rank" ] || [ "$sweep_rank" -eq 0 ]; }

sweep_run() {
  local mimic=$1 out=$2 name=${SWEEP_NAME:-sweep} jobs=("${@:3}") parallel=${JOBS:-$(nproc)}
  local job=${PMIX_NAMESPACE:-${OMPI_MCA_ess_base_jobid:-${PMI_JOBID:-${SLURM_JOB_ID:-job}}}}
  if sweep_under_mpi; then
    rm -f "$out"/.*.rank"$sweep_rank".done
    local mine=() i
    for i in "${!jobs[@]}"; do [ $((i % sweep_ranks)) -eq "$sweep_rank" ] && mine+=("${jobs[$i]}"); done
    echo "$name: rank $sweep_rank of $sweep_ranks: ${#mine[@]} of ${#jobs[@]} runs in $out"
    jobs=("${mine[@]}")
    parallel=1
  fi
  sweep_writer && echo "$name: ${#jobs[@]} runs to do in $out"
  # Each run is a plain `mimic run` of its own, not a rank of this job: without the launcher's
  # environment (with it, each mimic would join this MPI job and the ranks' runs would become one).
  export SWEEP_UNSET SWEEP_MIMIC=$mimic
  SWEEP_UNSET=$(env | sed -n 's/^\(OMPI_[A-Za-z0-9_]*\|PMIX_[A-Za-z0-9_]*\|PMI_[A-Za-z0-9_]*\|SLURM_NTASKS\)=.*/\1/p' | tr '\n' ' ')
  [ ${#jobs[@]} -eq 0 ] || printf '%s\n' "${jobs[@]}" | xargs -d '\n' -P "$parallel" -I{} bash -c \
    'unset $SWEEP_UNSET; IFS="|" read -r yaml dir extra <<< "$1"; TIMEFORMAT="%U %S %R"
     { time "$SWEEP_MIMIC" -q run "$yaml" --run-dir "$dir" $extra > "$dir.log" 2>&1 || echo "failed: $dir (see $dir.log)" >&3; } 3>&2 2> "$dir.time"' _ {}
  if sweep_under_mpi; then
    touch "$out/.$job.rank$sweep_rank.done"
    [ "$sweep_rank" -eq 0 ] || return 1
    while [ "$(ls "$out"/."$job".rank*.done 2>/dev/null | wc -l)" -lt "$sweep_ranks" ]; do sleep 2; done
    rm -f "$out"/."$job".rank*.done
  fi
  return 0
}
