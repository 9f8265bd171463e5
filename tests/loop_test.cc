// The imitation loop with the real plugins: demonstrate -> train_policy -> evaluate writes what
// it should, and the heuristic H_t alone (mu = 0, a perfect estimator) tracks the hand.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <mimic/csv.h>
#include <mimic/files.h>
#include <nlohmann/json.hpp>

#include "run_yaml.h"
#include "workflow/loop_stage.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

const std::string kWorld = std::string(R"(
  arm:
    interface: robot
    plugin: bullet_arm
    params: {urdf: )") + MIMIC_SOURCE_DIR + R"(/configs/urdf/mimic_arm.urdf, initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0]}
  camera: {interface: camera, plugin: sim_camera, params: {scene: arm, width: 32, height: 32}}
  demo: {interface: camera, plugin: human_demo, params: {scene: arm, width: 32, height: 32, duration: 2.0, fps: 15}}
  imitate: {interface: task, plugin: imitate}
)";

class LoopTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mimic_loop_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    registry_.Scan({{MIMIC_BUILTIN_PLUGIN_DIR, "built-in"}, {MIMIC_TEST_GOOD_DIR, "test"}});
  }
  void TearDown() override { fs::remove_all(dir_); }
  int Run(const std::string& yaml) { return test::RunYaml(dir_, yaml, registry_); }
  nlohmann::json Summary() { return test::RunSummary(dir_); }
  // The column of `csv`'s header called `name`.
  static size_t Column(const fs::path& csv, const std::string& name) {
    const auto h = ReadCsvHeader(csv);
    const auto it = std::find(h.begin(), h.end(), name);
    EXPECT_NE(it, h.end()) << "no column " << name;
    return size_t(it - h.begin());
  }
  // Header included, as a row.
  std::vector<std::vector<std::string>> Csv(const fs::path& p) {
    auto rows = ReadCsvRows(p);
    rows.insert(rows.begin(), std::vector<std::string>{"header"});
    return rows;
  }
  fs::path dir_;
  Registry registry_;
};

TEST_F(LoopTest, DemonstrateTrainPolicyEvaluateWriteTheirOutputs) {
  const std::string yaml = "name: loop\nseed: 2\ncomponents:" + kWorld + R"(
  cnn: {interface: estimator, plugin: imitation_cnn, params: {input: 16, channels: [4, 4, 4], hidden: 8}}
  ddpg: {interface: policy, plugin: ddpg, params: {actor_hidden: [16], critic_hidden: [16], batch: 8, warmup: 10}}
  heuristic: {interface: explorer, plugin: heuristic}
stages:
  - stage: demonstrate
    params: {camera: demo, estimator: cnn}
  - stage: train_policy
    params: {task: imitate, robot: arm, camera: camera, estimator: cnn, policy: ddpg, explorer: heuristic, episodes: 3, eval_every: 1}
  - stage: evaluate
    params: {task: imitate, robot: arm, camera: camera, estimator: cnn, policy: ddpg, episodes: 2, view_size: 64}
)";
  ASSERT_EQ(Run(yaml), kExitOk);
  const auto s = Summary();
  EXPECT_EQ(s["stages"][0]["metrics"]["steps"], 31.0);  // 2 s at 15 fps, both ends
  EXPECT_TRUE(fs::exists(dir_ / "run/01_demonstrate/trajectory.png"));
  EXPECT_EQ(Csv(dir_ / "run/01_demonstrate/demonstration.csv").size(), 32u);
  const auto metrics = Csv(dir_ / "run/02_train_policy/metrics.csv");
  ASSERT_EQ(metrics.size(), 4u);
  // One column per reward term of the task and per metric, in training and in evaluation.
  EXPECT_THAT(ReadCsvHeader(dir_ / "run/02_train_policy/metrics.csv"), ::testing::IsSupersetOf({"return", "reward_tracking", "reward_button", "success",
                                                   "true_error_cells_mean", "eval_return", "eval_std_return",
                                                   "eval_success_rate", "eval_true_error_cells_mean"}));
  EXPECT_EQ(metrics[3][1], "90");     // 3 episodes x 30 steps
  EXPECT_NE(metrics[3][Column(dir_ / "run/02_train_policy/metrics.csv", "eval_return")], "");  // evaluated after every episode
  EXPECT_TRUE(fs::exists(dir_ / "run/02_train_policy/policy/ddpg.bin"));
  // evaluate gets the policy of the best noise-free evaluation, not the last one.
  EXPECT_TRUE(fs::exists(dir_ / "run/02_train_policy/best_policy/ddpg.bin"));
  EXPECT_THAT(s["stages"][1]["artifacts"]["policy"].get<std::string>(), ::testing::EndsWith("best_policy"));
  EXPECT_GE(s["stages"][1]["metrics"]["best_episode"].get<double>(), 1.0);
  EXPECT_TRUE(fs::exists(dir_ / "run/02_train_policy/curves.png"));
  EXPECT_EQ(Csv(dir_ / "run/03_evaluate/evaluation.csv").size(), 3u);
  EXPECT_TRUE(fs::exists(dir_ / "run/03_evaluate/overlay_sheet.png"));
  EXPECT_TRUE(s["stages"][2]["metrics"].contains("true_error_cells_mean"));
  EXPECT_TRUE(s["stages"][2]["metrics"].contains("button_success_rate"));
  EXPECT_TRUE(s["stages"][2]["metrics"]["mean_return"].is_number());
  EXPECT_TRUE(s["stages"][2]["metrics"]["std_return"].is_number());
}

// The two criteria on evaluations where they disagree: all episodes pressed at a low return
// against most of them at a high one.
TEST(KeepBestBy, ReturnAloneOrSuccessFirst) {
  EpisodeSummary pressed_all, tracks_well;
  pressed_all.success_rate = 1.0;
  pressed_all.mean_return = -114.6;
  tracks_well.success_rate = 0.8;
  tracks_well.mean_return = -44.7;
  EXPECT_TRUE(BetterEvaluation("return", tracks_well, pressed_all.success_rate, pressed_all.mean_return));
  EXPECT_FALSE(BetterEvaluation("return", pressed_all, tracks_well.success_rate, tracks_well.mean_return));
  EXPECT_FALSE(BetterEvaluation("success_then_return", tracks_well, pressed_all.success_rate, pressed_all.mean_return));
  EXPECT_TRUE(BetterEvaluation("success_then_return", pressed_all, tracks_well.success_rate, tracks_well.mean_return));
  // Equal success: the return decides; equal is not better (the first of equals stays).
  EpisodeSummary same = pressed_all;
  EXPECT_FALSE(BetterEvaluation("success_then_return", same, pressed_all.success_rate, pressed_all.mean_return));
  EXPECT_FALSE(BetterEvaluation("return", same, pressed_all.success_rate, pressed_all.mean_return));
  same.mean_return += 1;
  EXPECT_TRUE(BetterEvaluation("success_then_return", same, pressed_all.success_rate, pressed_all.mean_return));
  // The first evaluation beats the empty record, by either.
  EXPECT_TRUE(BetterEvaluation("return", tracks_well, -1, -INFINITY));
  EXPECT_TRUE(BetterEvaluation("success_then_return", tracks_well, -1, -INFINITY));
  EXPECT_THROW(BetterEvaluation("success", tracks_well, -1, -INFINITY), Error);
}

// keep_best_by: the published policy is the evaluation that the criterion ranks first (the first
// of equals), read back from metrics.csv; the criterion changes which policy is kept, nothing of
// the training (the same metrics.csv either way).
TEST_F(LoopTest, KeepBestByPicksTheEvaluationItsCriterionRanksFirst) {
  const auto yaml = [](const std::string& by) {
    // The arm starts a little elsewhere each episode (evaluations that go up and down).
    std::string world = kWorld;
    const std::string initial = "initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0]";
    world.replace(world.find(initial), initial.size(), initial + ", init_noise: 0.3");
    return "name: keep_best\nseed: 3\ncomponents:" + world + R"(
  oracle: {interface: estimator, plugin: label_oracle}
  ddpg: {interface: policy, plugin: ddpg, params: {actor_hidden: [16], critic_hidden: [16], batch: 8, warmup: 10}}
  heuristic: {interface: explorer, plugin: heuristic}
stages:
  - stage: demonstrate
    params: {camera: demo, estimator: oracle, smooth: 1}
  - stage: train_policy
    params: {task: imitate, robot: arm, camera: camera, estimator: oracle, policy: ddpg, explorer: heuristic, episodes: 8,
             eval_every: 1, eval_episodes: 2, keep_best_by: )" + by + "}\n";
  };
  struct Eval {
    int64_t episode;
    double ret, success;
  };
  std::vector<std::vector<std::string>> first_rows;
  for (const std::string by : {"return", "success_then_return"}) {
    fs::remove_all(dir_ / "run");
    ASSERT_EQ(Run(yaml(by)), kExitOk) << by;
    const fs::path csv = dir_ / "run/02_train_policy/metrics.csv";
    const size_t ret = Column(csv, "eval_return"), success = Column(csv, "eval_success_rate");
    std::vector<std::vector<std::string>> rows = ReadCsvRows(csv);
    ASSERT_EQ(rows.size(), 8u);
    std::vector<Eval> evals;
    for (const auto& r : rows) evals.push_back({std::stoll(r[0]), std::stod(r[ret]), std::stod(r[success])});
    const Eval* best = &evals[0];
    for (const Eval& e : evals) {
      const bool better = by == "return" ? e.ret > best->ret
                                         : e.success > best->success || (e.success == best->success && e.ret > best->ret);
      if (better) best = &e;
    }
    std::string table;
    for (const Eval& e : evals) table += " " + std::to_string(e.episode) + ":" + std::to_string(e.ret) + "/" + std::to_string(e.success);
    const auto s = Summary();
    EXPECT_EQ(s["stages"][1]["metrics"]["best_episode"].get<double>(), double(best->episode)) << by << table;
    const nlohmann::json progress = nlohmann::json::parse(ReadFile(dir_ / "run/02_train_policy/policy/progress.json", 1 << 20));
    EXPECT_EQ(progress["keep_best_by"], by);
    EXPECT_EQ(progress["best_episode"], best->episode) << by;
    // A ranking that means something: the best is neither the first evaluation nor the last.
    EXPECT_NE(best->episode, evals.front().episode) << by << table;
    EXPECT_NE(best->episode, evals.back().episode) << by << table;
    const size_t seconds = Column(csv, "seconds");
    for (auto& r : rows) r[seconds].clear();
    if (first_rows.empty()) {
      first_rows = rows;
    } else {
      EXPECT_EQ(rows, first_rows) << "the criterion changed the training";
    }
  }
}

TEST_F(LoopTest, TheHeuristicAloneTracksTheHand) {
  // mu = 0, the truth as the estimator: only H_t moves the arm. Long enough to learn the image
  // Jacobian and reach the hand's path.
  const std::string yaml = "name: heuristic\nseed: 3\ncomponents:" + kWorld + R"(
  oracle: {interface: estimator, plugin: label_oracle}
  zero: {interface: policy, plugin: zero}
  heuristic: {interface: explorer, plugin: heuristic, params: {fade: false}}
stages:
  - stage: demonstrate
    params: {camera: demo, estimator: oracle, smooth: 1}
  - stage: train_policy
    params: {task: imitate, robot: arm, camera: camera, estimator: oracle, policy: zero, explorer: heuristic, episodes: 3, eval_every: 0}
)";
  ASSERT_EQ(Run(yaml), kExitOk);
  const auto metrics = Csv(dir_ / "run/02_train_policy/metrics.csv");
  ASSERT_EQ(metrics.size(), 4u);
  const size_t c = Column(dir_ / "run/02_train_policy/metrics.csv", "true_error_cells_mean");
  const double first = std::stod(metrics[1][c]), last = std::stod(metrics[3][c]);
  EXPECT_LT(last, 1.0) << "first episode " << first;  // mean true error, grid cells
}

}  // namespace
}  // namespace mimic
