// PositionEstimator: where is the hand (or the gripper) in a frame, over a grid of image cells.
#pragma once

#include <filesystem>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "mimic/component.h"
#include "mimic/status.h"
#include "mimic/types.h"

namespace mimic {

// Lifecycle: constructed -> Locate()* -> destroyed. Locate() runs in the control loop: it must
// not allocate in the steady state for a fixed image size, and returns a Status rather than
// throwing. An estimator that learns (the imitation CNN) also implements the training calls
// documented with the train_estimator stage; the others keep the defaults.
class PositionEstimator : public Component {
 public:
  static constexpr Interface kInterface = Interface::kEstimator;
  ~PositionEstimator() override;

  // The grid size of every Estimate it returns (5 in the paper).
  virtual int grid() const = 0;
  // Control loop: fill `out` for `frame`. Nothing found is not an error: out.cell = -1.
  virtual Status Locate(const Frame& frame, Estimate& out) = 0;
};

// What an estimator that learns (the imitation CNN) implements besides PositionEstimator; the
// train_estimator stage finds it with a dynamic_cast. The stage owns the loop (data, splits,
// augmentation, epochs, early stop, checkpoints); the estimator owns its model and optimiser.
// All calls are set-up calls: they throw mimic::Error.
class TrainableEstimator {
 public:
  virtual ~TrainableEstimator();

  // Starts (or restarts) training: fresh optimiser state, seeded.
  virtual void BeginTraining(uint64_t seed, double learning_rate) = 0;
  // One optimisation step on a batch of images (CV_8UC3, any size: the estimator resizes) with
  // their labelled positions (and the cells they fall in); returns the batch's mean loss.
  // Throws if the loss is not finite.
  virtual double TrainBatch(const std::vector<cv::Mat>& images, const std::vector<ImagePoint>& points,
                            const std::vector<int>& cells) = 0;
  virtual void SetLearningRate(double learning_rate) = 0;

  // The weights alone (what `weights:` loads at start), and everything needed to resume
  // (weights and optimiser state). Written atomically.
  virtual void SaveWeights(const std::filesystem::path& path) const = 0;
  virtual void LoadWeights(const std::filesystem::path& path) = 0;
  virtual void SaveCheckpoint(const std::filesystem::path& path) const = 0;
  virtual void LoadCheckpoint(const std::filesystem::path& path) = 0;
  // Under mpirun, called on every rank of the job before rank 0 alone calls SaveCheckpoint (a
  // collective call): an estimator whose optimiser state is sharded over the ranks (imitation_cnn:
  // ZeRO stage 1) gathers it here, so that rank 0's checkpoint holds all of it.
  virtual void PrepareCheckpoint() {}
};

// What an estimator whose model other runtimes can run implements (imitation_cnn: ONNX); the
// train_estimator stage finds it with a dynamic_cast and writes model.onnx beside weights.bin.
class ExportableEstimator {
 public:
  virtual ~ExportableEstimator();
  // Writes the model (with its current weights) as ONNX to `path`, atomically, and returns the
  // onnx_estimator parameters that run it as this estimator runs it (input size, channel order,
  // normalisation, output), as a YAML flow map without the model path, e.g.
  // "{width: 64, height: 64, channels: rgb, normalize: per_image, output: logits, grid: 5}".
  // Throws mimic::Error.
  virtual std::string ExportOnnx(const std::filesystem::path& path) const = 0;
};

}  // namespace mimic
