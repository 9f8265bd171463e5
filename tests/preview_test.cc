// The runner and the preview stage, in process, with the test plugins.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include <mimic/files.h>
#include "run_yaml.h"

namespace mimic {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class RunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("mimic_runner_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    registry_.Scan({{MIMIC_TEST_GOOD_DIR, "test"}});
  }
  void TearDown() override { fs::remove_all(dir_); }

  int Run(const std::string& yaml) { return test::RunYaml(dir_, yaml, registry_); }
  nlohmann::json Summary() { return test::RunSummary(dir_); }

  fs::path dir_;
  Registry registry_;
};

const char* kPipeline = R"(name: t
components:
  cam: {interface: camera, plugin: test_camera, params: {frames: 30}}
  est: {interface: estimator, plugin: brightest_cell}
stages:
  - stage: preview
    params: {camera: cam, estimator: est, frames: 100, view_size: 64}
)";

TEST_F(RunnerTest, PreviewWritesFramesCsvSheetAndSummary) {
  ASSERT_EQ(Run(kPipeline), kExitOk);
  const fs::path stage = dir_ / "run/01_preview";
  EXPECT_TRUE(fs::exists(stage / "contact_sheet.png"));
  EXPECT_TRUE(fs::exists(stage / "frames/frame_0029.png"));
  EXPECT_FALSE(fs::exists(stage / "frames/frame_0030.png"));  // the camera ended at 30
  std::ifstream csv(stage / "estimates.csv");
  std::string line;
  int rows = -1;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 30);
  const nlohmann::json s = Summary();
  EXPECT_EQ(s["status"], "ok");
  EXPECT_EQ(s["stages"][0]["status"], "ok");
  EXPECT_EQ(s["stages"][0]["metrics"]["frames"], 30.0);
  EXPECT_EQ(s["stages"][0]["metrics"]["cell_accuracy"], 1.0);
  EXPECT_TRUE(fs::exists(dir_ / "run/pipeline.yaml"));
  EXPECT_TRUE(fs::exists(dir_ / "run/resolved.yaml"));
  EXPECT_TRUE(fs::exists(dir_ / "run/log.txt"));
}

TEST_F(RunnerTest, AFactoryThatThrowsIsNamedWithComponentPluginAndLibrary) {
  const std::string yaml = R"(components:
  cam: {interface: camera, plugin: throwing_camera}
stages:
  - stage: preview
    params: {camera: cam}
)";
  EXPECT_EQ(Run(yaml), kExitFailed);
  const nlohmann::json s = Summary();
  EXPECT_EQ(s["status"], "failed");
  const std::string error = s["error"];
  EXPECT_THAT(error, HasSubstr("component 'cam' (plugin throwing_camera from "));
  EXPECT_THAT(error, HasSubstr("mimic_test_good.so"));
  EXPECT_THAT(error, HasSubstr("/dev/video9"));
}

TEST_F(RunnerTest, AFailingGrabIsNamedAndTheRunFolderKept) {
  const std::string yaml = R"(components:
  cam: {interface: camera, plugin: failing_camera}
stages:
  - stage: preview
    params: {camera: cam}
)";
  EXPECT_EQ(Run(yaml), kExitFailed);
  const nlohmann::json s = Summary();
  EXPECT_EQ(s["stages"][0]["status"], "failed");
  const std::string error = s["error"];
  EXPECT_THAT(error, HasSubstr("stage 'preview'"));
  EXPECT_THAT(error, HasSubstr("component 'cam' (failing_camera): error: "));
  EXPECT_THAT(error, HasSubstr("device unplugged"));
  EXPECT_TRUE(fs::exists(dir_ / "run/01_preview/estimates.csv"));
}

TEST_F(RunnerTest, TheSameSeedGivesTheSameOutputs) {
  ASSERT_EQ(Run(kPipeline), kExitOk);
  const std::string first = ReadFile(dir_ / "run/01_preview/estimates.csv");
  fs::remove_all(dir_ / "run");
  ASSERT_EQ(Run(kPipeline), kExitOk);
  EXPECT_EQ(ReadFile(dir_ / "run/01_preview/estimates.csv"), first);
}

}  // namespace
}  // namespace mimic
