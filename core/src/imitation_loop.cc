#include "imitation_loop.h"

#include <algorithm>
#include <cmath>

#include <mimic/stop.h>

namespace mimic {

ImitationLoop::ImitationLoop(ComponentSet& components, const LoopComponents& names,
                             const Demonstration& demo, const LoopOptions& options)
    : components_(components),
      names_(names),
      demo_(demo),
      options_(options),
      robot_(components.Get<Robot>(names.robot)),
      camera_(components.Get<Camera>(names.camera)),
      estimator_(components.Get<PositionEstimator>(names.estimator)),
      policy_(components.Get<Policy>(names.policy)),
      explorer_(names.explorer.empty() ? nullptr : &components.Get<Explorer>(names.explorer)),
      info_(robot_.Info()) {
  if (demo.size() < 2) throw Error("the demonstration is shorter than two steps");
}

int ImitationLoop::ObservationSize() const { return int(info_.joints.size()) + 7; }

void ImitationLoop::Observe(const JointState& joints, const ImagePoint& robot, size_t t,
                            std::vector<double>& out) const {
  out.clear();
  for (size_t i = 0; i < info_.joints.size(); ++i) {
    const JointInfo& j = info_.joints[i];
    const double q = joints.position[i];
    if (j.type == JointType::kContinuous || !(j.upper > j.lower)) {
      out.push_back(std::remainder(q, 2 * M_PI) / M_PI);
    } else {
      out.push_back(2.0 * (q - 0.5 * (j.lower + j.upper)) / (j.upper - j.lower));
    }
  }
  const ImagePoint& target = demo_.At(t + 1);
  out.insert(out.end(), {robot.u, robot.v, target.u, target.v, target.u - robot.u, target.v - robot.v,
                         double(t) / double(demo_.size() - 1)});
}

EpisodeResult ImitationLoop::Run(uint64_t seed, int64_t& total_steps, int64_t budget,
                                 const std::function<void(size_t, const Frame&, const StepRecord&)>& on_step) {
  EpisodeResult result;
  robot_.Reset(seed);
  camera_.Reset(seed ^ 0x5bd1e995ull);
  if (explorer_) explorer_->Reset(seed ^ 0x27d4eb2full);
  const int grid = demo_.grid;
  Frame frame;
  Estimate estimate;
  components_.Check(names_.camera, camera_.Grab(frame));
  components_.Check(names_.estimator, estimator_.Locate(frame, estimate));
  ImagePoint robot_point = estimate.found() ? estimate.point : ImagePoint();
  JointState joints = robot_.State();
  Transition tr;
  std::vector<double> action;
  const size_t steps = demo_.size() - 1;
  result.has_truth = demo_.has_truth;
  for (size_t t = 0; t < steps && !StopRequested(); ++t) {
    Observe(joints, robot_point, t, tr.observation);
    policy_.Act(tr.observation, action);
    if (explorer_) {
      ExploreInput in;
      in.observation = &tr.observation;
      in.joints = &joints;
      in.robot = &estimate;
      in.target = demo_.At(t + 1);
      in.step = int64_t(t);
      in.total_steps = total_steps;
      in.progress = budget > 0 ? std::min(1.0, double(total_steps) / double(budget)) : 1.0;
      explorer_->Perturb(in, action);
    }
    for (double& a : action) a = std::isfinite(a) ? std::clamp(a, -1.0, 1.0) : 0.0;
    components_.Check(names_.robot, robot_.Apply(action));
    components_.Check(names_.camera, camera_.Grab(frame));
    components_.Check(names_.estimator, estimator_.Locate(frame, estimate));
    if (estimate.found()) robot_point = estimate.point;  // else: where it was last seen
    joints = robot_.State();
    const TaskStatus task = robot_.Task();

    StepRecord rec;
    rec.robot = robot_point;
    const ImagePoint& target = demo_.At(t + 1);
    const double distance = std::hypot(robot_point.u - target.u, robot_point.v - target.v) * grid;
    rec.reward = -distance;
    for (const std::string& e : task.events) {
      if (e == "button_pressed") rec.reward += options_.button_bonus;
    }
    if (task.success && !result.pressed) {
      result.pressed = true;
      result.press_step = int64_t(t);
    }
    if (const Label* l = frame.Find(LabelKind::kRobot); l && demo_.has_truth) {
      rec.robot_truth = l->point;
      rec.has_truth = true;
      const ImagePoint& truth = demo_.TruthAt(t + 1);
      result.true_error_cells += std::hypot(l->point.u - truth.u, l->point.v - truth.v) * grid;
    } else {
      result.has_truth = false;
    }
    result.ret += rec.reward;
    result.error_cells += distance;

    if (options_.learn) {
      tr.action = action;
      tr.reward = rec.reward;
      Observe(joints, robot_point, t + 1, tr.next_observation);
      tr.terminal = false;  // episodes end on time, not in a terminal state
      policy_.Observe(tr);
      for (int u = 0; u < options_.updates_per_step; ++u) {
        UpdateStats s = policy_.Update();
        if (!s.empty()) result.last_update = std::move(s);
      }
    }
    ++total_steps;
    if (on_step) on_step(t, frame, rec);
    result.steps.push_back(rec);
  }
  robot_.Stop();
  const double n = std::max<size_t>(1, result.steps.size());
  result.error_cells /= n;
  result.true_error_cells /= n;
  return result;
}

}  // namespace mimic
