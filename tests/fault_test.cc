// Plugins that misbehave in the control loop (issue #7): a late or malformed frame, a broken
// estimate, a NaN joint state or action, a diverged loss. The host names the component and its
// plugin, stops or skips as the stage says, and keeps what was written.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include <mimic/files.h>
#include <nlohmann/json.hpp>

#include "host/watchdog.h"
#include "run_yaml.h"

namespace mimic {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class FaultTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::FreshTestDir("mimic_fault");
    registry_.Scan({{MIMIC_TEST_GOOD_DIR, "test"}, {MIMIC_BUILTIN_PLUGIN_DIR, "built-in"}});
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The loop on the test plugins: a 12-frame demonstration (11 steps an episode), 4 episodes,
  // a checkpoint after each. `glitch` is a component named g; `names` says which the loop uses.
  int Run(const std::string& glitch, const std::string& loop, const std::string& extra = "") {
    const std::string yaml = R"(name: faults
seed: 3
components:
  cam: {interface: camera, plugin: test_camera, params: {frames: 1000000}}
  demo_cam: {interface: camera, plugin: test_camera, params: {frames: 12}}
  est: {interface: estimator, plugin: brightest_cell}
  robot: {interface: robot, plugin: test_robot}
  policy: {interface: policy, plugin: zero_policy}
  explorer: {interface: explorer, plugin: constant_explorer, params: {value: 0.0}}
  task: {interface: task, plugin: imitate}
  g: )" + glitch + R"(
stages:
  - stage: demonstrate
    params: {camera: demo_cam, estimator: est, save_frames: false}
  - stage: train_policy
    params: {)" + loop + R"(, explorer: explorer, episodes: 4, eval_every: 0, checkpoint_every: 1)" +
                             extra + R"(}
)";
    return test::RunYaml(dir_, yaml, registry_);
  }
  nlohmann::json Summary() { return test::RunSummary(dir_); }
  std::string Error() { return Summary().value("error", ""); }

  fs::path dir_;
  Registry registry_;
};

const std::string kLoop = "task: task, robot: robot, camera: cam, estimator: est, policy: policy";
const std::string kGlitchCamera = "task: task, robot: robot, camera: g, estimator: est, policy: policy";
const std::string kGlitchEstimator = "task: task, robot: robot, camera: cam, estimator: g, policy: policy";
const std::string kGlitchRobot = "task: task, robot: g, camera: cam, estimator: est, policy: policy";
const std::string kGlitchPolicy = "task: task, robot: robot, camera: cam, estimator: est, policy: g";

// The stall watchdog in a child process: a call of `running_ms` of its own running time, with
// the process stopped (SIGSTOP, as Ctrl-Z) for `stopped_ms` in the middle when that is not 0.
// Returns the child's exit status (1: the watchdog's FatalExit).
int WatchedCallInAChild(double timeout_s, int running_ms, int stopped_ms) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    Watchdog w(timeout_s, nullptr);
    static const std::string what = "a test call";
    w.Enter(&what);
    for (int i = 0; i < running_ms / 10; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    w.Leave();
    ::_exit(0);
  }
  if (stopped_ms > 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(running_ms / 3));
    ::kill(pid, SIGSTOP);
    std::this_thread::sleep_for(std::chrono::milliseconds(stopped_ms));
    ::kill(pid, SIGCONT);
  }
  int raw = 0;
  ::waitpid(pid, &raw, 0);
  return WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
}

TEST(Watchdog, TimeTheProcessSpentStoppedIsNotAStall) {
  EXPECT_EQ(WatchedCallInAChild(1.0, 600, 0), 0);
  EXPECT_EQ(WatchedCallInAChild(0.3, 1500, 0), 1) << "a call longer than stall_timeout is a stall";
  // 0.6 s of running with 2.5 s stopped in the middle (Ctrl-Z, then fg): not a stall.
  EXPECT_EQ(WatchedCallInAChild(1.0, 600, 2500), 0);
}

TEST_F(FaultTest, TheLoopRunsCleanWithoutGlitches) {
  ASSERT_EQ(Run("{interface: camera, plugin: glitch_camera, params: {camera: cam, count: 0}}", kGlitchCamera), kExitOk);
  EXPECT_EQ(Summary()["stages"][1]["metrics"]["skipped_steps"], 0.0);
  EXPECT_EQ(Summary()["stages"][1]["metrics"]["episodes"], 4.0);
}

TEST_F(FaultTest, AMalformedFrameStopsTheRunNamingCameraAndPlugin) {
  ASSERT_EQ(Run("{interface: camera, plugin: glitch_camera, params: {camera: cam, fault: wrong_size}}", kGlitchCamera),
            kExitFailed);
  EXPECT_THAT(Error(), HasSubstr("camera 'g' (glitch_camera): Grab returned a 20x20 image, but Info() says 40x40"));
  EXPECT_EQ(Summary()["stages"][1]["status"], "failed");
}

TEST_F(FaultTest, SkippedGlitchesAreCountedAndTheRunGoesOn) {
  ASSERT_EQ(Run("{interface: camera, plugin: glitch_camera, params: {camera: cam, fault: empty, after: 7, count: 2}}",
                kGlitchCamera, ", on_fault: skip"),
            kExitOk);
  EXPECT_EQ(Summary()["stages"][1]["metrics"]["skipped_steps"], 2.0);
  ASSERT_EQ(Run("{interface: estimator, plugin: glitch_estimator, params: {estimator: est, fault: nan, after: 3, count: 3}}",
                kGlitchEstimator, ", on_fault: skip"),
            kExitOk);
  EXPECT_EQ(Summary()["stages"][1]["metrics"]["skipped_steps"], 3.0);
  ASSERT_EQ(Run("{interface: robot, plugin: glitch_robot, params: {robot: robot, fault: timeout, count: 4}}", kGlitchRobot,
                ", on_fault: skip"),
            kExitOk);
  EXPECT_EQ(Summary()["stages"][1]["metrics"]["skipped_steps"], 4.0);
}

TEST_F(FaultTest, TooManyGlitchesInARowStopEvenWhenSkipping) {
  ASSERT_EQ(Run("{interface: camera, plugin: glitch_camera, params: {camera: cam, fault: timeout, count: 10}}",
                kGlitchCamera, ", on_fault: skip, max_skips: 5"),
            kExitFailed);
  EXPECT_THAT(Error(), HasSubstr("camera 'g' (glitch_camera): Grab failed: timeout: frame late (6 in a row; max_skips is 5)"));
}

TEST_F(FaultTest, ABrokenEstimateIsNamed) {
  ASSERT_EQ(Run("{interface: estimator, plugin: glitch_estimator, params: {estimator: est, fault: wrong_grid}}",
                kGlitchEstimator),
            kExitFailed);
  EXPECT_THAT(Error(), HasSubstr("estimator 'g' (glitch_estimator): Locate returned 3 cell probabilities on a 5x5 grid"));
}

TEST_F(FaultTest, ANanJointStateAlwaysStops) {
  ASSERT_EQ(Run("{interface: robot, plugin: glitch_robot, params: {robot: robot, fault: nan_state}}", kGlitchRobot,
                ", on_fault: skip"),
            kExitFailed);
  EXPECT_THAT(Error(), HasSubstr("robot 'g' (glitch_robot): State returned a joint state that is not finite: joint "
                                 "'j1' position nan"));
}

TEST_F(FaultTest, ANanActionStopsTrainingAndKeepsTheLastCheckpoint) {
  // Steps 0-21 are episodes 1 and 2 (checkpointed); the action at step 30 is NaN.
  ASSERT_EQ(Run("{interface: policy, plugin: glitch_policy, params: {fault: nan_action, after: 30}}", kGlitchPolicy),
            kExitFailed);
  EXPECT_THAT(Error(), HasSubstr("policy 'g' (glitch_policy): Act returned an action that is not finite: joint 'j0' nan"));
  const fs::path ckpt = dir_ / "run/02_train_policy/policy";
  ASSERT_TRUE(fs::exists(ckpt / "progress.json"));
  EXPECT_EQ(nlohmann::json::parse(ReadFile(ckpt / "progress.json"))["episode"], 2);
  EXPECT_TRUE(fs::exists(ckpt / "policy.txt"));
}

TEST_F(FaultTest, AWrongSizedActionIsNamed) {
  ASSERT_EQ(Run("{interface: policy, plugin: glitch_policy, params: {fault: wrong_size, after: 0}}", kGlitchPolicy),
            kExitFailed);
  EXPECT_THAT(Error(), HasSubstr("policy 'g' (glitch_policy): Act returned 3 action values for 2 joints"));
}

TEST_F(FaultTest, ADivergedLossStopsTraining) {
  ASSERT_EQ(Run("{interface: policy, plugin: glitch_policy, params: {fault: nan_loss, after: 15}}", kGlitchPolicy),
            kExitFailed);
  EXPECT_THAT(Error(), HasSubstr("policy 'g' (glitch_policy): Update reports critic_loss = nan at step 15: training "
                                 "has diverged"));
  EXPECT_EQ(nlohmann::json::parse(ReadFile(dir_ / "run/02_train_policy/policy/progress.json"))["episode"], 1);
}

}  // namespace
}  // namespace mimic
