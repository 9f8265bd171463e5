// Episodes kept step by step (the evaluate stage's save_episodes), as `mimic export lerobot`
// reads them:
//   DIR/frames/          a mimic dataset (sdk/include/mimic/dataset.h) of the loop camera's frame
//                        before each action, when the loop has a camera
//   DIR/steps.csv        episode_index,frame_index,timestamp,file,state.<joint>...,action.<joint>...,
//                        reward,done,success (one row per step; file, relative to DIR, empty
//                        without a camera)
//   DIR/episodes.json    {"format": "mimic-episodes", "version": 1, "fps", "task", "robot",
//                        "camera", "joints", "reward_terms"}
// Rows are flushed as they are written: a stopped run keeps every step so far. The folder is
// replaced when the stage starts again.
#pragma once

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <mimic/dataset.h>
#include <mimic/task.h>

#include "host/component_set.h"
#include "workflow/episode_loop.h"

namespace mimic {

class EpisodeRecorder {
 public:
  // `task_text`: LeRobot's task string; empty: "mimic task <kind>".
  EpisodeRecorder(const std::filesystem::path& dir, ComponentSet& components, const LoopComponents& names,
                  const TaskLayout& layout, const std::string& task_text);
  void Step(int64_t episode, const StepView& view);

 private:
  std::filesystem::path dir_;
  double fps_ = 30;
  std::unique_ptr<DatasetWriter> frames_;
  std::ofstream steps_;
  int64_t episode_ = -1, frame_index_ = 0;
};

}  // namespace mimic
