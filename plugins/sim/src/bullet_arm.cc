#include "bullet_arm.h"

#include <algorithm>
#include <cmath>

namespace mimic::sim {

namespace fs = std::filesystem;

ParamSchema BulletArm::Schema() {
  ParamSchema s;
  s.Path("urdf", "the robot's URDF (configs/urdf/mimic_arm.urdf is the default 6-DOF arm)");
  s.StringList("package_dirs", {}, "folders that package:// mesh URIs are looked up in");
  s.StringList("joints", {}, "movable joints to control, by name; empty: all, in URDF tree order");
  s.String("end_effector", "", "link whose origin is the tool point; empty: the deepest link");
  s.DoubleList("tool_offset", {0.0, 0.0, 0.0}, "the tool point in the end-effector link's frame (e.g. between the fingertips)")
      .Size(3).Unit("m");
  s.DoubleList("hold", {}, "positions of the movable joints that are not controlled, in URDF tree order; "
                           "they are held there (empty: 0 clipped to limits)")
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
  std::vector<fs::path> packages;
  for (const std::string& d : p.GetStrings("package_dirs")) {
    const fs::path dir(d);
    packages.push_back(dir.is_absolute() ? dir : ctx.base_dir() / dir);
  }
  model_ = std::make_shared<const RobotModel>(LoadUrdf(p.GetPath("urdf"), packages));
  const RobotModel& m = *model_;
  const std::string where = "component '" + ctx.name() + "' (URDF " + m.file.string() + ")";

  const auto& names = p.GetStrings("joints");
  if (names.empty()) {
    controlled_ = m.MovableJoints();
  } else {
    for (const std::string& n : names) {
      const int j = m.FindJoint(n);
      if (j < 0) {
        std::string movable;
        for (int k : m.MovableJoints()) movable += (movable.empty() ? "" : ", ") + m.joints[k].name;
        throw Error(where + ": parameter 'joints' names '" + n + "', which the URDF does not have (movable joints: " + movable + ")");
      }
      if (m.joints[j].kind == JointKind::kFixed) throw Error(where + ": joint '" + n + "' is fixed and cannot be controlled");
      controlled_.push_back(j);
    }
  }
  if (controlled_.empty()) throw Error(where + ": the URDF has no movable joint to control");

  const std::string ee = p.GetString("end_effector");
  if (ee.empty()) {
    // The deepest link: the end of the longest chain.
    std::vector<int> depth(m.links.size(), 0);
    end_effector_ = 0;
    for (size_t l = 1; l < m.links.size(); ++l) {
      depth[l] = depth[m.joints[m.links[l].parent_joint].parent_link] + 1;
      if (depth[l] > depth[end_effector_]) end_effector_ = static_cast<int>(l);
    }
  } else {
    end_effector_ = m.FindLink(ee);
    if (end_effector_ < 0) throw Error(where + ": parameter 'end_effector' names link '" + ee + "', which the URDF does not have");
  }

  info_.control_period_s = p.GetDouble("control_period");
  info_.end_effector = m.links[end_effector_].name;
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
    info_.joints.push_back(ji);
  }

  initial_.assign(m.joints.size(), 0.0);
  for (size_t j = 0; j < m.joints.size(); ++j) {
    if (m.joints[j].kind == JointKind::kRevolute || m.joints[j].kind == JointKind::kPrismatic) {
      initial_[j] = std::clamp(0.0, m.joints[j].lower, m.joints[j].upper);
    }
  }
  const auto& hold = p.GetDoubles("hold");
  if (!hold.empty()) {
    std::vector<int> held;
    std::string names_held;
    for (int j : m.MovableJoints()) {
      if (std::find(controlled_.begin(), controlled_.end(), j) != controlled_.end()) continue;
      held.push_back(j);
      names_held += (names_held.empty() ? "" : ", ") + m.joints[j].name;
    }
    if (hold.size() != held.size()) {
      throw Error(where + ": parameter 'hold' has " + std::to_string(hold.size()) + " values for the " + std::to_string(held.size()) +
                  " joints that are not controlled" + (held.empty() ? "" : " (" + names_held + ")"));
    }
    for (size_t i = 0; i < held.size(); ++i) {
      const JointModel& jm = m.joints[held[i]];
      if (jm.kind != JointKind::kContinuous && (hold[i] < jm.lower || hold[i] > jm.upper)) {
        throw Error(where + ": parameter 'hold': " + std::to_string(hold[i]) + " for joint '" + jm.name + "' is outside its limits [" +
                    std::to_string(jm.lower) + ", " + std::to_string(jm.upper) + "]");
      }
      initial_[held[i]] = hold[i];
    }
  }
  const auto& offset = p.GetDoubles("tool_offset");
  tool_offset_ = Eigen::Vector3d(offset[0], offset[1], offset[2]);
  const auto& init = p.GetDoubles("initial");
  if (!init.empty()) {
    if (init.size() != controlled_.size()) {
      throw Error(where + ": parameter 'initial' has " + std::to_string(init.size()) + " values for " + std::to_string(controlled_.size()) + " controlled joints");
    }
    for (size_t i = 0; i < init.size(); ++i) initial_[controlled_[i]] = init[i];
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
  Reset(ctx.seed());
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
  world_spec_.button.position = button_nominal_;
  world_spec_.button.position.x() += button_jitter_.x() * unit(rng);
  world_spec_.button.position.y() += button_jitter_.y() * unit(rng);
  world_ = std::make_unique<BulletWorld>(model_, world_spec_, q);
  targets_.assign(model_->joints.size(), 0.0);
  elapsed_s_ = 0.0;
  task_ = TaskStatus();
  task_.values["button_travel_m"] = 0.0;
}

Status BulletArm::Apply(const std::vector<double>& command) {
  if (command.size() != controlled_.size()) {
    return Status::Failure("bullet_arm: command has " + std::to_string(command.size()) +
                           " values, the arm has " + std::to_string(controlled_.size()) + " joints");
  }
  for (size_t i = 0; i < command.size(); ++i) {
    if (!std::isfinite(command[i]) || command[i] < -1.0 - 1e-9 || command[i] > 1.0 + 1e-9) {
      return Status::Failure("bullet_arm: command " + std::to_string(i) + " (" + info_.joints[i].name + ") is " + std::to_string(command[i]) + ", outside [-1, 1]");
    }
    targets_[controlled_[i]] = command[i] * info_.joints[i].max_velocity;
  }
  world_->SetVelocityTargets(targets_);
  const bool was_pressed = task_.success;
  task_.events.clear();
  for (int s = 0; s < substeps_; ++s) {
    world_->Step();
    if (!task_.success && world_->ButtonPressed()) task_.success = true;
  }
  elapsed_s_ += info_.control_period_s;
  if (task_.success && !was_pressed) task_.events.push_back("button_pressed");
  task_.values["button_travel_m"] = world_->ButtonTravel();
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
  std::fill(targets_.begin(), targets_.end(), 0.0);
  if (world_) world_->SetVelocityTargets(targets_);
}

Eigen::Vector3d BulletArm::EndEffectorPosition() const {
  return world_->LinkPose(end_effector_) * tool_offset_;
}

}  // namespace mimic::sim
