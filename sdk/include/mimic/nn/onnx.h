// ONNX export of a mimic::nn::Network: the same network, run by any ONNX runtime (OpenCV DNN,
// ONNX Runtime, TensorRT ...). Standard operators only (opset 13): Conv, Relu, Tanh, MaxPool,
// Flatten, Gemm, and optionally Softmax and Reshape. The input is NCHW float with a batch of 1, channels in
// the network's own order; whatever preprocessing the network expects (the imitation CNN:
// RGB, each image standardised) is the caller's to state in `doc` and `metadata`.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "mimic/nn/network.h"

namespace mimic::nn {

struct OnnxExportOptions {
  std::string input_name = "image";
  std::string output_name = "logits";
  bool softmax = false;  // append a Softmax over the outputs (its output is output_name)
  // Non-empty: the output reshaped to these dimensions (a Reshape), e.g. {1, 1, 20, 20} for a
  // heat map of 400 outputs. It must hold as many values as the network's output.
  std::vector<int64_t> output_shape;
  std::string graph_name = "mimic";
  std::string doc;  // the model's doc_string: how to feed it, what comes out
  std::vector<std::pair<std::string, std::string>> metadata;  // metadata_props
};

// Writes `net` to `path` atomically. Throws mimic::Error for a layer ONNX export does not know
// or a network that was never built.
void ExportOnnx(const Network& net, const std::filesystem::path& path,
                const OnnxExportOptions& options = {});

// The bytes ExportOnnx writes (for tests and in-memory use).
std::string OnnxModelBytes(const Network& net, const OnnxExportOptions& options = {});

}  // namespace mimic::nn
