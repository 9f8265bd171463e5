// imitate: the paper's task. The robot's gripper, as the estimator sees it, follows the human's
// demonstrated image path Map_hand[t]; the robot's own event (the button pressed) earns a bonus
// and counts as success. Reward terms, per step t (after the step):
//   tracking = -tracking_weight * grid * |p_robot - Map_hand[t]|   (image distance in grid cells)
//   <bonus>  = +bonus once, at the step the robot reports `event`   (e.g. "button"), when that step's
//              phase t/T is >= event_from (an event earlier, off the demonstration's timing, counts never)
//   effort   = -effort_weight * |a|^2 / n                           (when effort_weight > 0)
//   posture  = -posture_weight * sum_i W_i (x_i - x_i[0])^2 / sum W  (when posture_weight > 0; x the
//              normalised joint positions, x[0] at the episode's start: what the camera cannot see)
//   travel   = +travel_weight * min(1, v / travel_scale)            (when travel_weight > 0; v a robot
//              task value, by default button_travel_m: how far the cap is pushed down)
// The episode is the demonstration: T = its rows - 1 steps; it ends at T (a time limit), or at the
// event when end_on_event.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <mimic/observation.h>
#include <mimic/task.h>

namespace mimic::tasks {

class Imitate : public Task {
 public:
  explicit Imitate(const ComponentContext& context);
  static ParamSchema Schema();
  static TaskNeeds Needs();
  static std::string Describe();

  TaskLayout Configure(const TaskSetup& setup) override;
  void Reset(uint64_t seed) override;
  void Observe(const TaskInput& input, std::vector<double>& observation) override;
  StepOutcome Step(const TaskInput& input) override;
  std::optional<ImagePoint> Target(const TaskInput& input) const override;
  std::vector<double> EpisodeMetrics() const override;

 private:
  std::vector<std::string> observe_;
  std::string event_, name_;  // the robot's event, and the word for it in terms and metrics
  double bonus_, tracking_weight_, effort_weight_, event_from_;
  int64_t episode_steps_ = 1;
  double posture_weight_, travel_weight_, travel_scale_;
  std::vector<double> posture_weights_;
  std::string travel_value_;
  std::vector<JointInfo> joints_;  // for the posture term
  std::vector<double> start_;      // normalised joint positions at t = 0
  bool end_on_event_;
  int grid_ = 5;
  const Demonstration* demo_ = nullptr;
  std::unique_ptr<ObservationComposer> composer_;
  // The episode so far.
  int64_t steps_ = 0;
  double error_sum_ = 0, true_error_sum_ = 0;
  bool all_truth_ = true;
  int64_t event_step_ = -1;
};

}  // namespace mimic::tasks
