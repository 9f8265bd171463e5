// Stages: the steps of a pipeline. The host runs whatever stages the program registered at
// start-up (the `mimic` CLI registers the workflow's: collect, train_estimator, demonstrate,
// train_policy, evaluate, ...); each declares a parameter schema like a component.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <mimic/params.h>
#include <mimic/plugin.h>

#include "component_set.h"

namespace mimic {

// What a stage reports; it lands in the run folder's summary.json.
struct StageResult {
  std::map<std::string, double> metrics;  // e.g. {"cell_accuracy": 0.98}
  std::vector<std::string> outputs;       // files written, relative to the stage's folder
  // What later stages may use, by name ("dataset", "weights", "demonstration"): absolute paths.
  std::map<std::string, std::string> artifacts;
  bool stopped = false;                   // ended early by a stop request (Ctrl-C)
};

struct StageContext {
  std::string name;
  const Params& params;
  uint64_t seed;
  std::filesystem::path out_dir;  // the stage's own folder inside the run folder (exists)
  ComponentSet& components;
  StageResult& result;
  // Artifacts published by the stages before this one (a later stage's wins).
  const std::map<std::string, std::string>& artifacts;
  // True when this run continues an interrupted one and this stage's folder holds its earlier
  // work (checkpoints): a stage that can resume should.
  bool resuming = false;
  // The job this process is one rank of (mimic/collective.h): under `mpirun -np N`, a stage
  // whose StageInfo says `collective` runs on every rank with the same context (out_dir is rank
  // 0's folder: only rank 0 writes there); otherwise one rank of one.
  const Collective& collective = SingleProcess();
};

class Stage {
 public:
  virtual ~Stage();
  virtual void Run(StageContext& context) = 0;
};

// The component kind of a component of the pipeline, by instance name (nullptr if none).
using ComponentKindOf = std::function<const ComponentInfo*(const std::string& component)>;

struct StageInfo {
  std::string name;
  std::string summary;
  ParamSchema schema;
  std::function<std::unique_ptr<Stage>()> factory;
  // Optional, at validation (`mimic check`): what the stage's validated parameters and the kinds
  // of the components they name tell before anything is built.
  std::function<std::vector<ParamProblem>(const Params&, const ComponentKindOf&)> check;
  // Optional, once the components are built and before any stage runs (`mimic run`, `mimic
  // check --build`): what the built components tell (a robot's command kind, its joints).
  std::function<std::vector<ParamProblem>(const Params&, ComponentSet&)> ready;
  // Optional, on `--resume`: a stage that finished before is skipped, and this puts back what it
  // left in the built components, from the artifacts it recorded (train_estimator: its best
  // weights into the estimator), so that later stages see what a run never stopped would.
  std::function<void(const Params&, ComponentSet&, const std::map<std::string, std::string>& artifacts)> restore;
  // Under `mpirun -np N`: true, the stage runs on every rank at once and shares its work through
  // StageContext::collective (train_estimator, train_policy); false, it runs on rank 0 while the
  // other ranks wait (collect, demonstrate, evaluate, ...).
  bool collective = false;
};

// The stage catalogue. RegisterStage adds one (a second stage of the same name replaces the
// first); the others read it, in registration order.
void RegisterStage(StageInfo info);
const std::vector<StageInfo>& Stages();
const StageInfo* FindStage(const std::string& name);
std::vector<std::string> StageNames();

}  // namespace mimic
