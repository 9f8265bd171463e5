// The learning loop, the same for every task: (frame -> estimator ->) the task's observation ->
// policy -> explorer (a_t = mu(s_t) + H_t) -> robot -> (frame -> estimator ->) the task's reward
// terms and termination -> replay -> update. train_policy runs it with learning; evaluate
// without exploration or learning. What is observed and rewarded belongs to the task component;
// the camera and the estimator take part only when the stage names them.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <mimic/camera.h>
#include <mimic/explorer.h>
#include <mimic/policy.h>
#include <mimic/position_estimator.h>
#include <mimic/robot.h>
#include <mimic/task.h>

#include "host/component_set.h"
#include "host/watchdog.h"
#include "workflow/loop_streams.h"

namespace mimic {

// The components of one loop, by instance name; camera, estimator and explorer may be empty.
struct LoopComponents {
  std::string task, robot, camera, estimator, policy, explorer;
};

struct LoopOptions {
  bool learn = true;
  int updates_per_step = 1;
  // What a glitch does: a camera frame that is late or malformed, an estimate that is not a
  // probability map, a robot command the device answered late. "stop": the run fails, naming the
  // component and its plugin. "skip": the step goes on with the last good frame or estimate (the
  // command is not resent), up to max_skips in a row. A robot state, an action, an observation
  // or a reward that is not finite always stops: nothing sensible can be done with it.
  bool skip_faults = false;
  int max_skips = 5;
  double stall_timeout_s = 0.0;  // > 0: a plugin call that has not returned after this is fatal
};

// What one step shows, for a stage's pictures (valid during the callback only).
struct StepView {
  int64_t t = 0;                       // steps taken, >= 1
  const Frame* frame = nullptr;        // with a camera
  const Estimate* estimate = nullptr;  // with an estimator
  double reward = 0;
  // The step as a dataset row (LeRobot's alignment): what was seen and the joints before the
  // action, the action applied, and whether the episode ends here.
  const Frame* frame_before = nullptr;        // with a camera
  const JointState* joints_before = nullptr;
  const std::vector<double>* action = nullptr;
  bool done = false;
  bool success = false;                       // the task reported success at this step
};

struct EpisodeResult {
  double ret = 0;                   // the sum of every reward term
  std::vector<double> terms;        // each reward term summed over the episode
  int64_t steps = 0;
  bool success = false;             // the task reported success at some step
  int64_t success_step = -1;        // the first such step (0-based)
  bool terminated = false;          // ended by the task, not the time limit
  std::string failure;              // the task's reason, when it failed
  std::vector<double> metrics;      // the task's EpisodeMetrics, per TaskLayout::metrics
  int64_t skipped = 0;              // glitches skipped (skip_faults)
  UpdateStats last_update;
};

class EpisodeLoop {
 public:
  // Configures the task with what the loop offers. `demonstration` is null unless the task needs
  // one. Throws mimic::Error naming the task when it cannot serve them.
  EpisodeLoop(ComponentSet& components, const LoopComponents& names, const Demonstration* demonstration,
              const LoopOptions& options);

  const TaskLayout& layout() const { return layout_; }
  // One episode of at most layout().episode_steps steps. `total_steps` counts across episodes;
  // `budget` is the training length (progress = total_steps / budget fades the explorer).
  EpisodeResult Run(uint64_t seed, int64_t& total_steps, int64_t budget,
                    const std::function<void(const StepView&)>& on_step = {});

  // The layout as log lines ("observation (11): joint_positions[2] ...").
  std::string Describe() const;

 private:
  // The checks on what each plugin returns; each returns an empty string when all is well.
  std::string FrameProblem(const Status& grab, const Frame& frame) const;
  std::string EstimateProblem(const Status& locate, const Estimate& estimate) const;
  void CheckJoints(const JointState& joints) const;  // throws
  void CheckAction(const std::string& call, const std::vector<double>& action) const;  // throws
  void CheckObservation(const std::vector<double>& observation, int64_t t) const;  // throws
  void CheckOutcome(const StepOutcome& outcome, int64_t t) const;  // throws
  // A glitch of `component`: throws (stop) or counts it (skip) and returns.
  void Glitch(const std::string& component, const std::string& problem, int& in_a_row, EpisodeResult& result) const;
  // Grabs and locates; false if a glitch was skipped (frame/estimate keep their last good value).
  bool Sense(Frame& frame, Estimate& estimate, int& camera_glitches, int& estimator_glitches, EpisodeResult& result);

  ComponentSet& components_;
  LoopComponents names_;
  LoopOptions options_;
  Task& task_;
  Robot& robot_;
  Camera* camera_;
  PositionEstimator* estimator_;
  Policy& policy_;
  Explorer* explorer_;
  RobotInfo info_;
  CameraInfo camera_info_;
  int grid_ = 0;
  TaskLayout layout_;
  std::unique_ptr<Watchdog> watchdog_;
  std::unique_ptr<LoopStreams> streams_;  // what each step shows on the stream bus
  // What the watchdog and the messages call each call ("camera 'cam' (sim_camera): Grab").
  std::string grab_, locate_, act_, perturb_, apply_, state_, update_, observe_, step_;
};

}  // namespace mimic
