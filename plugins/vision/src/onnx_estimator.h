// onnx_estimator: any ONNX model as the position estimator, run by OpenCV DNN. The model takes
// one NCHW float image (input size, channel order and normalisation are parameters) and gives
// either grid logits, grid probabilities or a heat map over the image; an output adapter turns
// that into an Estimate. The imitation CNN exports itself to ONNX (train_estimator writes
// model.onnx), so a trained CNN runs here unchanged.
#pragma once

#include <mimic/position_estimator.h>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <string>
#include <vector>

namespace mimic::vision {

class OnnxEstimator : public PositionEstimator {
 public:
  explicit OnnxEstimator(const ComponentContext& context);
  static ParamSchema Schema();

  int grid() const override { return grid_; }
  // logits: softmax over the grid's cells; probs: taken as they are (renormalised); heatmap:
  // a softmax over the map's pixels, summed per cell, and point = the map's expected position.
  Status Locate(const Frame& frame, Estimate& out) override;

 private:
  enum class Output { kLogits, kProbs, kHeatmap };
  // Fills blob_ (1 x 3 x height x width) from a BGR frame.
  void Preprocess(const cv::Mat& image);
  // Runs the net on blob_: its output, flat, into values_ and its shape into shape_.
  Status Infer();

  std::string where_;  // "component 'x' (onnx_estimator, model.onnx)"
  int grid_, width_, height_;
  bool swap_rb_, per_image_;
  double scale_;
  std::vector<double> mean_, std_;
  Output output_;
  std::string output_name_;
  cv::dnn::Net net_;
  int map_h_ = 0, map_w_ = 0;  // heat map size, from the dry run
  // Workspace.
  cv::Mat resized_, floats_, blob_, result_;
  std::vector<float> values_;
  std::vector<int> shape_;
};

}  // namespace mimic::vision
