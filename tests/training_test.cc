// collect -> train_estimator -> preview with the real plugins (pattern_camera, imitation_cnn):
// the CNN learns, the run folder holds its pictures, and an interrupted run resumes.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <algorithm>
#include <fstream>
#include <sstream>
#include <thread>

#include <mimic/files.h>
#include <mimic/stop.h>
#include <nlohmann/json.hpp>

#include "learn_pipeline.h"
#include "run_yaml.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

// A 2x2 grid and a small CNN keep this quick; the marker moves at random.
std::string Pipeline(int epochs) { return test::LearnPipeline(epochs); }

class TrainingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mimic_train_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    registry_.Scan({{MIMIC_BUILTIN_PLUGIN_DIR, "built-in"}});
  }
  void TearDown() override {
    ClearStopRequest();
    fs::remove_all(dir_);
  }
  int Run(const std::string& yaml, bool resume = false) { return test::RunYaml(dir_, yaml, registry_, resume); }
  nlohmann::json Summary() { return test::RunSummary(dir_); }
  int MetricRows() {
    std::ifstream in(dir_ / "run/02_train_estimator/metrics.csv");
    std::string l;
    int n = -1;
    while (std::getline(in, l)) ++n;
    return n;
  }
  fs::path dir_;
  Registry registry_;
};

TEST_F(TrainingTest, TheCnnLearnsAndTheRunFolderHasItsPictures) {
  ASSERT_EQ(Run(Pipeline(6)), kExitOk);
  const auto s = Summary();
  EXPECT_EQ(s["stages"][0]["metrics"]["hand_frames"], 300.0);
  const double accuracy = s["stages"][1]["metrics"]["val_accuracy"];
  EXPECT_GT(accuracy, 0.85) << "chance is 0.25";
  EXPECT_GT(s["stages"][2]["metrics"]["cell_accuracy"].get<double>(), 0.85);
  for (const char* f : {"metrics.csv", "curves.png", "confusion.png", "weights.bin", "checkpoint/checkpoint.bin", "checkpoint/progress.json"}) {
    EXPECT_TRUE(fs::exists(dir_ / "run/02_train_estimator" / f)) << f;
  }
  EXPECT_EQ(MetricRows(), 6);
  EXPECT_TRUE(fs::exists(dir_ / "run/01_collect/dataset/manifest.json"));
  EXPECT_TRUE(fs::exists(dir_ / "run/02_train_estimator/model.onnx"));
  EXPECT_TRUE(fs::exists(dir_ / "run/02_train_estimator/model.onnx.yaml"));

  // The preview's accuracy away from the cell borders, recomputed from its estimates.csv.
  std::ifstream csv(dir_ / "run/03_preview/estimates.csv");
  std::string line;
  std::getline(csv, line);
  int off = 0, off_hit = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_GE(f.size(), 11u) << line;
    const double u = std::stod(f[7]) * 2, v = std::stod(f[8]) * 2;  // the 2x2 grid of learn_pipeline.h
    const double fu = u - std::floor(u), fv = v - std::floor(v);
    if (std::min({fu, 1 - fu, fv, 1 - fv}) < 0.05) continue;
    ++off;
    off_hit += f[10] == "1";
  }
  const auto& preview = s["stages"][2]["metrics"];
  ASSERT_GT(off, 0);
  EXPECT_EQ(preview["frames_off_borders"].get<double>(), off);
  EXPECT_DOUBLE_EQ(preview["cell_accuracy_off_borders"].get<double>(), double(off_hit) / off);
  EXPECT_TRUE(preview.contains("cell_accuracy_hand"));
}

TEST_F(TrainingTest, AnInterruptedRunResumesFromItsLastCheckpoint) {
  // Stop once the second epoch's checkpoint is on disk.
  std::thread stopper([this] {
    const fs::path state = dir_ / "run/02_train_estimator/checkpoint/progress.json";
    for (int i = 0; i < 6000; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      try {
        if (fs::exists(state) && nlohmann::json::parse(ReadFile(state))["epoch"] >= 2) break;
      } catch (...) {
      }
    }
    RequestStop();
  });
  const int first = Run(Pipeline(8));
  stopper.join();
  ASSERT_EQ(first, kExitStopped);
  auto s = Summary();
  EXPECT_EQ(s["status"], "stopped");
  EXPECT_EQ(s["stages"][0]["status"], "ok");
  const int done_before = MetricRows();
  EXPECT_GE(done_before, 2);
  EXPECT_LT(done_before, 8);

  ClearStopRequest();
  ASSERT_EQ(Run(Pipeline(8), /*resume=*/true), kExitOk);
  s = Summary();
  EXPECT_EQ(s["status"], "ok");
  EXPECT_EQ(s["stages"][1]["metrics"]["epochs"], 8.0);
  EXPECT_EQ(MetricRows(), 8);  // the epochs before the stop were not trained again
  EXPECT_EQ(s["stages"][0]["metrics"]["hand_frames"], 300.0);  // collect was not run again
}

TEST_F(TrainingTest, ResumingARunKilledBeforeItsFirstSummaryStartsIt) {
  // What a SIGKILL right after `mimic run` created the folder leaves: the folder, nothing else.
  fs::create_directories(dir_ / "run");
  ASSERT_EQ(Run(Pipeline(1), /*resume=*/true), kExitOk);
  EXPECT_EQ(Summary()["status"], "ok");
  EXPECT_EQ(MetricRows(), 1);
}

TEST_F(TrainingTest, ResumeRefusesAChangedPipeline) {
  ASSERT_EQ(Run(Pipeline(1)), kExitOk);
  std::ofstream(dir_ / "p.yaml") << Pipeline(2);
  std::vector<Diagnostic> d;
  PipelineSpec spec = ParsePipelineFile(dir_ / "p.yaml", d);
  ValidatedPipeline p;
  ASSERT_TRUE(Validate(spec, registry_, &p).empty());
  RunOptions o;
  o.run_dir = dir_ / "run";
  o.resume = true;
  EXPECT_THROW(RunPipeline(p, o), Error);
}

}  // namespace
}  // namespace mimic
