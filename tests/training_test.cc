// collect -> train_estimator -> preview with the real plugins (pattern_camera, imitation_cnn):
// the CNN learns, the run folder holds its pictures, and an interrupted run resumes.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <algorithm>
#include <fstream>
#include <numeric>
#include <sstream>
#include <thread>

#include <mimic/csv.h>
#include <mimic/dataset.h>
#include <mimic/files.h>
#include <mimic/stop.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "learn_pipeline.h"
#include "workflow/progress_record.h"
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

// The mean red chromaticity, R / (R + G + B), of each frame's hand (the pixels far from the plain
// background): the skin tone, whatever the shading.
std::vector<double> HandTone(const fs::path& dataset) {
  const Dataset d = Dataset::Load(dataset);
  std::vector<double> out;
  for (size_t i = 0; i < d.size(); ++i) {
    const cv::Mat img = d.Image(i);
    const cv::Vec3b bg = img.at<cv::Vec3b>(0, 0);
    double sum = 0;
    int n = 0;
    for (int y = 0; y < img.rows; ++y) {
      for (int x = 0; x < img.cols; ++x) {
        const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
        if (std::abs(p[0] - bg[0]) + std::abs(p[1] - bg[1]) + std::abs(p[2] - bg[2]) < 60) continue;
        sum += p[2] / std::max(1.0, double(p[0]) + p[1] + p[2]);
        ++n;
      }
    }
    out.push_back(n > 0 ? sum / n : 0.0);
  }
  return out;
}

// --resume and a metrics.csv that something happened to (a reviewer's cases, session 15): the
// header and rows 1..last, each once, whatever the file held.
TEST_F(TrainingTest, AResumedStagesCsvHoldsItsHeaderAndEachRowBeforeTheCheckpointOnce) {
  const fs::path csv = dir_ / "metrics.csv";
  const std::string header = "epoch,loss";
  EXPECT_EQ(ResumeCsvRows(csv, header, 3), 0);  // deleted: the header, no rows (warned)
  EXPECT_EQ(ReadFile(csv), "epoch,loss\n");
  std::ofstream(csv) << "epoch,loss\n1,0.9\n2,0.8\n3,0.7\n3,0.7\n4,0.6\n5,0.5";  // a row twice, rows after, one cut off
  EXPECT_EQ(ResumeCsvRows(csv, header, 3), 3);
  EXPECT_EQ(ReadFile(csv), "epoch,loss\n1,0.9\n2,0.8\n3,0.7\n");
  std::ofstream(csv) << "epoch,loss\n1,0.9\n3,0.7\n";  // a row lost
  EXPECT_EQ(ResumeCsvRows(csv, header, 3), 2);
  EXPECT_EQ(ReadFile(csv), "epoch,loss\n1,0.9\n3,0.7\n");
  std::ofstream(csv) << "episode,return\n1,5\n";  // another stage's file
  EXPECT_EQ(ResumeCsvRows(csv, header, 1), 0);
  EXPECT_EQ(ReadFile(csv), "epoch,loss\n");
  std::ofstream(csv) << "epoch,lo";  // cut inside its header
  EXPECT_EQ(ResumeCsvRows(csv, header, 2), 0);
  EXPECT_EQ(ReadFile(csv), "epoch,loss\n");
  std::ofstream(csv) << "epoch,loss\r\n1,0.9\r\n2,0.8\r\n";  // Windows line endings
  EXPECT_EQ(ResumeCsvRows(csv, header, 2), 2);
  EXPECT_EQ(ReadFile(csv), "epoch,loss\n1,0.9\n2,0.8\n");
  std::ofstream(csv) << "epoch,loss\n2,0.9\n4,0.8\n";  // one row a round of two (mpirun -np 2)
  EXPECT_EQ(ResumeCsvRows(csv, header, 4), 2);
}

// human_demo in random mode draws a new person (hand size, skin tone) every person_frames, so a
// collected dataset holds many hands (it held one per collect: the CNN then met a new hand only in
// held-out data). Four people of ten frames against one person for forty.
TEST_F(TrainingTest, RandomHandsAreANewPersonEveryPersonFrames) {
  const auto f_ratio = [&](int person_frames) {
    fs::remove_all(dir_ / "run");
    const std::string yaml =
        "name: hands\nseed: 3\ncomponents:\n"
        "  hands: {interface: camera, plugin: human_demo, params: {mode: random, width: 128, height: 128, person_frames: " +
        std::to_string(person_frames) + "}}\n"
        "stages:\n  - stage: collect\n    params: {hand_camera: hands, robot_frames: 0, hand_frames: 40}\n";
    EXPECT_EQ(Run(yaml), 0);
    const std::vector<double> b = HandTone(dir_ / "run/01_collect/dataset");
    EXPECT_EQ(b.size(), 40u);
    // One-way analysis of variance over the four chunks of ten frames: F = 10 x the variance of
    // the chunks' means over the mean variance inside a chunk; about 1 when all are one hand.
    std::vector<double> means;
    double inside = 0;
    for (size_t e = 0; e + 10 <= b.size(); e += 10) {
      const double m = std::accumulate(b.begin() + e, b.begin() + e + 10, 0.0) / 10.0;
      double v = 0;
      for (size_t i = e; i < e + 10; ++i) v += (b[i] - m) * (b[i] - m) / 9.0;
      inside += v / 4.0;
      means.push_back(m);
    }
    const double grand = std::accumulate(means.begin(), means.end(), 0.0) / 4.0;
    double between = 0;
    for (double m : means) between += 10.0 * (m - grand) * (m - grand) / 3.0;
    return between / std::max(inside, 1e-12);
  };
  const double many = f_ratio(10), one = f_ratio(0);
  RecordProperty("f_many_hands", std::to_string(many));
  RecordProperty("f_one_hand", std::to_string(one));
  EXPECT_GT(many, 3.0) << "a person every ten frames should show different hands (F > 2.9: p < 0.05)";
  EXPECT_LT(one, 2.5) << "one hand: the chunks of ten frames should agree";
}

// collect resets the robot every hand_scene_frames hand frames, so the scene a sim hand camera
// draws behind the hands (the button, moved by button_jitter) changes as in the robot's frames;
// it was one button behind every hand. The per-pixel median of ten frames is the scene without
// the hand (it is somewhere else in each); medians of four chunks of ten are compared.
TEST_F(TrainingTest, HandFramesShowTheSceneMovingEveryHandSceneFrames) {
  const auto spread = [&](int scene_frames) {
    fs::remove_all(dir_ / "run");
    const std::string yaml =
        "name: hands\nseed: 3\ncomponents:\n"
        "  arm: {interface: robot, plugin: bullet_arm, params: {urdf: " MIMIC_SOURCE_DIR "/configs/urdf/mimic_arm.urdf, "
        "button_jitter: [0.04, 0.08]}}\n"
        "  hands: {interface: camera, plugin: human_demo, params: {scene: arm, mode: random, width: 96, height: 96}}\n"
        "stages:\n  - stage: collect\n    params: {robot: arm, hand_camera: hands, robot_frames: 0, hand_frames: 40, "
        "hand_scene_frames: " + std::to_string(scene_frames) + "}\n";
    EXPECT_EQ(Run(yaml), 0);
    const Dataset d = Dataset::Load(dir_ / "run/01_collect/dataset");
    EXPECT_EQ(d.size(), 40u);
    std::vector<cv::Mat> medians;
    for (size_t chunk = 0; chunk + 10 <= d.size(); chunk += 10) {
      std::vector<cv::Mat> frames;
      for (size_t i = chunk; i < chunk + 10; ++i) frames.push_back(d.Image(i));
      cv::Mat median(frames[0].size(), CV_8UC3);
      for (int y = 0; y < median.rows; ++y) {
        for (int x = 0; x < median.cols; ++x) {
          for (int c = 0; c < 3; ++c) {
            std::vector<uchar> v;
            for (const cv::Mat& f : frames) v.push_back(f.at<cv::Vec3b>(y, x)[c]);
            std::nth_element(v.begin(), v.begin() + 5, v.end());
            median.at<cv::Vec3b>(y, x)[c] = v[5];
          }
        }
      }
      medians.push_back(median);
    }
    // Pixels that differ by more than 40 (of 255, summed over channels) between the first chunk's
    // scene and any other's.
    int moved = 0;
    for (size_t k = 1; k < medians.size(); ++k) {
      cv::Mat diff;
      cv::absdiff(medians[0], medians[k], diff);
      for (int y = 0; y < diff.rows; ++y) {
        for (int x = 0; x < diff.cols; ++x) {
          const cv::Vec3b p = diff.at<cv::Vec3b>(y, x);
          moved += p[0] + p[1] + p[2] > 40;
        }
      }
    }
    return moved;
  };
  const int moving = spread(10), still = spread(0);
  RecordProperty("pixels_changed_moving_scene", moving);
  RecordProperty("pixels_changed_still_scene", still);
  EXPECT_GT(moving, 60) << "the button should move between chunks (a 96x96 view)";
  EXPECT_LT(still, moving / 4) << "one scene: the chunks' backgrounds should agree";
}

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

// The stages of a fine-tuning: new frames, then a second training of `cnn` (the names give the
// seeds).
constexpr char kFineTuneStages[] = R"(  - stage: collect
    name: more
    params: {hand_camera: cam, robot_frames: 0, hand_frames: 300, grid: 2}
  - stage: train_estimator
    name: tune
    params: {estimator: cnn, epochs: 1, patience: 1000, learning_rate: 0.0003}
)";

// Fine-tuning: a second train_estimator stage on the same estimator starts from the weights the
// first one kept, here on new frames from a second collect (the dataset the last collect made).
// Its first epoch is then already as good as the first stage's end, where the first stage's own
// first epoch, from random weights, was not.
TEST_F(TrainingTest, ASecondTrainingOfTheSameEstimatorStartsFromItsWeights) {
  std::string yaml = test::LearnPipeline(6);
  yaml.insert(yaml.find("  - stage: preview"), kFineTuneStages);
  ASSERT_EQ(Run(yaml), kExitOk);
  const auto s = Summary();
  ASSERT_EQ(s["stages"].size(), 5u);
  const auto first_epoch_accuracy = [this](const char* stage) {
    const auto rows = ReadCsvRows(dir_ / "run" / stage / "metrics.csv");
    EXPECT_FALSE(rows.empty()) << stage;
    return rows.empty() ? 0.0 : std::stod(rows.front().at(3));
  };
  const double scratch = first_epoch_accuracy("02_train_estimator");
  const double trained = s["stages"][1]["metrics"]["val_accuracy"];
  const double tuned = first_epoch_accuracy("04_tune");
  RecordProperty("first_epoch_from_scratch", std::to_string(scratch));
  RecordProperty("first_epoch_fine_tuned", std::to_string(tuned));
  EXPECT_LT(scratch, trained - 0.1) << "one epoch from random weights should not have learnt it yet";
  EXPECT_GT(tuned, trained - 0.05) << "the second training should start where the first ended";
  EXPECT_NE(s["stages"][2]["artifacts"]["dataset"], s["stages"][0]["artifacts"]["dataset"]);
  EXPECT_EQ(s["stages"][3]["metrics"]["train_frames"].get<double>() + s["stages"][3]["metrics"]["val_frames"].get<double>(), 300.0);
}

// What docs/RESULTS.md's fine-tuning figures rest on: a fine-tuning run as a pipeline of its own,
// the component given the first training's weights.bin, gives the bits the same stages give at
// the end of the whole pipeline (the same weights.bin, the same metrics), the collected frames
// included: the seeds come from the names, and Reset reseeds the camera.
TEST_F(TrainingTest, FineTuningFromWeightsFileMatchesTheStagesInOnePipeline) {
  std::string whole = test::LearnPipeline(3);
  whole.insert(whole.find("  - stage: preview"), kFineTuneStages);
  ASSERT_EQ(Run(whole), kExitOk);
  fs::rename(dir_ / "run", dir_ / "whole");

  std::string alone = test::LearnPipeline(3);
  const std::string hidden = "hidden: 16}";
  ASSERT_NE(alone.find(hidden), std::string::npos);
  alone.replace(alone.find(hidden), hidden.size(),
                "hidden: 16, weights: " + (dir_ / "whole/02_train_estimator/weights.bin").string() + "}");
  alone = alone.substr(0, alone.find("stages:\n") + 8) + kFineTuneStages;
  ASSERT_EQ(Run(alone), kExitOk);

  EXPECT_EQ(ReadFile(dir_ / "whole/03_more/dataset/labels.csv"), ReadFile(dir_ / "run/01_more/dataset/labels.csv"));
  EXPECT_TRUE(ReadFile(dir_ / "whole/03_more/dataset/images/000000.png") == ReadFile(dir_ / "run/01_more/dataset/images/000000.png"))
      << "the first collected frame differs";
  EXPECT_TRUE(ReadFile(dir_ / "whole/04_tune/weights.bin") == ReadFile(dir_ / "run/02_tune/weights.bin")) << "weights.bin differ";
  const auto a = ReadCsvRows(dir_ / "whole/04_tune/metrics.csv"), b = ReadCsvRows(dir_ / "run/02_tune/metrics.csv");
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(std::vector<std::string>(a[0].begin(), a[0].end() - 1), std::vector<std::string>(b[0].begin(), b[0].end() - 1))
      << "every column but the seconds";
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
