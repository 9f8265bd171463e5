// bullet_arm: a robot arm from any URDF, simulated with Bullet (btMultiBody), on a table with a
// button to push.
#pragma once

#include <memory>
#include <random>
#include <vector>

#include <mimic/robot.h>

#include "bullet_world.h"
#include "robot_model.h"

namespace mimic::sim {

class BulletArm : public Robot {
 public:
  explicit BulletArm(const ComponentContext& context);
  ~BulletArm() override;
  static ParamSchema Schema();

  RobotInfo Info() const override { return info_; }
  void Reset(uint64_t seed) override;
  Status Apply(const std::vector<double>& command) override;
  JointState State() const override;
  TaskStatus Task() const override { return task_; }
  void Stop() override;

  // For the plugin's cameras: the world as it is now, and the tool point.
  const BulletWorld& world() const { return *world_; }
  Eigen::Vector3d EndEffectorPosition() const;
  double elapsed_s() const { return elapsed_s_; }  // since Reset, without building a JointState
  int end_effector_link() const { return end_effector_; }

 private:
  std::shared_ptr<const RobotModel> model_;
  WorldSpec world_spec_;
  std::unique_ptr<BulletWorld> world_;
  RobotInfo info_;
  std::vector<int> controlled_;        // RobotModel joint index per action entry
  std::vector<double> initial_;        // per RobotModel joint
  double init_noise_;
  Eigen::Vector2d button_jitter_;
  Eigen::Vector3d button_nominal_;
  int substeps_;
  int end_effector_;
  Eigen::Vector3d tool_offset_ = Eigen::Vector3d::Zero();  // in the end-effector link's frame
  double elapsed_s_ = 0.0;
  TaskStatus task_;
  std::vector<double> targets_;  // per RobotModel joint, rad/s or m/s
};

}  // namespace mimic::sim
