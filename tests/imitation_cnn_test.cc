// imitation_cnn's training options: the moving average of the weights (`average`), the finer heat map
// (`subcells`) and the loss on its expected point (`point_loss`), each through the plugin as a
// pipeline builds it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <mimic/nn/blob_file.h>

#include <filesystem>
#include <random>

#include "estimators.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

class ImitationCnnTest : public test::EstimatorsTest {
 protected:
  ImitationCnnTest() : EstimatorsTest("mimic_cnn") {}
  // The arrays of a weights file, in order.
  static std::vector<nn::Matrix> Arrays(const fs::path& file) {
    std::vector<nn::Matrix> out;
    for (auto& [name, m] : nn::LoadBlobFile(file).blobs) out.push_back(m);
    return out;
  }
  // One training step on a batch of squares drawn from `seed`.
  static void Step(TrainableEstimator& t, uint64_t seed) {
    std::mt19937_64 rng(seed);
    StepOnSquares(t, rng, 1);
  }
};

// With `average: 0.5` the saved weights are the moving average of the trained ones, with the
// warm-up decay min(0.5, (1 + t) / (10 + t)): two networks from the same weights, one averaging,
// one not, trained on the same batches.
TEST_F(ImitationCnnTest, AveragedWeightsAreTheMovingAverageOfTheTrainedOnes) {
  Build("  plain: {interface: estimator, plugin: imitation_cnn, params: {input: 32, threads: 1}}\n"
        "  averaged: {interface: estimator, plugin: imitation_cnn, params: {input: 32, threads: 1, average: 0.5}}\n");
  TrainableEstimator& plain = Trainable("plain");
  TrainableEstimator& averaged = Trainable("averaged");
  plain.BeginTraining(1, 3e-3);
  averaged.BeginTraining(1, 3e-3);
  std::vector<std::vector<nn::Matrix>> live;  // the plain network's weights after 0, 1, 2, ... steps
  plain.SaveWeights(dir_ / "w.bin");
  averaged.LoadWeights(dir_ / "w.bin");  // the same start (components draw their own seeds)
  live.push_back(Arrays(dir_ / "w.bin"));
  std::vector<nn::Matrix> expected = live[0];
  for (int t = 1; t <= 12; ++t) {
    Step(plain, 100 + t);
    Step(averaged, 100 + t);
    plain.SaveWeights(dir_ / "w.bin");
    live.push_back(Arrays(dir_ / "w.bin"));
    const float decay = float(std::min(0.5, (1.0 + t) / (10.0 + t)));
    for (size_t i = 0; i < expected.size(); ++i) expected[i] = (1.0f - decay) * live[t][i] + decay * expected[i];
  }
  averaged.SaveWeights(dir_ / "a.bin");
  const std::vector<nn::Matrix> got = Arrays(dir_ / "a.bin");
  ASSERT_EQ(got.size(), expected.size());
  double moved = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_LT((got[i] - expected[i]).cwiseAbs().maxCoeff(), 1e-6) << "array " << i;
    moved = std::max(moved, double((got[i] - live.back()[i]).cwiseAbs().maxCoeff()));
  }
  EXPECT_GT(moved, 1e-4) << "the average equals the last weights: nothing was averaged";
}

// A checkpoint carries the average: training resumed from it gives the very weights an
// uninterrupted run gives.
TEST_F(ImitationCnnTest, ACheckpointCarriesTheAverage) {
  const std::string yaml = "  a: {interface: estimator, plugin: imitation_cnn, params: {input: 32, threads: 1, average: 0.9}}\n";
  Build(yaml);
  TrainableEstimator& a = Trainable("a");
  a.BeginTraining(1, 3e-3);
  std::mt19937_64 rng(5);
  StepOnSquares(a, rng, 10);
  a.SaveCheckpoint(dir_ / "c.bin");
  std::mt19937_64 rest = rng;
  StepOnSquares(a, rng, 5);
  a.SaveWeights(dir_ / "uninterrupted.bin");

  // A fresh component: without the average in the checkpoint it would restart the average at the
  // checkpoint's trained weights, and end elsewhere.
  Build(yaml);
  TrainableEstimator& resumed = Trainable("a");
  resumed.BeginTraining(1, 3e-3);  // as train_estimator resumes: the optimiser, then its state
  resumed.LoadCheckpoint(dir_ / "c.bin");
  StepOnSquares(resumed, rest, 5);
  resumed.SaveWeights(dir_ / "resumed.bin");
  const auto x = Arrays(dir_ / "uninterrupted.bin"), y = Arrays(dir_ / "resumed.bin");
  ASSERT_EQ(x.size(), y.size());
  for (size_t i = 0; i < x.size(); ++i) EXPECT_EQ(x[i], y[i]) << "array " << i;
}

// `subcells: 2`: a 10x10 heat map summed into the 5x5 grid. The probabilities are a distribution,
// the point is near the square, and the exported model (a 1x1x10x10 heat map) gives the same
// estimates through onnx_estimator's heatmap adapter, which sums the cells on its own.
TEST_F(ImitationCnnTest, SubcellsSumAFinerHeatMapIntoTheGrid) {
  Build("  cnn: {interface: estimator, plugin: imitation_cnn, params: {input: 32, subcells: 2, label_sigma: 0.7}}\n");
  auto& cnn = Estimator("cnn");
  EXPECT_EQ(cnn.grid(), 5);
  std::mt19937_64 rng(3);
  TrainOnSquares(Trainable("cnn"), rng, 100);
  const std::string params = dynamic_cast<ExportableEstimator&>(cnn).ExportOnnx(dir_ / "model.onnx");
  EXPECT_EQ(params, "{width: 32, height: 32, channels: rgb, normalize: per_image, output: heatmap, grid: 5}");
  const std::unique_ptr<ComponentSet> trained = std::move(components_);
  Build("  onnx: {interface: estimator, plugin: onnx_estimator, params: " + params.substr(0, params.size() - 1) +
        ", model: model.onnx}}\n");
  auto& onnx = Estimator("onnx");
  std::uniform_int_distribution<int> pos(0, 27);
  double error = 0;
  const int frames = 20;
  for (int i = 0; i < frames; ++i) {
    const int x = pos(rng), y = pos(rng);
    Frame frame;
    frame.image = SquareFrame(32, 32, x, y);
    Estimate a, b;
    ASSERT_TRUE(cnn.Locate(frame, a).ok());
    ASSERT_TRUE(onnx.Locate(frame, b).ok());
    ASSERT_EQ(a.probs.size(), 25u);
    double sum = 0;
    for (size_t c = 0; c < a.probs.size(); ++c) {
      sum += a.probs[c];
      ASSERT_NEAR(a.probs[c], b.probs[c], 2e-5) << "frame " << i << " cell " << c;
    }
    EXPECT_NEAR(sum, 1.0, 1e-5);
    EXPECT_EQ(a.cell, b.cell);
    EXPECT_NEAR(a.point.u, b.point.u, 1e-5);
    EXPECT_NEAR(a.point.v, b.point.v, 1e-5);
    error += std::hypot(a.point.u - (x + 2) / 32.0, a.point.v - (y + 2) / 32.0) * 5 / frames;
  }
  RecordProperty("mean_error_cells", std::to_string(error));
  EXPECT_LT(error, 0.6) << "mean distance from the square, in cells: the heat map has not learnt where it is";
}

// `point_loss: w` adds w times the expected point's L1 error (u and v, in grid cells) to the
// loss: from the same weights, on the same batch, the two losses differ by w times the error of
// the points Locate gives for those frames, and the point loss changes the step.
TEST_F(ImitationCnnTest, ThePointLossAddsTheExpectedPointsError) {
  std::vector<cv::Mat> images;
  std::vector<ImagePoint> points;
  std::vector<int> cells;
  for (int i = 0; i < 8; ++i) {
    cv::theRNG().state = 40 + i;
    images.push_back(SquareFrame(32, 32, 3 * i, 25 - 3 * i));
    points.push_back({(3 * i + 2) / 32.0, (27 - 3 * i) / 32.0});
    cells.push_back(CellOf(points.back().u, points.back().v, 5));
  }
  Build("  plain: {interface: estimator, plugin: imitation_cnn, params: {input: 32, subcells: 2}}\n"
        "  with: {interface: estimator, plugin: imitation_cnn, params: {input: 32, subcells: 2, point_loss: 4}}\n"
        "  twin: {interface: estimator, plugin: imitation_cnn, params: {input: 32, subcells: 2}}\n");
  std::mt19937_64 rng(3);
  TrainOnSquares(Trainable("plain"), rng, 20);  // a start far from uniform, shared by all three
  Trainable("plain").SaveWeights(dir_ / "start.bin");
  for (const char* name : {"with", "twin"}) {
    Trainable(name).LoadWeights(dir_ / "start.bin");
    Trainable(name).BeginTraining(1, 3e-3);
  }
  double error = 0;
  for (size_t i = 0; i < images.size(); ++i) {
    Frame frame;
    frame.image = images[i];
    Estimate e;
    ASSERT_TRUE(Estimator("with").Locate(frame, e).ok());
    error += 5 * (std::abs(e.point.u - points[i].u) + std::abs(e.point.v - points[i].v)) / double(images.size());
  }
  EXPECT_GT(error, 0.05);
  const double plain = Trainable("plain").TrainBatch(images, points, cells);
  const double with = Trainable("with").TrainBatch(images, points, cells);
  EXPECT_NEAR(with - plain, 4 * error, 1e-4);
  // The step: `twin` starts where `with` does and takes the step without the point loss.
  EXPECT_NEAR(Trainable("twin").TrainBatch(images, points, cells), plain, 1e-6);
  Estimate a, b;
  Frame frame;
  frame.image = images[0];
  ASSERT_TRUE(Estimator("twin").Locate(frame, a).ok());
  ASSERT_TRUE(Estimator("with").Locate(frame, b).ok());
  EXPECT_GT(std::abs(a.point.u - b.point.u) + std::abs(a.point.v - b.point.v), 1e-6) << "the point loss moved no weight";
}

TEST_F(ImitationCnnTest, BadOptionsNameTheParameter) {
  EXPECT_THAT(BuildError("  cnn: {interface: estimator, plugin: imitation_cnn, params: {subcells: 0}}\n"),
              ::testing::HasSubstr("subcells"));
  EXPECT_THAT(BuildError("  cnn: {interface: estimator, plugin: imitation_cnn, params: {average: 1.5}}\n"),
              ::testing::HasSubstr("average"));
  EXPECT_THAT(BuildError("  cnn: {interface: estimator, plugin: imitation_cnn, params: {point_loss: -1}}\n"),
              ::testing::HasSubstr("point_loss"));
}

}  // namespace
}  // namespace mimic
