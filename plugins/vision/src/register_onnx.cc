#include <mimic/plugin.h>

#include "onnx_estimator.h"

MIMIC_PLUGIN("mimic_onnx", "0.1.0") {
  registrar.Add<mimic::vision::OnnxEstimator>(
      "onnx_estimator",
      "any ONNX model through OpenCV DNN: grid logits, grid probabilities or a heat map",
      mimic::vision::OnnxEstimator::Schema());
}
