#include "workflow/episode_loop.h"

#include <algorithm>
#include <cmath>

#include <mimic/stop.h>
#include <spdlog/spdlog.h>

namespace mimic {

namespace {

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

EpisodeLoop::EpisodeLoop(ComponentSet& components, const LoopComponents& names, const Demonstration* demo,
                         const LoopOptions& options)
    : components_(components),
      names_(names),
      options_(options),
      task_(components.Get<Task>(names.task)),
      robot_(components.Get<Robot>(names.robot)),
      camera_(names.camera.empty() ? nullptr : &components.Get<Camera>(names.camera)),
      estimator_(names.estimator.empty() ? nullptr : &components.Get<PositionEstimator>(names.estimator)),
      policy_(components.Get<Policy>(names.policy)),
      explorer_(names.explorer.empty() ? nullptr : &components.Get<Explorer>(names.explorer)),
      info_(robot_.Info()) {
  if (estimator_ != nullptr && camera_ == nullptr) throw Error("an estimator needs a camera to look through (parameter 'camera')");
  if (camera_ != nullptr) camera_info_ = camera_->Info();
  if (estimator_ != nullptr) grid_ = estimator_->grid();
  auto call = [&](const char* interface, const std::string& name, const char* method) {
    return std::string(interface) + " '" + name + "' (" + components.PluginOf(name) + "): " + method;
  };
  const std::string task_name = "task '" + names.task + "' (" + components.PluginOf(names.task) + ")";
  grab_ = camera_ ? call("camera", names.camera, "Grab") : "";
  locate_ = estimator_ ? call("estimator", names.estimator, "Locate") : "";
  act_ = call("policy", names.policy, "Act");
  perturb_ = explorer_ ? call("explorer", names.explorer, "Perturb") : "";
  apply_ = call("robot", names.robot, "Apply");
  state_ = call("robot", names.robot, "State");
  update_ = call("policy", names.policy, "Update");
  observe_ = task_name + ": Observe";
  step_ = task_name + ": Step";

  TaskSetup setup;
  setup.robot = &info_;
  setup.camera = camera_ ? &camera_info_ : nullptr;
  setup.grid = grid_;
  setup.demonstration = demo;
  const TaskStatus robot_task = robot_.Task();
  setup.robot_task = &robot_task;
  try {
    layout_ = task_.Configure(setup);
  } catch (const std::exception& e) {
    throw Error(task_name + " cannot serve robot '" + names.robot + "'" +
                (camera_ ? ", camera '" + names.camera + "'" : std::string()) + ": " + e.what());
  }
  if (layout_.episode_steps <= 0) {
    throw Error(task_name + ": Configure gave an episode of " + std::to_string(layout_.episode_steps) + " steps");
  }
  if (layout_.ObservationSize() <= 0) throw Error(task_name + ": Configure gave an empty observation");
  streams_ = std::make_unique<LoopStreams>(options.learn ? "/train" : "/eval", layout_, info_, names.camera);
  if (options.stall_timeout_s > 0) {
    ComponentSet* set = &components;
    watchdog_ = std::make_unique<Watchdog>(options.stall_timeout_s,
                                           [set](const std::string&, double) { set->StopRobots(); });
  }
}

std::string EpisodeLoop::Describe() const {
  std::string s = "observation (" + std::to_string(layout_.ObservationSize()) + " values):";
  int at = 0;
  for (const ObservationPart& p : layout_.observation) {
    s += " " + p.name + "[" + std::to_string(at) + (p.size > 1 ? ".." + std::to_string(at + p.size - 1) : "") + "]";
    at += p.size;
  }
  s += "; reward terms:";
  for (const std::string& t : layout_.reward_terms) s += " " + t;
  s += "; episode: " + std::to_string(layout_.episode_steps) + " steps";
  return s;
}

std::string EpisodeLoop::FrameProblem(const Status& grab, const Frame& frame) const {
  if (!grab.ok()) return std::string("failed: ") + ToString(grab.code()) + ": " + grab.message();
  if (frame.image.empty()) return "returned an empty image";
  if (frame.image.type() != CV_8UC3) return "returned an image that is not 8-bit BGR (CV_8UC3)";
  if (frame.image.cols != camera_info_.width || frame.image.rows != camera_info_.height) {
    return "returned a " + std::to_string(frame.image.cols) + "x" + std::to_string(frame.image.rows) +
           " image, but Info() says " + std::to_string(camera_info_.width) + "x" + std::to_string(camera_info_.height);
  }
  return {};
}

std::string EpisodeLoop::EstimateProblem(const Status& locate, const Estimate& e) const {
  if (!locate.ok()) return std::string("failed: ") + ToString(locate.code()) + ": " + locate.message();
  const size_t cells = size_t(grid_) * size_t(grid_);
  if (e.grid != grid_ || e.probs.size() != cells) {
    return "returned " + std::to_string(e.probs.size()) + " cell probabilities on a " + std::to_string(e.grid) +
           "x" + std::to_string(e.grid) + " grid; its grid() is " + std::to_string(grid_);
  }
  for (float p : e.probs) {
    if (!std::isfinite(p) || p < 0) return "returned a cell probability that is " + std::to_string(p);
  }
  if (e.found() && !(e.point.u >= 0 && e.point.u <= 1 && e.point.v >= 0 && e.point.v <= 1)) {
    return "returned a point outside the image (u " + std::to_string(e.point.u) + ", v " +
           std::to_string(e.point.v) + ")";
  }
  return {};
}

void EpisodeLoop::CheckJoints(const JointState& joints) const {
  const size_t n = info_.joints.size();
  if (joints.position.size() != n || joints.velocity.size() != n) {
    throw Error(state_ + " returned " + std::to_string(joints.position.size()) + " positions and " +
                std::to_string(joints.velocity.size()) + " velocities for " + std::to_string(n) + " joints");
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(joints.position[i]) || !std::isfinite(joints.velocity[i])) {
      throw Error(state_ + " returned a joint state that is not finite: joint '" + info_.joints[i].name +
                  "' position " + std::to_string(joints.position[i]) + ", velocity " +
                  std::to_string(joints.velocity[i]));
    }
  }
}

void EpisodeLoop::CheckAction(const std::string& call, const std::vector<double>& action) const {
  if (action.size() != info_.joints.size()) {
    throw Error(call + " returned " + std::to_string(action.size()) + " action values for " +
                std::to_string(info_.joints.size()) + " joints");
  }
  for (size_t i = 0; i < action.size(); ++i) {
    if (!std::isfinite(action[i])) {
      throw Error(call + " returned an action that is not finite: joint '" + info_.joints[i].name + "' " +
                  std::to_string(action[i]) + " (a diverged network?); the robot was stopped, the last checkpoint is kept");
    }
  }
}

void EpisodeLoop::CheckObservation(const std::vector<double>& observation, int64_t t) const {
  const int size = layout_.ObservationSize();
  if (int(observation.size()) != size) {
    throw Error(observe_ + " returned " + std::to_string(observation.size()) + " values at step " + std::to_string(t) +
                "; its layout has " + std::to_string(size));
  }
  size_t i = 0;
  for (const ObservationPart& p : layout_.observation) {
    for (int k = 0; k < p.size; ++k, ++i) {
      if (!std::isfinite(observation[i])) {
        throw Error(observe_ + " returned " + Number(observation[i]) + " in part '" + p.name + "' (value " +
                    std::to_string(k) + ") at step " + std::to_string(t) + ": the observation must be finite");
      }
    }
  }
}

void EpisodeLoop::CheckOutcome(const StepOutcome& o, int64_t t) const {
  if (o.rewards.size() != layout_.reward_terms.size()) {
    throw Error(step_ + " returned " + std::to_string(o.rewards.size()) + " reward terms at step " + std::to_string(t) +
                "; its layout names " + std::to_string(layout_.reward_terms.size()));
  }
  for (size_t i = 0; i < o.rewards.size(); ++i) {
    if (!std::isfinite(o.rewards[i])) {
      throw Error(step_ + " returned reward term '" + layout_.reward_terms[i] + "' = " + Number(o.rewards[i]) +
                  " at step " + std::to_string(t) + ": rewards must be finite");
    }
  }
}

void EpisodeLoop::Glitch(const std::string& component, const std::string& problem, int& in_a_row,
                         EpisodeResult& result) const {
  if (!options_.skip_faults) throw Error(component + " " + problem);
  if (++in_a_row > options_.max_skips) {
    throw Error(component + " " + problem + " (" + std::to_string(in_a_row) + " in a row; max_skips is " +
                std::to_string(options_.max_skips) + ")");
  }
  ++result.skipped;
  spdlog::warn("{} {}; step skipped", component, problem);
}

bool EpisodeLoop::Sense(Frame& frame, Estimate& estimate, int& camera_glitches, int& estimator_glitches,
                        EpisodeResult& result) {
  if (camera_ == nullptr) return true;
  Watchdog* dog = watchdog_.get();
  Status s;
  Frame fresh_frame;
  {
    WatchedCall w(dog, &grab_);
    s = camera_->Grab(fresh_frame);
  }
  if (const std::string problem = FrameProblem(s, fresh_frame); !problem.empty()) {
    Glitch(grab_, problem, camera_glitches, result);  // goes on with the last frame and estimate
    return false;
  }
  camera_glitches = 0;
  frame = std::move(fresh_frame);
  if (estimator_ == nullptr) return true;
  Estimate fresh;
  {
    WatchedCall w(dog, &locate_);
    s = estimator_->Locate(frame, fresh);
  }
  if (const std::string problem = EstimateProblem(s, fresh); !problem.empty()) {
    Glitch(locate_, problem, estimator_glitches, result);
    return false;
  }
  estimator_glitches = 0;
  estimate = std::move(fresh);
  return true;
}

EpisodeResult EpisodeLoop::Run(uint64_t seed, int64_t& total_steps, int64_t budget,
                               const std::function<void(const StepView&)>& on_step) {
  EpisodeResult result;
  result.terms.assign(layout_.reward_terms.size(), 0.0);
  robot_.Reset(seed);
  if (camera_) camera_->Reset(seed ^ 0x5bd1e995ull);
  if (explorer_) explorer_->Reset(seed ^ 0x27d4eb2full);
  task_.Reset(seed ^ 0x165667b1ull);
  Watchdog* dog = watchdog_.get();
  Frame frame;
  Estimate estimate;
  int camera_glitches = 0, estimator_glitches = 0, robot_glitches = 0;
  // The first frame must be good: there is nothing to fall back on.
  {
    const bool skip = options_.skip_faults;
    options_.skip_faults = false;
    try {
      Sense(frame, estimate, camera_glitches, estimator_glitches, result);
    } catch (...) {
      options_.skip_faults = skip;
      throw;
    }
    options_.skip_faults = skip;
  }
  JointState joints;
  {
    WatchedCall w(dog, &state_);
    joints = robot_.State();
  }
  CheckJoints(joints);
  TaskStatus robot_task = robot_.Task();
  TaskInput in;
  in.t = 0;
  in.joints = &joints;
  in.frame = camera_ ? &frame : nullptr;
  in.estimate = estimator_ ? &estimate : nullptr;
  in.robot_task = &robot_task;
  Transition tr;
  {
    WatchedCall w(dog, &observe_);
    task_.Observe(in, tr.observation);
  }
  CheckObservation(tr.observation, 0);
  std::vector<double> action, policy_action;
  Status s;
  const bool streaming = streams_->active();  // nothing is formatted otherwise
  if (streaming) streams_->BeginEpisode();
  Frame frame_before;  // for on_step: the image is shared, not copied
  JointState joints_before;
  for (int64_t t = 0; t < layout_.episode_steps && !StopRequested(); ++t) {
    if (on_step) {
      frame_before = frame;
      joints_before = joints;
    }
    {
      WatchedCall w(dog, &act_);
      policy_.Act(tr.observation, action);
    }
    CheckAction(act_, action);
    if (streaming) policy_action = action;
    if (explorer_) {
      ExploreInput ex;
      ex.observation = &tr.observation;
      ex.joints = &joints;
      ex.robot = estimator_ ? &estimate : nullptr;
      ex.target = task_.Target(in);
      ex.step = t;
      ex.total_steps = total_steps;
      ex.progress = budget > 0 ? std::min(1.0, double(total_steps) / double(budget)) : 1.0;
      {
        WatchedCall w(dog, &perturb_);
        explorer_->Perturb(ex, action);
      }
      CheckAction(perturb_, action);
    }
    for (double& a : action) a = std::clamp(a, -1.0, 1.0);
    {
      WatchedCall w(dog, &apply_);
      s = robot_.Apply(action);
    }
    if (s.code() == Status::Code::kTimeout) {
      Glitch(apply_, std::string("failed: timeout: ") + s.message(), robot_glitches, result);
    } else if (!s.ok()) {
      throw Error(apply_ + " failed: " + ToString(s.code()) + ": " + s.message());
    } else {
      robot_glitches = 0;
    }
    Sense(frame, estimate, camera_glitches, estimator_glitches, result);
    {
      WatchedCall w(dog, &state_);
      joints = robot_.State();
    }
    CheckJoints(joints);
    robot_task = robot_.Task();
    in.t = t + 1;
    in.action = &action;
    StepOutcome outcome;
    {
      WatchedCall w(dog, &step_);
      outcome = task_.Step(in);
    }
    CheckOutcome(outcome, in.t);
    {
      WatchedCall w(dog, &observe_);
      task_.Observe(in, tr.next_observation);
    }
    CheckObservation(tr.next_observation, in.t);
    if (streaming) {
      LoopStreams::StepData d;
      d.t = in.t;
      d.frame = in.frame;
      d.estimate = in.estimate;
      if (camera_ != nullptr) d.target = task_.Target(in);
      d.joints = &joints;
      d.policy_action = &policy_action;
      d.action = &action;
      d.observation = &tr.next_observation;
      d.outcome = &outcome;
      streams_->Step(d);
    }
    double reward = 0;
    for (size_t i = 0; i < outcome.rewards.size(); ++i) {
      reward += outcome.rewards[i];
      result.terms[i] += outcome.rewards[i];
    }
    result.ret += reward;
    if (outcome.success && !result.success) {
      result.success = true;
      result.success_step = t;
    }
    const bool terminated = outcome.terminated || !outcome.failure.empty();
    if (!outcome.failure.empty()) result.failure = outcome.failure;
    if (options_.learn) {
      tr.action = action;
      tr.reward = reward;
      tr.terminal = terminated;  // a time limit is not terminal: DDPG bootstraps through it
      policy_.Observe(tr);
      for (int u = 0; u < options_.updates_per_step; ++u) {
        UpdateStats stats;
        {
          WatchedCall w(dog, &update_);
          stats = policy_.Update();
        }
        for (const auto& [key, value] : stats) {
          if (!std::isfinite(value)) {
            throw Error(update_ + " reports " + key + " = " + std::to_string(value) + " at step " +
                        std::to_string(total_steps) + ": training has diverged (try a lower learning rate); "
                        "the last checkpoint is kept");
          }
        }
        if (!stats.empty()) result.last_update = std::move(stats);
      }
    }
    ++total_steps;
    ++result.steps;
    if (on_step) {
      StepView view;
      view.t = in.t;
      view.frame = in.frame;
      view.estimate = in.estimate;
      view.reward = reward;
      view.frame_before = camera_ ? &frame_before : nullptr;
      view.joints_before = &joints_before;
      view.action = &action;
      view.done = terminated || t + 1 == layout_.episode_steps;
      view.success = outcome.success;
      on_step(view);
    }
    std::swap(tr.observation, tr.next_observation);
    if (terminated) {
      result.terminated = true;
      break;
    }
  }
  robot_.Stop();
  result.metrics = task_.EpisodeMetrics();
  if (result.metrics.size() != layout_.metrics.size()) {
    throw Error("task '" + names_.task + "' (" + components_.PluginOf(names_.task) + "): EpisodeMetrics returned " +
                std::to_string(result.metrics.size()) + " values; its layout names " +
                std::to_string(layout_.metrics.size()));
  }
  if (streaming) streams_->EndEpisode(result);
  return result;
}

}  // namespace mimic
