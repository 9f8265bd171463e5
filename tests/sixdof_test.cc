// The six-joint push-button task (configs/push_button_6dof.yaml) in small: all six joints of
// the arm driven by DDPG (the elbow and wrist bounded as the config bounds them) with the
// heuristic's posture terms, the truth as the estimator (no CNN to train), a short
// demonstration. A loose check that it learns something: the noise-free policy ends closer to
// the hand's path than the arm that does not move. The full figure is in docs/RESULTS.md
// (issue 17).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "run_yaml.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

// The six-joint arm, its camera, the demonstration (down, to the right, onto the button) and
// the task of configs/push_button_6dof.yaml, smaller and shorter.
const std::string kSixJoints = std::string(R"(
  arm:
    interface: robot
    plugin: bullet_arm
    params: {urdf: )") + MIMIC_SOURCE_DIR + R"(/configs/urdf/mimic_arm.urdf, tool_offset: [0.0, 0.0, 0.01],
             initial: [-0.78, -0.43, 1.87, 0.0, 0.70, 0.0], init_noise: 0.05}
  camera: {interface: camera, plugin: sim_camera, params: {scene: arm, width: 32, height: 32}}
  demo:
    interface: camera
    plugin: human_demo
    params: {scene: arm, mode: scripted, width: 32, height: 32, duration: 3.0, hold: 0.5,
             waypoints: [0.16, -0.16, 0.28, 0.20, -0.18, 0.12, 0.20, 0.18, 0.12, 0.25, 0.0, 0.005]}
  oracle: {interface: estimator, plugin: label_oracle}
  ddpg:
    interface: policy
    plugin: ddpg
    params: {actor_hidden: [64, 64], critic_hidden: [64, 64], batch: 64, warmup: 200, actor_lr: 0.0003,
             action_scale: [1, 1, 0.05, 0.05, 0.05, 0.05]}
  zero: {interface: policy, plugin: zero}
  heuristic:
    interface: explorer
    plugin: heuristic
    params: {posture_gain: 2.0, posture_weights: [0, 0, 1, 1, 1, 1], motion_weights: [1, 1, 0.1, 0.1, 0.1, 0.1]}
  imitate:
    interface: task
    plugin: imitate
    params: {posture_weight: 5.0, posture_weights: [0, 0, 1, 1, 1, 1], event_from: 0.5,
             observe: [joint_positions, joint_velocities, robot_point, demo_target, demo_delta, phase, robot_values]}
)";

double EvaluatedError(const nlohmann::json& summary, size_t stage) {
  return summary["stages"][stage]["metrics"]["true_error_cells_mean"].get<double>();
}

// Since bullet_arm checks itself for divergence (issue 19) this run stopped at t = 1.8 s with
// tool_roll at Bullet's velocity cap: the table's friction held the gripper's roll back while its
// servo's reference ran on, and once let go the servo snapped it back at 0.2 * error / dt (up to
// 97 rad/s). The servo now neither winds up nor asks for more than the speed limit (issue 17).
TEST(SixJoints, DdpgWithTheHeuristicLearnsToFollowTheHand) {
  const fs::path dir = test::FreshTestDir("mimic_sixdof");
  Registry registry;
  registry.Scan({{MIMIC_BUILTIN_PLUGIN_DIR, "built-in"}, {MIMIC_TEST_GOOD_DIR, "test"}});  // label_oracle
  const std::string yaml = "name: sixdof\nseed: 1\ncomponents:" + kSixJoints + R"(
stages:
  - stage: demonstrate
    params: {camera: demo, estimator: oracle, smooth: 1}
  - stage: evaluate
    params: {task: imitate, robot: arm, camera: camera, estimator: oracle, policy: zero, episodes: 2}
  - stage: train_policy
    params: {task: imitate, robot: arm, camera: camera, estimator: oracle, policy: ddpg, explorer: heuristic,
             episodes: 80, eval_every: 4, eval_episodes: 1}
  - stage: evaluate
    params: {task: imitate, robot: arm, camera: camera, estimator: oracle, policy: ddpg, episodes: 2}
)";
  ASSERT_EQ(test::RunYaml(dir, yaml, registry), kExitOk);
  const nlohmann::json s = test::RunSummary(dir);
  const double still = EvaluatedError(s, 1), learned = EvaluatedError(s, 3);
  // Measured (seed 1, 2026-12-16, the servo of issue 17): the arm that does not move 2.44 cells,
  // learned 0.71 cells; with the config's bounded elbow and wrist (action_scale 0.05, session
  // 11) 0.42 cells, event_from: 0.5 or not (1.03 with bc_weight: 1 beside it, 0.88 with the bound
  // at 0.2 and bc_weight).
  // 40 episodes were too few to hold the bound against any change of rounding: seeds 1-6 of the
  // same run learned 0.42, 0.57, 1.11, 0.41, 0.56, 1.28 cells, and the sanitizer build's other
  // floating-point code gave seed 1 1.24 (session 12). With 80 episodes and keep_best_by: return
  // seeds 1-6 learn 0.24, 0.23, 0.28, 0.45, 0.26, 0.52 cells: the bound holds with room.
  EXPECT_LT(learned, 0.5 * still) << "the arm that does not move: " << still << " cells";
  EXPECT_LT(learned, 1.0);
  std::printf("six joints: still %.3f cells, learned %.3f cells\n", still, learned);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mimic
