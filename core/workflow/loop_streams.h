// What the learning loop publishes on the stream bus (host/streams.h) while it runs, for the
// live view and the MCAP recording. Topics, under /train (train_policy's learning episodes) or
// /eval (noise-free episodes: evaluate, and train_policy's evaluations); JSON messages with
// JSON schemas (docs/user-guide.md, "Streams"):
//   <p>/camera              foxglove.CompressedImage  the loop's camera frame (JPEG)
//   <p>/camera/annotations  foxglove.ImageAnnotations the estimator's point and cell, the task's
//                                                     target (imitate: Map_hand[t]), the truth
//   <p>/estimate            mimic.Estimate            cell, point, confidence, cell probabilities
//   <p>/joint_states        mimic.JointState          names, positions, velocities
//   <p>/action              mimic.Action              mu(s_t), the applied a_t = mu + H_t
//   <p>/observation         mimic.Observation         each part of the task's observation by name
//   <p>/reward              mimic.Reward              the total and every reward term by name
//   <p>/episode             mimic.Episode             at the end of each episode: the return, the
//                                                     terms, success, the task's metrics
// Nothing is formatted while no sink is attached; a camera frame is encoded only when a sink
// takes its channel.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <mimic/task.h>
#include <mimic/types.h>

#include "host/streams.h"

namespace mimic {

struct EpisodeResult;

class LoopStreams {
 public:
  // `prefix`: "/train" or "/eval". `camera`: the loop's camera's name, empty without one.
  LoopStreams(std::string prefix, const TaskLayout& layout, const RobotInfo& robot, std::string camera);

  bool active() const { return StreamBus::Global().active(); }
  void BeginEpisode() { ++episode_; }
  // One step; every pointer may be null (not part of this loop).
  struct StepData {
    int64_t t = 0;
    const Frame* frame = nullptr;
    const Estimate* estimate = nullptr;
    std::optional<ImagePoint> target;
    const JointState* joints = nullptr;
    const std::vector<double>* policy_action = nullptr;  // mu(s_t), before the explorer
    const std::vector<double>* action = nullptr;         // what was applied
    const std::vector<double>* observation = nullptr;    // the observation after the step
    const StepOutcome* outcome = nullptr;
  };
  void Step(const StepData& step);
  void EndEpisode(const EpisodeResult& result);

 private:
  void Declare();
  std::string prefix_;
  TaskLayout layout_;
  std::vector<std::string> joints_;
  std::string camera_;
  int64_t episode_ = 0;
  bool declared_ = false;
  const StreamChannel *image_ = nullptr, *annotations_ = nullptr, *estimate_ = nullptr, *joint_states_ = nullptr,
                      *action_ = nullptr, *observation_ = nullptr, *reward_ = nullptr, *episode_channel_ = nullptr;
};

}  // namespace mimic
