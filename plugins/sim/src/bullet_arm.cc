#include "bullet_arm.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <regex>

#include <spdlog/spdlog.h>

#include "scene_fit.h"

namespace mimic::sim {

namespace fs = std::filesystem;

namespace {

std::string Fixed(double x, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, x);
  return buffer;
}

// The tool link when `end_effector` is not given, and why it was chosen (for the log):
//  1. a link named as tool frames are (tool0, tcp, ee_link, end_effector, gripper_frame,
//     tool_frame, Interbotix's ee_gripper_link, a namespace before it: ur5e/tool0; the deepest);
//  2. else the deepest link; when several are (a gripper's fingers), the link they all hang from.
int DefaultEndEffector(const RobotModel& m, std::string& why) {
  static const std::regex tool_name(
      R"((^|[_\-/])(tool0?|tcp|ee|eef|ee_gripper|end_?effector|gripper_frame|tool_frame|tool_center_point)($|[_\-](link|frame)$))",
      std::regex::icase);
  std::vector<int> depth(m.links.size(), 0);
  for (size_t l = 1; l < m.links.size(); ++l) depth[l] = depth[m.joints[m.links[l].parent_joint].parent_link] + 1;
  int named = -1;
  for (size_t l = 0; l < m.links.size(); ++l) {
    if (std::regex_search(m.links[l].name, tool_name) && (named < 0 || depth[l] > depth[named])) named = static_cast<int>(l);
  }
  if (named >= 0) {
    why = "its name is a tool frame's";
    return named;
  }
  const int deepest = static_cast<int>(std::max_element(depth.begin(), depth.end()) - depth.begin());
  std::vector<int> tips;
  for (size_t l = 0; l < m.links.size(); ++l) {
    if (depth[l] == depth[deepest]) tips.push_back(static_cast<int>(l));
  }
  if (tips.size() == 1) {
    why = "the deepest link";
    return deepest;
  }
  why = "the link that the " + std::to_string(tips.size()) + " deepest links hang from";
  // Walk the tips up together until they meet (they are all at the same depth).
  while (std::adjacent_find(tips.begin(), tips.end(), std::not_equal_to<>()) != tips.end()) {
    for (int& t : tips) t = m.joints[m.links[t].parent_joint].parent_link;
  }
  return tips[0];
}

// package_dirs and packages as PackagePaths (the host has resolved relative folders against the
// pipeline file's folder).
PackagePaths PackagesFrom(const Params& p) {
  PackagePaths out;
  for (const fs::path& d : p.GetPaths("package_dirs")) out.package_dirs.push_back(d);
  for (const auto& [name, folder] : p.GetPathMap("packages")) out.packages[name] = folder;
  return out;
}

const char* DriveWord(CommandKind kind) { return ToString(kind); }

}  // namespace

ParamSchema BulletArm::Schema() {
  ParamSchema s;
  s.Path("urdf", "the robot's URDF (configs/urdf/mimic_arm.urdf is the default 6-DOF arm)");
  s.PathList("package_dirs", "folders searched (recursively) for the package.xml of each package:// mesh URI's package, "
                                   "as ROS_PACKAGE_PATH is; a folder named as the package also counts");
  s.PathMap("packages", "explicit packages, {name: folder} (e.g. {drake: /opt/drake/share/drake}); they win over package_dirs");
  s.String("command", "velocity", "what a command value means: velocity (x max_velocity), position (a goal over the "
                                  "joint's range, reached at <= max_velocity) or effort (x max_effort, motors released)")
      .Choices({"velocity", "position", "effort"});
  s.StringList("joints", {}, "movable joints to control, by name; empty: all, in URDF tree order");
  s.String("end_effector", "", "link whose origin is the tool point; empty: a link named as tool frames are (tool0, tcp, ee_link, end_effector, gripper_frame, ...), else the deepest link (of several: the link they hang from)");
  s.DoubleList("tool_offset", {0.0, 0.0, 0.0}, "the tool point in the end-effector link's frame (e.g. between the fingertips)")
      .Size(3).Unit("m");
  s.DoubleMap("hold", {}, "where the joints that are not controlled are held: a map {joint: value} for some of them "
                          "(e.g. {elbow: 1.87}), or a list of numbers for all of them in URDF tree order (<mimic> "
                          "followers excluded); others: 0 clipped to limits")
      .OrList()
      .Unit("rad or m");
  s.Double("control_period", 1.0 / 30.0, "how long one command is held").Range(1e-3, 1.0).Unit("s");
  s.Int("substeps", 8, "physics steps per control period (8 at 1/30 s is 240 Hz)").Range(1, 1000);
  s.DoubleList("initial", {}, "initial position per controlled joint; empty: 0 clipped to limits")
      .Unit("rad or m");
  s.Double("init_noise", 0.0, "uniform noise added to the initial pose at Reset").Range(0, 3.2)
      .Unit("rad or m");
  s.DoubleList("base", {0, 0, 0}, "robot base position in the world").Size(3).Unit("m");
  s.Double("gravity", 9.81, "gravity along -z").Range(0, 100).Unit("m/s^2");
  s.Bool("table", true, "a table whose top is z = 0");
  s.Bool("fit_base", true, "raise the base so that no link starts inside the table or the button at the default pose "
                           "(every joint 0 clipped to limits, hold applied)");
  s.Bool("button", true, "a button on the table");
  s.DoubleList("button_position", {0.25, 0.0, 0.0}, "button position on the table").Size(3).Unit("m");
  s.DoubleList("button_jitter", {0.0, 0.0}, "uniform random offset of the button (x, y) per Reset")
      .Size(2).Range(0, 1).Unit("m");
  s.Double("button_travel", 0.012, "how far the cap can move down").Range(0.001, 0.1).Unit("m");
  s.Double("button_press_fraction", 0.6, "pressed past this fraction of the travel").Range(0.05, 1);
  s.Double("button_preload", 1.0, "return spring force at rest").Range(0, 100).Unit("N");
  return s;
}

BulletArm::BulletArm(const ComponentContext& ctx) {
  const Params& p = ctx.params();
  model_ = std::make_shared<const RobotModel>(LoadUrdf(p.GetPath("urdf"), PackagesFrom(p)));
  const RobotModel& m = *model_;
  const std::string where = "component '" + ctx.name() + "' (URDF " + m.file.string() + ")";
  warnings_ = m.warnings;
  for (const std::string& w : warnings_) spdlog::warn("{}: {}", where, w);
  if (!ParseCommandKind(p.GetString("command"), command_)) {
    throw Error(where + ": parameter 'command': unknown kind '" + p.GetString("command") + "'");
  }

  const auto& names = p.GetStrings("joints");
  if (names.empty()) {
    controlled_ = m.DrivableJoints();
  } else {
    for (const std::string& n : names) {
      const int j = m.FindJoint(n);
      if (j < 0) {
        std::string movable;
        for (int k : m.MovableJoints()) movable += (movable.empty() ? "" : ", ") + m.joints[k].name;
        throw Error(where + ": parameter 'joints' names '" + n + "', which the URDF does not have (movable joints: " + movable + ")");
      }
      if (m.joints[j].kind == JointKind::kFixed) throw Error(where + ": joint '" + n + "' is fixed and cannot be controlled");
      if (m.joints[j].mimic_leader >= 0) {
        throw Error(where + ": parameter 'joints' names '" + n + "', which follows joint '" +
                    m.joints[m.joints[j].mimic_leader].name + "' (<mimic>) and cannot be commanded");
      }
      controlled_.push_back(j);
    }
  }
  if (controlled_.empty()) throw Error(where + ": the URDF has no movable joint to control");

  const std::string ee = p.GetString("end_effector");
  if (ee.empty()) {
    std::string why;
    end_effector_ = DefaultEndEffector(m, why);
    spdlog::info("{}: the end effector is link '{}' ({}; parameter 'end_effector' chooses another)", where,
                 m.links[end_effector_].name, why);
  } else {
    end_effector_ = m.FindLink(ee);
    if (end_effector_ < 0) throw Error(where + ": parameter 'end_effector' names link '" + ee + "', which the URDF does not have");
  }

  info_.control_period_s = p.GetDouble("control_period");
  info_.end_effector = m.links[end_effector_].name;
  info_.command = command_;
  for (int j : controlled_) {
    const JointModel& jm = m.joints[j];
    JointInfo ji;
    ji.name = jm.name;
    ji.type = jm.kind == JointKind::kPrismatic ? JointType::kPrismatic
              : jm.kind == JointKind::kContinuous ? JointType::kContinuous : JointType::kRevolute;
    ji.lower = jm.lower;
    ji.upper = jm.upper;
    ji.max_velocity = jm.max_velocity > 0 ? jm.max_velocity : 1.0;
    ji.max_effort = jm.max_effort;
    if (jm.effort_source == EffortSource::kDefault) {
      ji.note = "effort: a default, the URDF gives none (twice the gravity load it carries, at least 1)";
    }
    info_.joints.push_back(ji);
  }

  initial_.assign(m.joints.size(), 0.0);
  for (size_t j = 0; j < m.joints.size(); ++j) {
    if (m.joints[j].kind == JointKind::kRevolute || m.joints[j].kind == JointKind::kPrismatic) {
      initial_[j] = std::clamp(0.0, m.joints[j].lower, m.joints[j].upper);
    }
  }
  std::vector<int> held;
  std::string names_held;
  for (int j : m.DrivableJoints()) {
    if (std::find(controlled_.begin(), controlled_.end(), j) != controlled_.end()) continue;
    held.push_back(j);
    names_held += (names_held.empty() ? "" : ", ") + m.joints[j].name;
  }
  std::vector<std::pair<int, double>> hold_at;
  const std::vector<double> no_list;
  const std::vector<double>& hold_list = p.IsList("hold") ? p.GetDoubles("hold") : no_list;
  const DoubleMap no_map;
  const DoubleMap& hold_named = p.IsList("hold") ? no_map : p.GetDoubleMap("hold");
  if (!hold_list.empty()) {
    if (hold_list.size() != held.size()) {
      throw Error(where + ": parameter 'hold' has " + std::to_string(hold_list.size()) + " values for the " + std::to_string(held.size()) +
                  " joints that are not controlled" + (held.empty() ? "" : " (" + names_held + ")"));
    }
    for (size_t i = 0; i < held.size(); ++i) hold_at.emplace_back(held[i], hold_list[i]);
  }
  for (const auto& [name, value] : hold_named) {
    const int j = m.FindJoint(name);
    if (j < 0 || std::find(held.begin(), held.end(), j) == held.end()) {
      const std::string what = j < 0 ? "which the URDF does not have"
                               : m.joints[j].kind == JointKind::kFixed ? "which is fixed"
                               : m.joints[j].mimic_leader >= 0 ? "which follows another joint (<mimic>)"
                                                               : "which is controlled (its start is 'initial')";
      throw Error(where + ": parameter 'hold' names '" + name + "', " + what + " (joints that are not controlled: " +
                  (names_held.empty() ? std::string("none") : names_held) + ")");
    }
    hold_at.emplace_back(j, value);
  }
  for (const auto& [j, value] : hold_at) {
    const JointModel& jm = m.joints[j];
    if (jm.kind != JointKind::kContinuous && (value < jm.lower || value > jm.upper)) {
      throw Error(where + ": parameter 'hold': " + std::to_string(value) + " for joint '" + jm.name + "' is outside its limits [" +
                  std::to_string(jm.lower) + ", " + std::to_string(jm.upper) + "]");
    }
    initial_[j] = value;
  }
  const auto& offset = p.GetDoubles("tool_offset");
  tool_offset_ = Eigen::Vector3d(offset[0], offset[1], offset[2]);
  const auto& init = p.GetDoubles("initial");
  if (!init.empty() && init.size() != controlled_.size()) {
    throw Error(where + ": parameter 'initial' has " + std::to_string(init.size()) + " values for " + std::to_string(controlled_.size()) + " controlled joints");
  }
  init_noise_ = p.GetDouble("init_noise");
  substeps_ = static_cast<int>(p.GetInt("substeps"));

  const auto& base = p.GetDoubles("base");
  world_spec_.base_position = Eigen::Vector3d(base[0], base[1], base[2]);
  world_spec_.gravity = p.GetDouble("gravity");
  world_spec_.substep_s = info_.control_period_s / substeps_;
  world_spec_.table = p.GetBool("table");
  world_spec_.button.enabled = p.GetBool("button");
  const auto& bp = p.GetDoubles("button_position");
  button_nominal_ = Eigen::Vector3d(bp[0], bp[1], bp[2]);
  const auto& bj = p.GetDoubles("button_jitter");
  button_jitter_ = Eigen::Vector2d(bj[0], bj[1]);
  world_spec_.button.travel = p.GetDouble("button_travel");
  world_spec_.button.press_fraction = p.GetDouble("button_press_fraction");
  world_spec_.button.preload = p.GetDouble("button_preload");
  world_spec_.button.position = button_nominal_;

  // The default scene fits the arm: at the default pose no link starts inside the table or the
  // button (a UR5's wrist hangs below its base at the zero pose).
  const std::vector<double> q_default = WithFollowers(initial_);
  if (p.GetBool("fit_base") && world_spec_.table) {
    const std::vector<Eigen::Vector3d> low = LowestPoints(m, q_default, world_spec_.base_position);
    int lowest = 0;
    for (size_t l = 0; l < low.size(); ++l) {
      if (low[l].z() < low[lowest].z()) lowest = static_cast<int>(l);
    }
    if (low[lowest].z() < -1e-4) {
      base_lift_ = kClearance - low[lowest].z();
      spdlog::info("{}: the base is raised by {:.1f} mm: at the default pose link '{}' reaches {:.1f} mm below the table top",
                   where, base_lift_ * 1e3, m.links[lowest].name, -low[lowest].z() * 1e3);
    }
  }
  if (p.GetBool("fit_base") && world_spec_.button.enabled) {
    for (int attempt = 0; attempt < 4; ++attempt) {
      WorldSpec spec = world_spec_;
      spec.base_position.z() += base_lift_;
      double depth = 0.0;
      std::string link;
      for (const Contact& c : BulletWorld(model_, spec, q_default).Contacts(1e-4)) {
        if (c.other != "the table" && c.depth > depth) depth = c.depth, link = c.link;
      }
      if (depth == 0.0) break;
      base_lift_ += depth + kClearance;
      spdlog::info("{}: the base is raised by {:.1f} mm more: at the default pose link '{}' is inside the button",
                   where, (depth + kClearance) * 1e3, link);
    }
  }
  world_spec_.base_position.z() += base_lift_;

  if (!init.empty()) {
    for (size_t i = 0; i < init.size(); ++i) initial_[controlled_[i]] = init[i];
    // A user's pose that starts inside the scene: say which links touch what.
    const std::vector<double> q = WithFollowers(initial_);
    std::string touching;
    const auto add = [&](const std::string& text) { touching += (touching.empty() ? "" : "; ") + text; };
    if (world_spec_.table) {
      const std::vector<Eigen::Vector3d> low = LowestPoints(m, q, world_spec_.base_position);
      for (size_t l = 1; l < low.size(); ++l) {
        const Eigen::Vector3d d = low[l] - world_spec_.base_position;
        if (low[l].z() < -1e-3 && std::fabs(d.x()) <= world_spec_.table_size.x() / 2 &&
            std::fabs(d.y()) <= world_spec_.table_size.y() / 2) {
          add("link '" + m.links[l].name + "' reaches " + Fixed(-low[l].z() * 1e3, 1) + " mm into the table");
        }
      }
    }
    if (world_spec_.button.enabled) {
      for (const Contact& c : BulletWorld(model_, world_spec_, q).Contacts(1e-3)) {
        if (c.other != "the table") add("link '" + c.link + "' is " + Fixed(c.depth * 1e3, 1) + " mm inside " + c.other);
      }
    }
    if (!touching.empty()) {
      throw Error(where + ": parameter 'initial': the arm starts inside the scene: " + touching +
                  " (choose another pose, or move the arm with 'base')");
    }
  }

  std::string efforts;
  for (int j : m.MovableJoints()) {
    const JointModel& jm = m.joints[j];
    efforts += (efforts.empty() ? "" : ", ") + jm.name + " " + Fixed(jm.max_effort, 2) +
               (jm.kind == JointKind::kPrismatic ? " N" : " N m") +
               (jm.effort_source == EffortSource::kDefault ? " (default: the URDF gives none)" : "") +
               (jm.mimic_leader >= 0 ? " (follows " + m.joints[jm.mimic_leader].name + ")" : "");
  }
  spdlog::info("{}: {} command; joint efforts: {}", where, DriveWord(command_), efforts);
  Reset(ctx.seed());
}

std::vector<double> BulletArm::WithFollowers(std::vector<double> q) const {
  for (size_t j = 0; j < model_->joints.size(); ++j) {
    const JointModel& jm = model_->joints[j];
    if (jm.mimic_leader < 0) continue;
    q[j] = jm.mimic_multiplier * q[jm.mimic_leader] + jm.mimic_offset;
    if (jm.kind != JointKind::kContinuous) q[j] = std::clamp(q[j], jm.lower, jm.upper);
  }
  return q;
}

std::vector<ParamProblem> BulletArm::Preflight(const Params& p) {
  std::vector<ParamProblem> out;
  // YAML does not expand "~" as a shell does: the host took it for a folder beside the pipeline.
  const auto tilde = [](const fs::path& path) {
    const std::string t = path.string();
    return t.rfind("~/", 0) == 0 || t.find("/~/") != std::string::npos
               ? std::string(" (a '~' is not expanded in a pipeline: write the full path)")
               : std::string();
  };
  for (const fs::path& d : p.GetPaths("package_dirs")) {
    std::error_code ec;
    if (!fs::is_directory(d, ec)) {
      out.push_back({"package_dirs", d.string() + (fs::exists(d, ec) ? ": is not a folder" : ": does not exist") + tilde(d)});
    }
  }
  if (const fs::path urdf = p.GetPath("urdf"); !tilde(urdf).empty() && !fs::exists(urdf)) {
    out.push_back({"urdf", urdf.string() + ": does not exist" + tilde(urdf)});
    return out;
  }
  const std::vector<std::string> files = CheckUrdfFiles(p.GetPath("urdf"), PackagesFrom(p));
  if (files.size() == 1) out.push_back({"urdf", files[0]});
  if (files.size() > 1) {
    const std::string prefix = "URDF " + p.GetPath("urdf").string() + ": ";
    std::string text = prefix + std::to_string(files.size()) + " files named by it are missing or unreadable:";
    for (const std::string& f : files) text += "\n  " + (f.rfind(prefix, 0) == 0 ? f.substr(prefix.size()) : f);
    out.push_back({"urdf", text});
  }
  return out;
}

BulletArm::~BulletArm() = default;

void BulletArm::Reset(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<double> q = initial_;
  for (int j : controlled_) {
    const JointModel& jm = model_->joints[j];
    q[j] += init_noise_ * unit(rng);
    if (jm.kind != JointKind::kContinuous) q[j] = std::clamp(q[j], jm.lower, jm.upper);
  }
  q = WithFollowers(std::move(q));
  world_spec_.button.position = button_nominal_;
  world_spec_.button.position.x() += button_jitter_.x() * unit(rng);
  world_spec_.button.position.y() += button_jitter_.y() * unit(rng);
  world_ = std::make_unique<BulletWorld>(model_, world_spec_, q);
  targets_.assign(model_->joints.size(), 0.0);
  if (command_ != CommandKind::kVelocity) {
    const Drive drive = command_ == CommandKind::kPosition ? Drive::kPosition : Drive::kEffort;
    for (int j : controlled_) {
      world_->SetDrive(j, drive);
      if (drive == Drive::kPosition) targets_[j] = q[j];  // hold the start until told otherwise
    }
    world_->SetTargets(targets_);
  }
  held_ = false;
  diverged_.clear();
  elapsed_s_ = 0.0;
  task_ = TaskStatus();
  task_.values["button_travel_m"] = 0.0;
}

Status BulletArm::Apply(const std::vector<double>& command) {
  if (!diverged_.empty()) return Status::Failure(diverged_);
  if (command.size() != controlled_.size()) {
    return Status::Failure("bullet_arm: command has " + std::to_string(command.size()) +
                           " values, the arm has " + std::to_string(controlled_.size()) + " joints");
  }
  for (size_t i = 0; i < command.size(); ++i) {
    if (!std::isfinite(command[i]) || command[i] < -1.0 - 1e-9 || command[i] > 1.0 + 1e-9) {
      return Status::Failure("bullet_arm: command " + std::to_string(i) + " (" + info_.joints[i].name + ") is " + std::to_string(command[i]) + ", outside [-1, 1]");
    }
  }
  if (held_) {
    const Drive drive = command_ == CommandKind::kPosition ? Drive::kPosition : Drive::kEffort;
    for (int j : controlled_) world_->SetDrive(j, drive);
    held_ = false;
  }
  for (size_t i = 0; i < command.size(); ++i) {
    switch (command_) {
      case CommandKind::kVelocity:
        targets_[controlled_[i]] = command[i] * info_.joints[i].max_velocity;
        break;
      case CommandKind::kPosition:
        targets_[controlled_[i]] = CommandToJoint(info_.joints[i], CommandKind::kPosition, command[i]);
        break;
      case CommandKind::kEffort:
        targets_[controlled_[i]] = command[i] * info_.joints[i].max_effort;
        break;
    }
  }
  world_->SetTargets(targets_);
  const bool was_pressed = task_.success;
  task_.events.clear();
  for (int s = 0; s < substeps_; ++s) {
    world_->Step();
    if (!task_.success && world_->ButtonPressed()) task_.success = true;
  }
  elapsed_s_ += info_.control_period_s;
  if (task_.success && !was_pressed) task_.events.push_back("button_pressed");
  task_.values["button_travel_m"] = world_->ButtonTravel();
  const std::string why = world_->Diverged();
  if (!why.empty()) {
    diverged_ = "bullet_arm: the simulation of " + model_->file.filename().string() +
                " diverged at t = " + Fixed(elapsed_s_, 3) + " s: " + why +
                " (fix the URDF, or try table: false, a smaller control_period or more substeps)";
    return Status::Failure(diverged_);
  }
  return Status::Ok();
}

JointState BulletArm::State() const {
  JointState s;
  s.stamp_s = elapsed_s_;
  for (int j : controlled_) {
    s.position.push_back(world_->JointPosition(j));
    s.velocity.push_back(world_->JointVelocity(j));
  }
  return s;
}

void BulletArm::Stop() {
  if (!world_) return;
  if (command_ == CommandKind::kVelocity) {
    std::fill(targets_.begin(), targets_.end(), 0.0);
    world_->SetVelocityTargets(targets_);
    return;
  }
  world_->HoldHere();
  held_ = true;
}

Eigen::Vector3d BulletArm::EndEffectorPosition() const {
  return world_->LinkPose(end_effector_) * tool_offset_;
}

}  // namespace mimic::sim
