#include "onnx_estimator.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include <mimic/files.h>

namespace mimic::vision {

ParamSchema OnnxEstimator::Schema() {
  ParamSchema s;
  s.Path("model", "the ONNX file (e.g. model.onnx from train_estimator)");
  s.Int("grid", 5, "cells per side of the position grid").Range(1, 64);
  s.Int("width", 64, "the model's input width: frames are resized to it (area interpolation)")
      .Range(1, 4096)
      .Unit("px");
  s.Int("height", 64, "the model's input height").Range(1, 4096).Unit("px");
  s.String("channels", "rgb", "channel order the model takes").Choices({"rgb", "bgr"});
  s.String(
       "normalize", "per_image",
       "per_image: x/255, minus the image's mean, over its standard deviation (as imitation_cnn); "
       "fixed: (x * scale - mean[c]) / std[c]")
      .Choices({"per_image", "fixed"});
  s.Double("scale", 1.0 / 255.0,
           "fixed normalisation: pixel values (0-255) are multiplied by it first")
      .Range(0, 1e6);
  s.DoubleList("mean", {0.0, 0.0, 0.0},
               "fixed normalisation: per channel, in the model's channel order")
      .Size(3);
  s.DoubleList("std", {1.0, 1.0, 1.0}, "fixed normalisation: per channel")
      .Size(3)
      .Range(1e-12, 1e12);
  s.String(
       "output", "logits",
       "what the model gives: logits (grid*grid values, softmax applied here), probs (grid*grid "
       "probabilities), heatmap (one score per pixel of a map over the image, any size)")
      .Choices({"logits", "probs", "heatmap"});
  s.String("output_name", "", "the model output to read; empty: its first output");
  return s;
}

OnnxEstimator::OnnxEstimator(const ComponentContext& ctx) {
  const Params& p = ctx.params();
  const std::filesystem::path model = p.GetPath("model");
  where_ = "component '" + ctx.name() + "' (onnx_estimator, " + model.string() + ")";
  grid_ = static_cast<int>(p.GetInt("grid"));
  width_ = static_cast<int>(p.GetInt("width"));
  height_ = static_cast<int>(p.GetInt("height"));
  swap_rb_ = p.GetString("channels") == "rgb";
  per_image_ = p.GetString("normalize") == "per_image";
  scale_ = p.GetDouble("scale");
  mean_ = p.GetDoubles("mean");
  std_ = p.GetDoubles("std");
  const std::string& output = p.GetString("output");
  output_ = output == "logits"  ? Output::kLogits
            : output == "probs" ? Output::kProbs
                                : Output::kHeatmap;
  output_name_ = p.GetString("output_name");
  if (const std::string why = WhyNotAFile(model); !why.empty()) {
    throw Error(where_ + ": parameter 'model': " + model.string() + " " + why);
  }
  try {
    net_ = cv::dnn::readNetFromONNX(model.string());
  } catch (const cv::Exception& e) {
    throw Error(where_ + ": OpenCV DNN cannot read the model: " + e.msg);
  }
  if (net_.empty()) throw Error(where_ + ": OpenCV DNN read no layers from the model");
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  if (!output_name_.empty()) {
    const auto names = net_.getUnconnectedOutLayersNames();
    if (std::find(names.begin(), names.end(), output_name_) == names.end()) {
      std::string all;
      for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
      throw Error(where_ + ": parameter 'output_name': the model has no output '" + output_name_ +
                  "' (it has: " + all + ")");
    }
  }
  // A dry run on a grey frame: the model must take this input and give what `output` says.
  const cv::Mat grey(height_, width_, CV_8UC3, cv::Scalar(128, 128, 128));
  Preprocess(grey);
  const Status st = Infer();
  if (!st.ok())
    throw Error(where_ + ": " + st.message() + " (check width, height and the model's input)");
  std::string dims;
  for (int d : shape_) dims += (dims.empty() ? "" : "x") + std::to_string(d);
  if (output_ == Output::kHeatmap) {
    int spare = 1;
    for (size_t i = 0; i + 2 < shape_.size(); ++i) spare *= shape_[i];
    if (shape_.size() < 2 || spare != 1) {
      throw Error(where_ + ": output: heatmap needs one map ([1,]1xHxW), the model gives " + dims);
    }
    map_h_ = shape_[shape_.size() - 2];
    map_w_ = shape_.back();
  } else if (static_cast<int>(values_.size()) != grid_ * grid_) {
    throw Error(where_ + ": output: " + output +
                " needs grid*grid = " + std::to_string(grid_ * grid_) +
                " values, the model gives " + dims + " (set grid, or output: heatmap)");
  }
}

void OnnxEstimator::Preprocess(const cv::Mat& image) {
  if (image.cols == width_ && image.rows == height_) {
    resized_ = image;
  } else {
    cv::resize(image, resized_, cv::Size(width_, height_), 0, 0, cv::INTER_AREA);
  }
  resized_.convertTo(floats_, CV_32FC3, per_image_ ? 1.0 / 255.0 : scale_);
  float m[3], inv[3];
  if (per_image_) {  // exactly imitation_cnn's standardisation
    cv::Scalar mean, stddev;
    cv::meanStdDev(floats_.reshape(1), mean, stddev);
    const float s = 1.0f / std::max(float(stddev[0]), 1.0f / std::sqrt(float(floats_.total() * 3)));
    for (int c = 0; c < 3; ++c) m[c] = float(mean[0]), inv[c] = s;
  } else {
    for (int c = 0; c < 3; ++c) m[c] = float(mean_[c]), inv[c] = float(1.0 / std_[c]);
  }
  const int size[] = {1, 3, height_, width_};
  blob_.create(4, size, CV_32F);
  float* planes[3];
  for (int c = 0; c < 3; ++c) planes[c] = blob_.ptr<float>(0, c);
  for (int y = 0; y < height_; ++y) {
    const cv::Vec3f* row = floats_.ptr<cv::Vec3f>(y);
    for (int x = 0; x < width_; ++x) {
      for (int c = 0; c < 3; ++c) {
        const int from = swap_rb_ ? 2 - c : c;  // OpenCV frames are BGR
        planes[c][y * width_ + x] = (row[x][from] - m[c]) * inv[c];
      }
    }
  }
}

Status OnnxEstimator::Infer() {
  try {
    net_.setInput(blob_);
    result_ = output_name_.empty() ? net_.forward() : net_.forward(output_name_);
  } catch (const cv::Exception& e) {
    return Status::Failure("OpenCV DNN failed to run the model: " + e.msg);
  }
  shape_.assign(result_.size.p, result_.size.p + result_.dims);
  const cv::Mat flat = result_.isContinuous() ? result_ : result_.clone();
  values_.assign(flat.ptr<float>(), flat.ptr<float>() + flat.total());
  return Status::Ok();
}

Status OnnxEstimator::Locate(const Frame& frame, Estimate& out) {
  if (frame.image.empty() || frame.image.type() != CV_8UC3) {
    return Status::Failure("onnx_estimator needs an 8-bit BGR image");
  }
  Preprocess(frame.image);
  if (Status st = Infer(); !st.ok()) return st;
  for (float v : values_) {
    if (!std::isfinite(v))
      return Status::Failure("onnx_estimator: the model's output is not finite");
  }
  out.grid = grid_;
  out.probs.assign(size_t(grid_) * grid_, 0.0f);
  if (output_ == Output::kProbs) {
    for (size_t i = 0; i < out.probs.size(); ++i) out.probs[i] = std::max(0.0f, values_[i]);
    float sum = 0;
    for (float v : out.probs) sum += v;
    if (!(sum > 0))
      return Status::Failure("onnx_estimator: the model's probabilities sum to " +
                             std::to_string(sum));
    CompleteEstimate(out);
    return Status::Ok();
  }
  // Softmax over the outputs (cells, or the heat map's pixels).
  const float top = *std::max_element(values_.begin(), values_.end());
  double sum = 0;
  for (float& v : values_) sum += (v = std::exp(v - top));
  if (output_ == Output::kLogits) {
    for (size_t i = 0; i < out.probs.size(); ++i) out.probs[i] = float(values_[i] / sum);
    CompleteEstimate(out);
    return Status::Ok();
  }
  for (float& v : values_) v = float(v / sum);
  EstimateFromMap(values_.data(), map_h_, map_w_, grid_, out);
  return Status::Ok();
}

}  // namespace mimic::vision
