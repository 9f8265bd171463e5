# shellcheck shell=bash
# Runs `mimic run` jobs on the cores, or spread over the ranks of an MPI job when started under
# mpirun (issue 22); sourced by scripts/sweep and bench/compare_explorers.sh. A caller lists
# every job of the sweep in a fixed order, finished or not, and for each index asks sweep_mine:
# rank r of N deals with jobs r, r + N, ... (so the ranks agree on the shares whatever has
# finished meanwhile); of its own it skips the finished ones (sweep_finished), prepares the
# others (sweep_fresh clears the run folder) and hands them to sweep_run:
#
#   for i in "${!all[@]}"; do sweep_mine "$i" && ! sweep_finished DIR && sweep_fresh DIR && mine+=("YAML|DIR|ARGS"); done
#   SWEEP_NAME=my_sweep sweep_run MIMIC OUT "${mine[@]}"
#   sweep_writer || exit 0        # the other ranks are done; rank 0 writes the tables
#
# Each job is `MIMIC -q run YAML --run-dir DIR ARGS` (ARGS word-split: e.g. "--seed 3"), its
# output in DIR.log and its user, sys and wall seconds in DIR.time; a failed job is named on
# stderr and the others go on. No path may hold a '|' (sweep_check_path). JOBS (env) runs that
# many at once (default: the cores; one under mpirun). Under mpirun every rank then marks its
# share done (OUT/.<job>.rank<r>.done, named by the MPI job so that an earlier job's files are not
# taken for this one's; OUT must be a folder every rank sees), and rank 0 waits for all of them,
# saying every minute which ranks it still waits for.
sweep_rank=${OMPI_COMM_WORLD_RANK:-${PMI_RANK:-}}
sweep_ranks=${OMPI_COMM_WORLD_SIZE:-${PMI_SIZE:-1}}

# True when this process is one rank of several (under mpirun -np N, N > 1).
sweep_under_mpi() { [ -n "$sweep_rank" ] && [ "$sweep_ranks" -gt 1 ]; }

# True on the process that writes the tables: rank 0, or the only process.
sweep_writer() { [ -z "$sweep_rank" ] || [ "$sweep_rank" -eq 0 ]; }

# True when job INDEX (0, 1, ... in the sweep's fixed order) is this rank's to run.
sweep_mine() { ! sweep_under_mpi || [ $(($1 % sweep_ranks)) -eq "$sweep_rank" ]; }

# True when the run in DIR finished (its summary.json says "status": "ok").
sweep_finished() { [ -f "$1/summary.json" ] && grep -q '"status": "ok"' "$1/summary.json"; }

# An empty run folder DIR (a run stopped part-way is started again from its beginning).
sweep_fresh() { rm -rf "$1" && mkdir -p "$1"; }

# Refuses (exit 2) a path that holds the jobs' field separator.
sweep_check_path() {
  case $2 in
    *'|'*) echo "${SWEEP_NAME:-sweep}: $1 '$2': a path with '|' in it is not supported (rename it)" >&2; exit 2 ;;
  esac
}

# The names of the launcher's variables (with them, a mimic would join this MPI job).
sweep_launcher_vars() {
  env | sed -n 's/^\(OMPI_[A-Za-z0-9_]*\|PMIX_[A-Za-z0-9_]*\|PMI_[A-Za-z0-9_]*\|SLURM_NTASKS\)=.*/\1/p' | tr '\n' ' '
}

# Runs a command as a plain process, without the launcher's environment.
sweep_plain() (
  # shellcheck disable=SC2046
  unset $(sweep_launcher_vars)
  "$@"
)

sweep_run() {
  local mimic=$1 out=$2 name=${SWEEP_NAME:-sweep} parallel=${JOBS:-$(nproc)}
  local jobs=("${@:3}")
  local job=${PMIX_NAMESPACE:-${OMPI_MCA_ess_base_jobid:-${PMI_JOBID:-${SLURM_JOB_ID:-job}}}}
  local runs="${#jobs[@]} runs"
  [ ${#jobs[@]} -ne 1 ] || runs="1 run"
  if sweep_under_mpi; then
    rm -f "$out"/.*.rank"$sweep_rank".done
    echo "$name: rank $sweep_rank of $sweep_ranks: $runs to do in $out"
    parallel=1
  else
    echo "$name: $runs to do in $out"
  fi
  [[ "$parallel" =~ ^[1-9][0-9]*$ ]] || { echo "$name: JOBS='$parallel' is not a number of runs at once (1, 2, ...)" >&2; exit 2; }
  # Each run is a plain `mimic run` of its own, not a rank of this job: without the launcher's
  # environment (with it, each mimic would join this MPI job and the ranks' runs would become one).
  export SWEEP_UNSET SWEEP_MIMIC=$mimic
  SWEEP_UNSET=$(sweep_launcher_vars)
  if [ ${#jobs[@]} -gt 0 ]; then
    printf '%s\n' "${jobs[@]}" | xargs -d '\n' -P "$parallel" -I{} bash -c \
      'unset $SWEEP_UNSET; IFS="|" read -r yaml dir extra <<< "$1"; TIMEFORMAT="%U %S %R"
       { time "$SWEEP_MIMIC" -q run "$yaml" --run-dir "$dir" $extra > "$dir.log" 2>&1 || echo "failed: $dir (see $dir.log)" >&3; } 3>&2 2> "$dir.time"' _ {} ||
      true  # a failed run is named above and shows in the tables; the others went on
  fi
  if sweep_under_mpi; then
    touch "$out/.$job.rank$sweep_rank.done"
    sweep_writer || return 0
    local waited=0 r missing
    while [ "$(find "$out" -maxdepth 1 -name ".$job.rank*.done" | wc -l)" -lt "$sweep_ranks" ]; do
      sleep 2
      waited=$((waited + 2))
      if [ $((waited % 60)) -eq 0 ]; then
        missing=""
        for ((r = 0; r < sweep_ranks; r++)); do [ -f "$out/.$job.rank$r.done" ] || missing+=" $r"; done
        echo "$name: rank 0 waits for ranks$missing to finish their runs (in $out, which every rank must see)"
      fi
    done
    rm -f "$out"/."$job".rank*.done
  fi
}
