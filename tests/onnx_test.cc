// Other ways to run a trained network: mimic::nn's ONNX exporter and onnx_estimator (OpenCV DNN)
// running what it wrote; imitation_cnn's bf16 inference.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <mimic/files.h>
#include <mimic/nn/bf16.h>
#include <mimic/nn/kernels.h>
#include <mimic/nn/network.h>
#include <mimic/nn/onnx.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <random>

#include "estimators.h"

namespace mimic {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class OnnxTest : public test::EstimatorsTest {
 protected:
  OnnxTest() : EstimatorsTest("mimic_onnx") {}
};

// The trained imitation CNN, exported, gives the same estimates through OpenCV DNN: the same
// preprocessing, the same weights, the same output, on frames of other sizes too.
TEST_F(OnnxTest, AnExportedImitationCnnGivesTheSameEstimatesThroughOpenCvDnn) {
  Build("  cnn: {interface: estimator, plugin: imitation_cnn, params: {input: 32}}\n");
  auto& cnn = Estimator("cnn");
  auto* trainable = dynamic_cast<TrainableEstimator*>(&cnn);
  auto* exportable = dynamic_cast<ExportableEstimator*>(&cnn);
  ASSERT_NE(trainable, nullptr);
  ASSERT_NE(exportable, nullptr);
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> pos(0, 27);
  TrainOnSquares(*trainable, rng, 60);
  const std::string params = exportable->ExportOnnx(dir_ / "model.onnx");
  EXPECT_EQ(
      params,
      "{width: 32, height: 32, channels: rgb, normalize: per_image, output: logits, grid: 5}");
  ASSERT_TRUE(fs::exists(dir_ / "model.onnx"));

  // onnx_estimator reads the model when it is built: a second component set, the trained CNN
  // kept alive in the first.
  const std::unique_ptr<ComponentSet> trained = std::move(components_);
  Build("  onnx: {interface: estimator, plugin: onnx_estimator, params: " +
        params.substr(0, params.size() - 1) + ", model: model.onnx}}\n");
  auto& onnx = Estimator("onnx");
  EXPECT_EQ(onnx.grid(), 5);

  double spread = 0;
  for (int i = 0; i < 12; ++i) {
    const int w = i % 3 == 0 ? 32 : 48 + 8 * i,
              h = i % 3 == 0 ? 32 : 40 + 4 * i;  // resized inside both
    Frame frame;
    frame.image = SquareFrame(w, h, pos(rng) * w / 32, pos(rng) * h / 32);
    Estimate a, b;
    ASSERT_TRUE(cnn.Locate(frame, a).ok());
    ASSERT_TRUE(onnx.Locate(frame, b).ok());
    ASSERT_EQ(a.probs.size(), b.probs.size());
    for (size_t c = 0; c < a.probs.size(); ++c)
      ASSERT_NEAR(a.probs[c], b.probs[c], 2e-5) << "frame " << i << " cell " << c;
    EXPECT_EQ(a.cell, b.cell);
    EXPECT_NEAR(a.point.u, b.point.u, 1e-5);
    EXPECT_NEAR(a.point.v, b.point.v, 1e-5);
    spread = std::max(spread, double(*std::max_element(a.probs.begin(), a.probs.end()) -
                                     *std::min_element(a.probs.begin(), a.probs.end())));
  }
  EXPECT_GT(spread, 0.2)
      << "the outputs compared are nearly uniform: the comparison would prove little";
}

// `inference: bf16` gives what fp32 gives, to bf16's precision, and runs the weights as they are
// after training (it refreshes its copy): trained in bf16 mode, compared with an fp32 CNN that
// loads the same weights.
TEST_F(OnnxTest, ImitationCnnInBf16GivesTheCellsOfFp32) {
  if (!nn::Bf16Available()) GTEST_SKIP() << "this CPU has no AVX512_BF16";
  Build("  fast: {interface: estimator, plugin: imitation_cnn, params: {input: 32, inference: bf16}}\n"
        "  exact: {interface: estimator, plugin: imitation_cnn, params: {input: 32}}\n");
  auto& fast = Estimator("fast");
  auto& exact = Estimator("exact");
  std::mt19937_64 rng(3);
  Frame frame;
  frame.image = SquareFrame(32, 32, 3, 3);
  Estimate untrained;
  ASSERT_TRUE(fast.Locate(frame, untrained).ok());  // sized and packed before training
  TrainOnSquares(dynamic_cast<TrainableEstimator&>(fast), rng);
  dynamic_cast<TrainableEstimator&>(fast).SaveWeights(dir_ / "w.bin");
  dynamic_cast<TrainableEstimator&>(exact).LoadWeights(dir_ / "w.bin");
  std::uniform_int_distribution<int> pos(0, 27);
  double spread = 0, worst = 0;
  for (int i = 0; i < 16; ++i) {
    frame.image = SquareFrame(32, 32, pos(rng), pos(rng));
    Estimate a, b;
    ASSERT_TRUE(fast.Locate(frame, a).ok());
    ASSERT_TRUE(exact.Locate(frame, b).ok());
    for (size_t c = 0; c < a.probs.size(); ++c) worst = std::max(worst, double(std::abs(a.probs[c] - b.probs[c])));
    std::vector<float> sorted = b.probs;
    std::sort(sorted.rbegin(), sorted.rend());
    if (sorted[0] - sorted[1] > 0.05) {
      EXPECT_EQ(a.cell, b.cell) << "frame " << i;
    }
    spread = std::max(spread, double(sorted[0] - sorted.back()));
  }
  EXPECT_LT(worst, 0.02);
  EXPECT_GT(spread, 0.2) << "the outputs compared are nearly uniform: the comparison would prove little";
}

// `training: auto` trains in bf16 where the kernels run on AMX tiles and in fp32 elsewhere: the
// same weights, bit for bit, as the one it stands for (and bf16's differ from fp32's).
TEST_F(OnnxTest, ImitationCnnTrainingAutoIsBf16OnAmxAndFp32Elsewhere) {
  const bool amx = nn::ActiveKernels() == nn::Kernels::kAmx;
  std::map<std::string, std::string> weights;
  for (const std::string training : {"fp32", "auto", "bf16"}) {
    if (!amx && training == "bf16") continue;  // no AMX: bf16 may not even run here
    // One name for all three: the same component seed, so the same initial weights.
    Build("  cnn: {interface: estimator, plugin: imitation_cnn, params: {input: 32, threads: 1, training: " + training + "}}\n");
    auto& t = dynamic_cast<TrainableEstimator&>(Estimator("cnn"));
    std::mt19937_64 rng(5);
    TrainOnSquares(t, rng, 6);
    t.SaveWeights(dir_ / (training + ".bin"));
    weights[training] = ReadFile(dir_ / (training + ".bin"));
  }
  EXPECT_TRUE(weights["auto"] == weights[amx ? "bf16" : "fp32"]) << "auto trained as " << (amx ? "bf16" : "fp32") << " would";
  if (amx) {
    EXPECT_FALSE(weights["bf16"] == weights["fp32"]) << "bf16 should round";
  }
}

// A heat-map model (one 1x1 convolution that scores red) through the heatmap adapter: the
// point is the map's expected position, the cell where the red square is.
TEST_F(OnnxTest, TheHeatmapAdapterFindsTheHotSpot) {
  nn::Network net;
  net.Add<nn::Conv2d>(3, 1, 1, 1, 0);
  net.Build({3, 64, 64});
  net.Initialize(1);
  auto* w = net.Parameters()[0];
  w->value << 12.0f, -6.0f, -6.0f;  // R - (G + B) / 2, channels in the model's order (rgb)
  nn::OnnxExportOptions o;
  o.output_name = "heat";
  nn::ExportOnnx(net, dir_ / "heat.onnx", o);
  Build(
      "  heat: {interface: estimator, plugin: onnx_estimator, params: {model: heat.onnx, output: "
      "heatmap, "
      "normalize: fixed, scale: 0.00392156862745098}}\n");
  Frame frame;
  frame.image = cv::Mat(64, 64, CV_8UC3, cv::Scalar(20, 20, 20));
  cv::rectangle(frame.image, cv::Rect(40, 16, 8, 8), cv::Scalar(0, 0, 255), cv::FILLED);  // BGR red
  Estimate e;
  ASSERT_TRUE(Estimator("heat").Locate(frame, e).ok());
  EXPECT_EQ(e.cell, 1 * 5 + 3);
  EXPECT_NEAR(e.point.u, 44.0 / 64, 0.01);
  EXPECT_NEAR(e.point.v, 20.0 / 64, 0.01);
  EXPECT_GT(e.confidence, 0.95);
}

TEST_F(OnnxTest, BadModelsAndMismatchedParametersAreClearErrors) {
  EXPECT_THAT(
      BuildError(
          "  e: {interface: estimator, plugin: onnx_estimator, params: {model: none.onnx}}\n"),
      HasSubstr("none.onnx): parameter 'model': " + (dir_ / "none.onnx").string() + " does not exist"));
  WriteFileAtomic(dir_ / "junk.onnx", "this is not a protobuf");
  EXPECT_THAT(
      BuildError(
          "  e: {interface: estimator, plugin: onnx_estimator, params: {model: junk.onnx}}\n"),
      HasSubstr("junk.onnx): OpenCV DNN cannot read the model"));
  nn::Network net;
  net.Add<nn::Conv2d>(3, 1, 1, 1, 0);
  net.Build({3, 64, 64});
  net.Initialize(1);
  nn::ExportOnnx(net, dir_ / "heat.onnx");
  EXPECT_THAT(
      BuildError(
          "  e: {interface: estimator, plugin: onnx_estimator, params: {model: heat.onnx}}\n"),
      HasSubstr("output: logits needs grid*grid = 25 values, the model gives 1x1x64x64 (set grid, "
                "or output: heatmap)"));
  EXPECT_THAT(
      BuildError("  e: {interface: estimator, plugin: onnx_estimator, params: {model: heat.onnx, "
                 "output: heatmap, "
                 "output_name: probs}}\n"),
      HasSubstr("parameter 'output_name': the model has no output 'probs' (it has: logits)"));
  EXPECT_THAT(BuildError("  e: {interface: estimator, plugin: onnx_estimator, params: {model: "
                         "heat.onnx, output: heatmap, "
                         "normalize: sometimes}}\n"),
              HasSubstr("sometimes"));
}

// The exporter writes standard ONNX: the bytes begin with ir_version 7 and name their producer;
// a layer without an ONNX form is refused by name.
TEST(OnnxExport, WritesAModelProtoAndRefusesUnknownLayers) {
  nn::Network net;
  net.Add<nn::Linear>(4, 3);
  net.Add<nn::Tanh>();
  net.Build({4, 1, 1});
  net.Initialize(1);
  const std::string bytes = nn::OnnxModelBytes(net);
  ASSERT_GT(bytes.size(), 48u);
  EXPECT_EQ(bytes.substr(0, 2), std::string("\x08\x07", 2));  // field 1 (varint) = 7
  EXPECT_THAT(bytes, HasSubstr("mimic"));
  EXPECT_THAT(bytes, HasSubstr("Gemm"));
  EXPECT_THAT(bytes, HasSubstr("Tanh"));
  nn::Network empty;
  EXPECT_THROW(nn::OnnxModelBytes(empty), Error);
  nn::OnnxExportOptions reshaped;
  reshaped.output_shape = {1, 1, 2, 2};  // 4 values; the network gives 3
  try {
    nn::OnnxModelBytes(net, reshaped);
    ADD_FAILURE() << "an output_shape of the wrong size was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("output_shape holds 4 values, the network gives 3"));
  }
  reshaped.output_shape = {1, 1, 3};
  EXPECT_THAT(nn::OnnxModelBytes(net, reshaped), HasSubstr("Reshape"));
}

}  // namespace
}  // namespace mimic
