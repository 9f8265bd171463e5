#include "imitate.h"

#include <algorithm>
#include <cmath>

namespace mimic::tasks {

ParamSchema Imitate::Schema() {
  ParamSchema s;
  s.StringList("observe", {"joint_positions", "robot_point", "demo_target", "demo_delta", "phase"},
               "the observation, from the parts the host offers (mimic/observation.h): joint_positions, "
               "joint_velocities, joint_cos_sin, robot_point, robot_confidence, demo_now, demo_target, "
               "demo_delta, phase, robot_values");
  s.Double("tracking_weight", 1.0, "weight of the tracking term (grid cells of image distance to Map_hand[t])")
      .Range(0, 1e6);
  s.String("event", "button_pressed", "the robot's event (TaskStatus::events) that is the goal; empty: none");
  s.String("name", "button", "the goal's name in reward terms and metrics (<name>, <name>_success_rate)");
  s.Double("bonus", 5.0, "reward when the event happens (once per episode)").Range(0, 1e6);
  s.Double("event_from", 0.0, "the earliest phase t/T at which the event counts (the bonus and success): the "
                              "demonstration's own timing, e.g. a press at its end; the robot's first event "
                              "earlier (a button pressed on the way) never counts; 0: any time").Range(0, 1);
  s.Double("effort_weight", 0.0, "weight of an effort term -|a|^2 / n; 0: no such term").Range(0, 1e6);
  s.Double("posture_weight", 0.0, "weight of a posture term -sum_i W_i (x_i - x0_i)^2 / sum_i W_i over the joints' "
                                  "normalised positions x (joint_positions' [-1, 1]), x0 at the episode's start; "
                                  "0: no such term").Range(0, 1e6);
  s.DoubleList("posture_weights", {}, "W per joint for the posture term; empty: 1 for every joint");
  s.Double("travel_weight", 0.0, "weight of a term + travel_weight * min(1, v / travel_scale) per step, v the "
                                 "robot's task value travel_value (how far the button's cap is pushed); 0: none")
      .Range(0, 1e6);
  s.String("travel_value", "button_travel_m", "the robot's task value (TaskStatus::values) the travel term reads");
  s.Double("travel_scale", 0.012, "the value at which the travel term is full (the button's travel, m)").Range(1e-9, 1e9);
  s.Bool("end_on_event", false, "end the episode (terminated) at the event; otherwise it runs to the demonstration's end");
  return s;
}

TaskNeeds Imitate::Needs() {
  TaskNeeds n;
  n.camera = true;
  n.estimator = true;
  n.demonstration = true;
  return n;
}

std::string Imitate::Describe() {
  return "Reward terms: tracking (-grid x image distance to Map_hand[t]), <name> (the bonus at the event),\n"
         "effort (when effort_weight > 0), posture (when posture_weight > 0: the joints' distance from their\n"
         "start), travel (when travel_weight > 0: the button's cap pushed down). Metrics: error_cells_mean, true_error_cells_mean (ground truth,\n"
         "simulation only), <name>_success_rate, <name>_step_mean. Episode: the demonstration's rows - 1 steps.\n"
         "Default observation (n joints): joint_positions[n], robot_point[2], demo_target[2], demo_delta[2], phase[1].";
}

Imitate::Imitate(const ComponentContext& ctx)
    : observe_(ctx.params().GetStrings("observe")),
      event_(ctx.params().GetString("event")),
      name_(ctx.params().GetString("name")),
      bonus_(ctx.params().GetDouble("bonus")),
      tracking_weight_(ctx.params().GetDouble("tracking_weight")),
      effort_weight_(ctx.params().GetDouble("effort_weight")),
      event_from_(ctx.params().GetDouble("event_from")),
      posture_weight_(ctx.params().GetDouble("posture_weight")),
      travel_weight_(ctx.params().GetDouble("travel_weight")),
      travel_scale_(ctx.params().GetDouble("travel_scale")),
      posture_weights_(ctx.params().GetDoubles("posture_weights")),
      travel_value_(ctx.params().GetString("travel_value")),
      end_on_event_(ctx.params().GetBool("end_on_event")) {
  if (name_.empty()) throw Error("component '" + ctx.name() + "': parameter 'name' is empty");
  for (double w : posture_weights_) {
    if (!(w >= 0) || !std::isfinite(w)) {
      throw Error("component '" + ctx.name() + "': posture_weights must be finite and >= 0, not " + std::to_string(w));
    }
  }
}

TaskLayout Imitate::Configure(const TaskSetup& setup) {
  if (setup.demonstration == nullptr || setup.demonstration->size() < 2) {
    throw Error("imitate needs a demonstration of at least two rows");
  }
  if (setup.grid <= 0) throw Error("imitate needs an estimator (the robot's image point)");
  demo_ = setup.demonstration;
  grid_ = setup.grid;
  TaskLayout layout;
  layout.episode_steps = static_cast<int64_t>(demo_->size()) - 1;
  episode_steps_ = layout.episode_steps;
  composer_ = std::make_unique<ObservationComposer>(observe_, setup, layout.episode_steps);
  layout.observation = composer_->layout();
  layout.reward_terms = {"tracking", name_};
  if (effort_weight_ > 0) layout.reward_terms.push_back("effort");
  if (posture_weight_ > 0) {
    joints_ = setup.robot->joints;
    if (!posture_weights_.empty() && posture_weights_.size() != joints_.size()) {
      throw Error("posture_weights has " + std::to_string(posture_weights_.size()) + " values for " +
                  std::to_string(joints_.size()) + " joints");
    }
    if (posture_weights_.empty()) posture_weights_.assign(joints_.size(), 1.0);
    double sum = 0;
    for (double w : posture_weights_) sum += w;
    if (!(sum > 0)) throw Error("posture_weights are all 0");
    layout.reward_terms.push_back("posture");
  }
  if (travel_weight_ > 0) {
    if (setup.robot_task == nullptr || setup.robot_task->values.count(travel_value_) == 0) {
      throw Error("the robot reports no task value '" + travel_value_ + "' for the travel term");
    }
    layout.reward_terms.push_back("travel");
  }
  layout.metrics = {"error_cells_mean", "true_error_cells_mean", name_ + "_success_rate", name_ + "_step_mean"};
  return layout;
}

void Imitate::Reset(uint64_t) {
  composer_->Reset();
  steps_ = 0;
  error_sum_ = true_error_sum_ = 0;
  all_truth_ = demo_->has_truth;
  event_step_ = -1;
  start_.clear();
}

void Imitate::Observe(const TaskInput& in, std::vector<double>& observation) {
  if (posture_weight_ > 0 && in.t == 0 && in.joints != nullptr) {
    start_.resize(joints_.size());
    for (size_t i = 0; i < joints_.size() && i < in.joints->position.size(); ++i) {
      start_[i] = NormalisedJointPosition(joints_[i], in.joints->position[i]);
    }
  }
  observation.clear();
  composer_->Compose(in, observation);
}

std::optional<ImagePoint> Imitate::Target(const TaskInput& in) const {
  return demo_->At(static_cast<size_t>(in.t) + 1);
}

StepOutcome Imitate::Step(const TaskInput& in) {
  composer_->See(in);
  const size_t t = static_cast<size_t>(in.t);
  const ImagePoint& p = composer_->robot_point();
  const ImagePoint& target = demo_->At(t);
  const double distance = std::hypot(p.u - target.u, p.v - target.v) * grid_;
  StepOutcome out;
  out.rewards.push_back(-tracking_weight_ * distance);
  bool event = false;
  if (!event_.empty() && in.robot_task != nullptr) {
    for (const std::string& e : in.robot_task->events) event = event || e == event_;
  }
  // The event's step is in.t - 1 (0-based); too early (before event_from), it is spent.
  if (event && event_step_ < 0 && double(in.t - 1) < event_from_ * double(episode_steps_)) {
    event = false;
    event_step_ = -2;
  }
  const bool first = event && event_step_ == -1;
  out.rewards.push_back(first ? bonus_ : 0.0);
  if (effort_weight_ > 0) {
    double sq = 0;
    if (in.action != nullptr && !in.action->empty()) {
      for (double a : *in.action) sq += a * a;
      sq /= double(in.action->size());
    }
    out.rewards.push_back(-effort_weight_ * sq);
  }
  if (posture_weight_ > 0) {
    double cost = 0, sum = 0;
    for (size_t i = 0; i < joints_.size() && i < start_.size() && i < in.joints->position.size(); ++i) {
      const double d = NormalisedJointPosition(joints_[i], in.joints->position[i]) - start_[i];
      cost += posture_weights_[i] * d * d;
      sum += posture_weights_[i];
    }
    out.rewards.push_back(sum > 0 ? -posture_weight_ * cost / sum : 0.0);
  }
  if (travel_weight_ > 0) {
    double v = 0;
    if (in.robot_task != nullptr) {
      const auto it = in.robot_task->values.find(travel_value_);
      if (it != in.robot_task->values.end() && std::isfinite(it->second)) v = it->second;
    }
    out.rewards.push_back(travel_weight_ * std::clamp(v / travel_scale_, 0.0, 1.0));
  }
  if (first) {
    event_step_ = in.t - 1;  // the step (0-based) during which it happened
    out.success = true;
    out.terminated = end_on_event_;
  }
  ++steps_;
  error_sum_ += distance;
  const Label* truth = in.frame != nullptr ? in.frame->Find(LabelKind::kRobot) : nullptr;
  if (truth != nullptr && demo_->has_truth) {
    const ImagePoint& hand = demo_->TruthAt(t);
    true_error_sum_ += std::hypot(truth->point.u - hand.u, truth->point.v - hand.v) * grid_;
  } else {
    all_truth_ = false;
  }
  return out;
}

std::vector<double> Imitate::EpisodeMetrics() const {
  const double n = steps_ > 0 ? double(steps_) : 1.0;
  return {error_sum_ / n, all_truth_ && steps_ > 0 ? true_error_sum_ / n : NAN, event_step_ >= 0 ? 1.0 : 0.0,
          event_step_ >= 0 ? double(event_step_) : NAN};
}

}  // namespace mimic::tasks
