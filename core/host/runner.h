// Running a validated pipeline: build its components in dependency order, run its stages, and
// keep the run folder true at every moment.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "component_set.h"
#include "job.h"
#include "registry.h"
#include "validate.h"

namespace mimic {

// Exit statuses of `mimic run` (documented in docs/cli.md).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;    // a component or stage failed at run time
inline constexpr int kExitInvalid = 2;   // the pipeline or the command line is wrong
inline constexpr int kExitStopped = 130;  // stopped by SIGINT/SIGTERM; outputs so far are kept

struct RunOptions {
  std::filesystem::path runs_root = "runs";
  std::filesystem::path run_dir;  // exact folder; empty: a new one under runs_root
  // Continue the run in run_dir: stages that finished are skipped (their artifacts kept), the
  // interrupted one is started again in its folder and may pick up its checkpoint.
  bool resume = false;
  // The MPI job this process is one rank of (job.h); null: a job of one. Rank 0 owns the run
  // folder, its log and summary.json; the others write only their shard log (log.rank<N>.txt),
  // run the stages marked `collective` with rank 0 and wait while it runs the others.
  const Collective* collective = nullptr;
  // What this rank's collective calls cost since the last call (job.h's Job::TakeStats), asked
  // after each stage that runs on every rank: its log says it, and rank 0's summary.json too (the
  // stage's "mpi": calls, seconds, waiting_seconds). Empty: not asked.
  std::function<CollectiveStats()> collective_stats;
  // Called when every rank knows the job ends with the status RunPipeline returns (done, or
  // stopped where the ranks agreed): the job can then end cleanly (Job::End(0)) whatever it is.
  std::function<void()> agreed_end;
  // Called once the run folder exists, before any component is built: attaches the run's stream
  // sinks (MCAP recording, live view) to StreamBus::Global(). The caller closes them after.
  std::function<void(const std::filesystem::path& run_dir)> open_streams;
};

// Builds every component of `pipeline` into `out`, in order. Throws mimic::Error naming the
// component, its plugin kind and library on the first failure. `run_dir` is what each
// component's ComponentContext::run_dir() says (empty outside a run).
// `collective` is what each ComponentContext::collective() says; on a rank other than 0 every
// component's seed is mixed with the rank (each rank its own world, noise, replay sampling).
void BuildComponents(const ValidatedPipeline& pipeline, ComponentSet& out,
                     const std::filesystem::path& run_dir = {}, const Collective* collective = nullptr);
// Builds only the components named in `only` and those they depend on (for tools that need one
// camera or one estimator of a pipeline, such as `mimic record` and `mimic label --auto`).
void BuildComponents(const ValidatedPipeline& pipeline, ComponentSet& out, const std::vector<std::string>& only,
                     const std::filesystem::path& run_dir = {}, const Collective* collective = nullptr);
// Every stage's `ready` check (StageInfo) against the built components: each problem as a
// diagnostic at its parameter's line and column. Empty: every stage can run.
std::vector<Diagnostic> CheckReady(const ValidatedPipeline& pipeline, ComponentSet& components);

// Runs `pipeline`; returns an exit status above. Prints the run folder's path at the end.
int RunPipeline(const ValidatedPipeline& pipeline, const RunOptions& options);

}  // namespace mimic
