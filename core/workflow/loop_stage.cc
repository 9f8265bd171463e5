#include "workflow/loop_stage.h"

#include <mimic/files.h>

#include <cmath>
#include <cstdio>
#include <optional>

namespace mimic {

void AddLoopParams(ParamSchema& s) {
  s.Component("task", Interface::kTask, "what the robot is asked to do: observation, reward terms, episode end "
                                        "(e.g. imitate: follow the demonstration)");
  s.Component("robot", Interface::kRobot, "the robot that acts");
  s.Component("camera", Interface::kCamera, "the camera that sees the robot, for tasks that need one").Optional();
  s.Component("estimator", Interface::kEstimator, "finds the robot's gripper in the camera's frames, for tasks that "
                                                  "need one").Optional();
  s.Component("policy", Interface::kPolicy, "the policy (ddpg)");
  s.Path("demonstration", "Map_hand CSV for tasks that need a demonstration; empty: the one the last demonstrate "
                          "stage made").Optional();
  s.String("on_fault", "stop",
           "a late or malformed camera frame, a malformed estimate, a robot that answers late: stop the run, or "
           "skip the step (up to max_skips in a row). A non-finite joint state, action, observation or reward always stops")
      .Choices({"stop", "skip"});
  s.Int("max_skips", 5, "with on_fault: skip, this many glitches in a row stop the run").Range(1, 1000000);
  s.Double("stall_timeout", 30.0, "a plugin call in the loop that has not returned after this ends the run "
                                  "(robots stopped, summary written); 0 = never")
      .Range(0, 86400)
      .Unit("s");
}

LoopComponents ReadLoopComponents(const Params& p) {
  LoopComponents n;
  n.task = p.GetString("task");
  n.robot = p.GetString("robot");
  n.camera = p.GetString("camera");
  n.estimator = p.GetString("estimator");
  n.policy = p.GetString("policy");
  n.explorer = p.GetString("explorer");
  return n;
}

LoopOptions ReadLoopOptions(const Params& p) {
  LoopOptions o;
  o.skip_faults = p.GetString("on_fault") == "skip";
  o.max_skips = static_cast<int>(p.GetInt("max_skips"));
  o.stall_timeout_s = p.GetDouble("stall_timeout");
  return o;
}

std::vector<ParamProblem> CheckLoopStage(const Params& p, const ComponentKindOf& kind_of) {
  std::vector<ParamProblem> problems;
  const std::string& task = p.GetString("task");
  const ComponentInfo* info = kind_of(task);
  if (!p.GetString("estimator").empty() && p.GetString("camera").empty()) {
    problems.push_back({"estimator", "an estimator needs a camera to look through: name one with parameter 'camera'"});
  }
  if (const std::filesystem::path demo = p.GetPath("demonstration"); !demo.empty()) {
    if (const std::string why = WhyNotAFile(demo); !why.empty()) problems.push_back({"demonstration", demo.string() + ": " + why});
  }
  if (info == nullptr) return problems;
  const std::string who = "task '" + task + "' (" + info->name + ")";
  const TaskNeeds& n = info->task_needs;
  if (n.camera && p.GetString("camera").empty()) {
    problems.push_back({"task", who + " needs a camera that sees the robot: name one with parameter 'camera'"});
  }
  if (n.estimator && p.GetString("estimator").empty()) {
    problems.push_back({"task", who + " needs an estimator that finds the robot in the frames: name one with "
                                      "parameter 'estimator'"});
  }
  return problems;
}

std::vector<ParamProblem> LoopStageReady(const Params& p, ComponentSet& components) {
  std::vector<ParamProblem> problems;
  const std::string& task = p.GetString("task");
  const ComponentInfo* info = components.InfoOf(task);
  if (info == nullptr) return problems;
  const TaskNeeds& n = info->task_needs;
  const std::string who = "task '" + task + "' (" + info->name + ")";
  const std::string& robot_name = p.GetString("robot");
  const RobotInfo robot = components.Get<Robot>(robot_name).Info();
  const std::string robot_who = "robot '" + robot_name + "' (" + components.PluginOf(robot_name) + ")";
  if (!n.commands.empty() && std::find(n.commands.begin(), n.commands.end(), robot.command) == n.commands.end()) {
    std::string kinds;
    for (CommandKind k : n.commands) kinds += (kinds.empty() ? "" : " or ") + std::string(ToString(k));
    problems.push_back({"robot", who + " needs a robot commanded by " + kinds + ", but " + robot_who + " takes " +
                                     ToString(robot.command) + " commands"});
  }
  const int joints = static_cast<int>(robot.joints.size());
  if (joints < n.min_joints || (n.max_joints > 0 && joints > n.max_joints)) {
    const std::string range = n.max_joints == n.min_joints ? std::to_string(n.min_joints)
                              : n.max_joints > 0 ? std::to_string(n.min_joints) + " to " + std::to_string(n.max_joints)
                                                 : "at least " + std::to_string(n.min_joints);
    problems.push_back({"robot", who + " works with " + range + " joint(s), but " + robot_who + " has " +
                                     std::to_string(joints)});
  }
  if (!problems.empty()) return problems;
  // The task's own Configure, as the stage will call it, so that what it cannot work with is
  // said before any stage runs, not after hours of the ones before. Not for a task that needs a
  // demonstration: it may keep the one it is given, which the stage gives it when it starts.
  if (n.demonstration) return problems;
  const std::string& camera_name = p.GetString("camera");
  const std::string& estimator_name = p.GetString("estimator");
  CameraInfo camera;
  if (!camera_name.empty()) camera = components.Get<Camera>(camera_name).Info();
  TaskSetup setup;
  setup.robot = &robot;
  setup.camera = camera_name.empty() ? nullptr : &camera;
  setup.grid = estimator_name.empty() ? 0 : components.Get<PositionEstimator>(estimator_name).grid();
  const TaskStatus robot_task = components.Get<Robot>(robot_name).Task();
  setup.robot_task = &robot_task;
  try {
    (void)components.Get<Task>(task).Configure(setup);
  } catch (const std::exception& e) {
    problems.push_back({"task", who + " cannot serve " + robot_who + ": " + e.what()});
  }
  return problems;
}

std::optional<Demonstration> LoadLoopDemonstration(const StageContext& ctx, const LoopComponents& names) {
  const ComponentInfo* info = ctx.components.InfoOf(names.task);
  if (info == nullptr || !info->task_needs.demonstration) return std::nullopt;
  std::filesystem::path csv = ctx.params.GetPath("demonstration");
  if (csv.empty()) {
    auto it = ctx.artifacts.find("demonstration");
    if (it == ctx.artifacts.end()) {
      throw Error("task '" + names.task + "' (" + info->name + ") needs a demonstration: parameter 'demonstration' "
                  "is empty and no earlier stage (demonstrate) made one");
    }
    csv = it->second;
  }
  const int grid = names.estimator.empty() ? 5 : ctx.components.Get<PositionEstimator>(names.estimator).grid();
  return Demonstration::Load(csv, grid);
}

std::string CsvNumber(double v) {
  if (!std::isfinite(v)) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.8g", v);
  return buf;
}

bool BetterEvaluation(const std::string& keep_best_by, const EpisodeSummary& e, double best_success, double best_return) {
  if (keep_best_by == "return") return e.mean_return > best_return;
  if (keep_best_by == "success_then_return") {
    return e.success_rate > best_success || (e.success_rate == best_success && e.mean_return > best_return);
  }
  throw Error("keep_best_by is \"" + keep_best_by + "\", not return or success_then_return");
}

EpisodeSummary Summarise(const std::vector<EpisodeResult>& results, size_t metrics) {
  EpisodeSummary s;
  s.episodes = static_cast<int64_t>(results.size());
  s.metrics.assign(metrics, NAN);
  if (results.empty()) return s;
  double sum = 0, sq = 0, success = 0;
  for (const EpisodeResult& r : results) {
    sum += r.ret;
    success += r.success ? 1 : 0;
  }
  s.mean_return = sum / double(results.size());
  for (const EpisodeResult& r : results) sq += (r.ret - s.mean_return) * (r.ret - s.mean_return);
  s.std_return = std::sqrt(sq / double(results.size()));
  s.success_rate = success / double(results.size());
  for (size_t m = 0; m < metrics; ++m) {
    double total = 0;
    int known = 0;
    for (const EpisodeResult& r : results) {
      if (m < r.metrics.size() && std::isfinite(r.metrics[m])) {
        total += r.metrics[m];
        ++known;
      }
    }
    if (known > 0) s.metrics[m] = total / known;
  }
  return s;
}

}  // namespace mimic
