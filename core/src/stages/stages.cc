#include "builtin_stages.h"

namespace mimic {

Stage::~Stage() = default;

const std::vector<StageInfo>& BuiltInStages() {
  static const std::vector<StageInfo> stages = {
      RecordStageInfo(), LabelStageInfo(), CollectStageInfo(), TrainEstimatorStageInfo(), DemonstrateStageInfo(),
      TrainPolicyStageInfo(), EvaluateStageInfo(), PreviewStageInfo(), ExerciseStageInfo()};
  return stages;
}

const StageInfo* FindStage(const std::string& name) {
  for (const StageInfo& s : BuiltInStages()) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

std::vector<std::string> StageNames() {
  std::vector<std::string> names;
  for (const StageInfo& s : BuiltInStages()) names.push_back(s.name);
  return names;
}

}  // namespace mimic
