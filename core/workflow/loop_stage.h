// What train_policy and evaluate share: their loop parameters, the checks that a task gets what
// it needs (before anything runs), the demonstration when the task needs one, and the summary of
// noise-free episodes.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <mimic/demonstration.h>

#include "host/stage.h"
#include "workflow/episode_loop.h"

namespace mimic {

// task, robot, camera, estimator, policy, demonstration, on_fault, max_skips, stall_timeout.
void AddLoopParams(ParamSchema& schema);
LoopComponents ReadLoopComponents(const Params& params);
LoopOptions ReadLoopOptions(const Params& params);

// StageInfo::check: a task that needs a camera or an estimator the stage does not name.
std::vector<ParamProblem> CheckLoopStage(const Params& params, const ComponentKindOf& kind_of);
// StageInfo::ready: the robot's command kind and joint count against the task's needs.
std::vector<ParamProblem> LoopStageReady(const Params& params, ComponentSet& components);

// The demonstration, when the task needs one: the stage's `demonstration` file, else the one the
// last demonstrate stage made. nullopt when the task needs none.
std::optional<Demonstration> LoadLoopDemonstration(const StageContext& ctx, const LoopComponents& names);

// Noise-free episodes summarised: the return's mean and standard deviation, the success rate, and
// each task metric's mean over the episodes where it is known (NaN when it never is).
struct EpisodeSummary {
  int64_t episodes = 0;
  double mean_return = 0, std_return = 0, success_rate = 0;
  std::vector<double> metrics;  // per TaskLayout::metrics
};
EpisodeSummary Summarise(const std::vector<EpisodeResult>& results, size_t metrics);

// train_policy's keep_best: whether the evaluation `e` beats the best so far (its success rate and
// mean return; -1 and -inf before the first) by `keep_best_by`: "return" (the higher mean return)
// or "success_then_return" (the higher success rate, then the higher mean return). Equal is not
// better: the first of equals stays.
bool BetterEvaluation(const std::string& keep_best_by, const EpisodeSummary& e, double best_success, double best_return);

// A number as metrics.csv and evaluation.csv write it (8 significant digits); empty when it is
// not finite (not known).
std::string CsvNumber(double value);

}  // namespace mimic
