// Tasks as components: what the learning loop asks of a task and checks in what it returns, the
// checks that pair a task with its stage before anything runs, and the Pendulum swing-up learned
// through `mimic run`'s own code path (a short version of configs/pendulum.yaml).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <mimic/csv.h>
#include <mimic/files.h>
#include <mimic/progress.h>

#include "host/registry.h"
#include "host/runner.h"
#include "config_text.h"
#include "run_yaml.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class TaskTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::FreshTestDir("mimic_task");
    registry_.Scan({{MIMIC_TEST_GOOD_DIR, "test"}, {MIMIC_BUILTIN_PLUGIN_DIR, "built-in"}});
  }
  void TearDown() override { fs::remove_all(dir_); }
  int Run(const std::string& yaml) { return test::RunYaml(dir_, yaml, registry_); }
  nlohmann::json Summary() { return test::RunSummary(dir_); }
  std::vector<Diagnostic> Check(const std::string& yaml) {
    ValidatedPipeline p;
    return test::ValidateYaml(dir_, yaml, registry_, p);
  }
  // Validates and builds `yaml`, then the stages' ready checks (what `mimic check --build` does).
  std::vector<Diagnostic> CheckBuilt(const std::string& yaml) {
    ValidatedPipeline p;
    ComponentSet c;
    test::BuildYaml(dir_, yaml, registry_, p, c);
    return CheckReady(p, c);
  }
  fs::path dir_;
  Registry registry_;
};

// A task of the test plugin on the integrating test robot, no camera.
std::string TestTaskPipeline(const std::string& task_params, const std::string& stage_params = "") {
  return R"(name: t
seed: 4
components:
  robot: {interface: robot, plugin: test_robot, params: {joints: 2}}
  task: {interface: task, plugin: test_task, params: {)" + task_params + R"(}}
  policy: {interface: policy, plugin: zero_policy}
  explorer: {interface: explorer, plugin: constant_explorer, params: {value: 0.3}}
stages:
  - stage: train_policy
    params: {task: task, robot: robot, policy: policy, explorer: explorer, episodes: 3, eval_every: 0)" +
         stage_params + R"(}
)";
}

TEST_F(TaskTest, TheLoopNeedsNoCameraAndLogsEachRewardTerm) {
  ASSERT_EQ(Run(TestTaskPipeline("steps: 10")), kExitOk);
  const fs::path metrics = dir_ / "run/01_train_policy/metrics.csv";
  EXPECT_THAT(ReadCsvHeader(metrics), ::testing::IsSupersetOf({"reward_still", "reward_alive", "final_t"}));
  const auto rows = ReadCsvRows(metrics);
  ASSERT_EQ(rows.size(), 3u);
  const auto header = ReadCsvHeader(metrics);
  const size_t alive = size_t(std::find(header.begin(), header.end(), "reward_alive") - header.begin());
  EXPECT_EQ(rows[0][alive], "10");  // 1 per step, 10 steps
  EXPECT_EQ(rows[2][1], "30");      // 3 episodes x 10 steps
}

TEST_F(TaskTest, TerminationEndsTheEpisodeAndIsTheOnlyTerminalTransition) {
  // Episodes of 10 steps that the task ends at step 4: 4 steps each, the last one terminal. The
  // time limit of an episode that runs out is not terminal (the learner bootstraps through it).
  ASSERT_EQ(Run(TestTaskPipeline("steps: 10, terminate_at: 4")), kExitOk);
  const auto rows = ReadCsvRows(dir_ / "run/01_train_policy/metrics.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[2][1], "12");
  std::ifstream counts(dir_ / "run/01_train_policy/policy/transitions.txt");
  int64_t transitions = 0, terminal = 0;
  counts >> transitions >> terminal;
  EXPECT_EQ(transitions, 12);
  EXPECT_EQ(terminal, 3);

  fs::remove_all(dir_ / "run");
  ASSERT_EQ(Run(TestTaskPipeline("steps: 10")), kExitOk);
  std::ifstream counts2(dir_ / "run/01_train_policy/policy/transitions.txt");
  counts2 >> transitions >> terminal;
  EXPECT_EQ(transitions, 30);
  EXPECT_EQ(terminal, 0);
}

TEST_F(TaskTest, ANonFiniteRewardStopsTheRunNamingTheTaskItsPluginAndTheTerm) {
  EXPECT_EQ(Run(TestTaskPipeline("fault: nan_reward, after: 3")), kExitFailed);
  const std::string error = Summary().value("error", "");
  EXPECT_THAT(error, HasSubstr("task 'task' (test_task): Step returned reward term 'still' = nan at step 4"));
}

TEST_F(TaskTest, ANonFiniteObservationStopsTheRunNamingThePart) {
  EXPECT_EQ(Run(TestTaskPipeline("fault: nan_observation, after: 2")), kExitFailed);
  EXPECT_THAT(Summary().value("error", ""),
              HasSubstr("task 'task' (test_task): Observe returned nan in part 'joint_positions' (value 0) at step 3"));
}

TEST_F(TaskTest, TheWrongNumberOfRewardTermsStopsTheRun) {
  EXPECT_EQ(Run(TestTaskPipeline("fault: wrong_terms, after: 1")), kExitFailed);
  EXPECT_THAT(Summary().value("error", ""), HasSubstr("Step returned 3 reward terms at step 2; its layout names 2"));
}

TEST_F(TaskTest, ATaskThatCannotServeItsRobotSaysWhyBeforeAnyStageRuns) {
  // The task's Configure runs in the stage's ready check (`mimic check --build`, and `mimic run`
  // before stage 1), not first when its stage starts after the others.
  EXPECT_EQ(Run(TestTaskPipeline("fault: throw_configure")), kExitInvalid);
  EXPECT_THAT(Summary().value("error", ""),
              HasSubstr("task 'task' (test_task) cannot serve robot 'robot' (test_robot): this robot has the wrong colour"));
  EXPECT_EQ(Summary()["status"], "invalid");
  EXPECT_EQ(Summary()["stages"][0]["status"], "pending");  // nothing ran
}

TEST_F(TaskTest, AComponentWritesIntoItsOwnFolderOfTheRunFolder) {
  ASSERT_EQ(Run(TestTaskPipeline("steps: 3")), kExitOk);
  EXPECT_EQ(ReadFile(dir_ / "run/task/configured.txt"), "2\n");
}

// What `mimic check` sees in the file: a task that needs a camera, in a stage that names none.
TEST_F(TaskTest, CheckRefusesAStageThatDoesNotGiveTheTaskItsCamera) {
  const std::string yaml = R"(name: t
components:
  robot: {interface: robot, plugin: test_robot, params: {joints: 3, command: effort}}
  task: {interface: task, plugin: picky_task}
  policy: {interface: policy, plugin: zero_policy}
stages:
  - stage: evaluate
    params: {task: task, robot: robot, policy: policy}
)";
  const std::vector<Diagnostic> d = Check(yaml);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].mark.line, 8);
  EXPECT_EQ(d[0].mark.column, 20);  // the task's name in the stage's params
  EXPECT_THAT(d[0].message, HasSubstr("stage 'evaluate' (evaluate): parameter 'task': task 'task' (picky_task) needs a "
                                      "camera that sees the robot: name one with parameter 'camera'"));
}

// A stage's own files, named but not there: found by `mimic check`, before the stages before it run.
TEST_F(TaskTest, CheckFindsAStagesDatasetOrDemonstrationThatIsNotThere) {
  const std::string yaml = R"(name: t
components:
  robot: {interface: robot, plugin: test_robot}
  task: {interface: task, plugin: test_task}
  policy: {interface: policy, plugin: zero_policy}
  cnn: {interface: estimator, plugin: imitation_cnn}
stages:
  - stage: train_estimator
    params: {estimator: cnn, dataset: no_such_dataset}
  - stage: evaluate
    params: {task: task, robot: robot, policy: policy, demonstration: no_such_demo.csv}
)";
  const std::vector<Diagnostic> d = Check(yaml);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].mark.line, 9);
  EXPECT_THAT(d[0].message, HasSubstr("parameter 'dataset': " + (dir_ / "no_such_dataset").string() + ": does not exist"));
  EXPECT_EQ(d[1].mark.line, 11);
  EXPECT_THAT(d[1].message, HasSubstr("parameter 'demonstration': " + (dir_ / "no_such_demo.csv").string() + ": does not exist"));
  // A folder an earlier stage names is that stage's to make: not there yet is fine.
  const std::string made = R"(name: t
components:
  cam: {interface: camera, plugin: test_camera}
  cnn: {interface: estimator, plugin: imitation_cnn}
stages:
  - stage: collect
    params: {hand_camera: cam, robot_frames: 0, hand_frames: 10, dataset: data/made_here}
  - stage: train_estimator
    params: {estimator: cnn, dataset: data/./made_here}
)";
  EXPECT_TRUE(Check(made).empty());
}

// What only the built robot tells (`mimic check --build`, and `mimic run` before any stage).
TEST_F(TaskTest, TheBuiltRobotsCommandKindAndJointsAreCheckedBeforeAnyStageRuns) {
  const std::string yaml = R"(name: t
components:
  cam: {interface: camera, plugin: test_camera}
  robot: {interface: robot, plugin: test_robot, params: {joints: 2}}
  task: {interface: task, plugin: picky_task}
  policy: {interface: policy, plugin: zero_policy}
stages:
  - stage: evaluate
    params: {task: task, robot: robot, camera: cam, policy: policy}
)";
  EXPECT_TRUE(Check(yaml).empty());
  const std::vector<Diagnostic> d = CheckBuilt(yaml);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].mark.line, 9);
  EXPECT_EQ(d[0].mark.column, 33);  // the robot's name in the stage's params
  EXPECT_THAT(d[0].message, HasSubstr("task 'task' (picky_task) needs a robot commanded by effort, but robot 'robot' "
                                      "(test_robot) takes velocity commands"));
  EXPECT_THAT(d[1].message, HasSubstr("works with 3 joint(s), but robot 'robot' (test_robot) has 2"));
  EXPECT_EQ(Run(yaml), kExitInvalid);
  EXPECT_EQ(Summary()["status"], "invalid");
  EXPECT_EQ(Summary()["stages"][0]["status"], "pending");  // nothing ran
}

// A demonstration and an evaluation of the zero policy, seen by the test camera (no ground truth).
static std::string EvaluateWithTestCamera(int episodes) {
  return R"(name: t
seed: 2
components:
  cam: {interface: camera, plugin: test_camera, params: {frames: 1000000}}
  demo_cam: {interface: camera, plugin: test_camera, params: {frames: 12}}
  est: {interface: estimator, plugin: brightest_cell}
  robot: {interface: robot, plugin: test_robot}
  policy: {interface: policy, plugin: zero_policy}
  imitate: {interface: task, plugin: imitate}
stages:
  - stage: demonstrate
    params: {camera: demo_cam, estimator: est, save_frames: false}
  - stage: evaluate
    params: {task: imitate, robot: robot, camera: cam, estimator: est, policy: policy, episodes: )" +
         std::to_string(episodes) + "}\n";
}

TEST_F(TaskTest, EvaluateWithoutGroundTruthSaysSoAndReportsTheReturn) {
  const std::string yaml = EvaluateWithTestCamera(2);
  ASSERT_EQ(Run(yaml), kExitOk);
  const auto m = Summary()["stages"][1]["metrics"];
  EXPECT_TRUE(m["true_error_cells_mean"].is_null());  // the test camera has no ground truth
  EXPECT_TRUE(m["error_cells_mean"].is_number());
  EXPECT_TRUE(m["mean_return"].is_number());
  EXPECT_TRUE(m["std_return"].is_number());
  EXPECT_THAT(ReadFile(dir_ / "run/log.txt"), HasSubstr("true_error_cells_mean not known (no ground truth)"));
}

// The overlay video needs ffmpeg: without it (or when the file cannot be finished) evaluate
// says why in the log, writes its pictures and figures all the same, and leaves no video.
TEST_F(TaskTest, EvaluateWithoutFfmpegSaysWhyThereIsNoVideoAndKeepsItsPictures) {
  const std::string yaml = EvaluateWithTestCamera(1);
  const std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  ::setenv("PATH", (dir_ / "nothing-here").c_str(), 1);
  const int status = Run(yaml);
  ::setenv("PATH", path.c_str(), 1);
  ASSERT_EQ(status, kExitOk);
  const fs::path out = dir_ / "run/02_evaluate";
  EXPECT_THAT(ReadFile(dir_ / "run/log.txt"),
              HasSubstr("evaluate: no overlay video, " + (out / "overlay.mp4").string() + ": no ffmpeg on the PATH"));
  EXPECT_FALSE(fs::exists(out / "overlay.mp4"));
  EXPECT_TRUE(fs::exists(out / "trajectory.png"));
  EXPECT_TRUE(Summary()["stages"][1]["metrics"]["mean_return"].is_number());
}

TEST(ProgressQuiet, SilencesBarsAndLines) {
  Progress::SetQuiet(true);
  ::testing::internal::CaptureStderr();
  {
    Progress p("quiet_job", 10);
    for (int i = 1; i <= 10; ++i) p.Update(i, "note");
  }
  const std::string quiet = ::testing::internal::GetCapturedStderr();
  Progress::SetQuiet(false);
  ::testing::internal::CaptureStderr();
  {
    Progress p("loud_job", 10);
    p.Update(10);
  }
  const std::string loud = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(quiet, "");
  EXPECT_THAT(loud, HasSubstr("loud_job"));
}

// configs/pendulum.yaml in short: 6,000 steps (the config: 20,000), 10 noise-free episodes. An
// untrained policy scores about -1200; the full config about -150 (docs/RESULTS.md).
TEST_F(TaskTest, DdpgLearnsThePendulumSwingUpThroughTheLoop) {
  const std::string yaml = test::EditedConfig(
      "configs/pendulum.yaml", {{"episodes: 100, eval_every: 10", "episodes: 30, eval_every: 0"}, {"episodes: 50}", "episodes: 10}"}});
  ASSERT_EQ(Run(yaml), kExitOk);
  const auto m = Summary()["stages"][1]["metrics"];
  EXPECT_GT(m["mean_return"].get<double>(), -500.0);
  EXPECT_GT(m["upright_fraction"].get<double>(), 0.3);
}

// Starts `mimic ARGS...` (stdout and stderr into `log`); its pid.
pid_t Spawn(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::FILE* out = std::fopen(log.c_str(), "w");
    if (out != nullptr) {
      ::dup2(::fileno(out), 1);
      ::dup2(::fileno(out), 2);
    }
    std::vector<char*> argv{const_cast<char*>(MIMIC_EXE)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(MIMIC_EXE, argv.data());
    ::_exit(127);
  }
  return pid;
}

int Wait(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// metrics.csv without its seconds column (the only one that may differ between two runs).
std::vector<std::vector<std::string>> WithoutSeconds(const fs::path& csv) {
  const auto header = ReadCsvHeader(csv);
  const size_t seconds = size_t(std::find(header.begin(), header.end(), "seconds") - header.begin());
  auto rows = ReadCsvRows(csv);
  for (auto& r : rows) {
    if (seconds < r.size()) r.erase(r.begin() + long(seconds));
  }
  return rows;
}

// Ctrl-C during train_policy, then --resume: the same metrics, weights and evaluation as a run
// that was never stopped (the replay buffer, the sampler's state and the explorer's state are in
// the checkpoint; the episodes after it are run again).
TEST_F(TaskTest, CtrlCDuringTrainPolicyThenResumeGivesTheUninterruptedRun) {
  const std::string yaml =
      test::EditedConfig("configs/pendulum.yaml",
                   {{"actor_hidden: [128, 128], critic_hidden: [128, 128]", "actor_hidden: [32, 32], critic_hidden: [32, 32]"},
                    {"batch: 128, warmup: 1000", "batch: 32, warmup: 300"},
                    {"episodes: 100, eval_every: 10", "episodes: 14, eval_every: 4, eval_episodes: 2, checkpoint_every: 3"},
                    {"episodes: 50}", "episodes: 3}"}});
  std::ofstream(dir_ / "p.yaml") << yaml;
  const std::string pipeline = (dir_ / "p.yaml").string();
  ASSERT_EQ(Wait(Spawn({"run", pipeline, "--run-dir", (dir_ / "a").string()}, dir_ / "a.log")), 0)
      << ReadFile(dir_ / "a.log");

  const pid_t pid = Spawn({"run", pipeline, "--run-dir", (dir_ / "b").string()}, dir_ / "b.log");
  const fs::path metrics = dir_ / "b/01_train_policy/metrics.csv";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(metrics) && ReadCsvRows(metrics).size() >= 7) break;  // mid-way, between checkpoints
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::kill(pid, SIGINT);
  ASSERT_EQ(Wait(pid), 130) << ReadFile(dir_ / "b.log");
  EXPECT_LT(ReadCsvRows(metrics).size(), 14u);
  ASSERT_EQ(Wait(Spawn({"run", "--resume", (dir_ / "b").string()}, dir_ / "b2.log")), 0) << ReadFile(dir_ / "b2.log");

  EXPECT_EQ(WithoutSeconds(dir_ / "a/01_train_policy/metrics.csv"), WithoutSeconds(metrics));
  EXPECT_EQ(ReadFile(dir_ / "a/01_train_policy/policy/ddpg.bin"), ReadFile(dir_ / "b/01_train_policy/policy/ddpg.bin"));
  const auto a = nlohmann::json::parse(ReadFile(dir_ / "a/summary.json"))["stages"][1]["metrics"];
  const auto b = nlohmann::json::parse(ReadFile(dir_ / "b/summary.json"))["stages"][1]["metrics"];
  EXPECT_EQ(a, b);
}

}  // namespace
}  // namespace mimic
