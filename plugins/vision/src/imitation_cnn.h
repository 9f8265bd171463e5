// imitation_cnn: the paper's position estimator. A CNN of 3 convolutions, 2 max-pools and 2
// fully connected layers maps a frame to a softmax over a grid x grid lattice of image cells
// (5 x 5 in the paper): where the hand, or the robot's gripper, is. One network for both.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <mimic/nn/bf16.h>
#include <mimic/nn/inference.h>
#include <mimic/nn/network.h>
#include <mimic/nn/train.h>
#include <mimic/position_estimator.h>

namespace mimic::vision {

// What training a network needs, in bytes (an estimate, checked before anything is allocated:
// a network that cannot fit is refused by name instead of ending in std::bad_alloc).
struct TrainingMemory {
  double parameters = 0;  // weights and biases
  double weights = 0;     // weights, gradients, Adam's moments (twice with `average`)
  double per_frame = 0;   // activations and their gradients, for one frame of a batch
  double workspace = 0;   // the convolutions' im2col blocks, all threads
  int64_t batch = 1;
  double total = 0;       // weights + batch * per_frame + workspace
  TrainingMemory For(int64_t frames) const;  // the same network, another batch
  // "a network of these sizes ... needs about X GiB ..., more than this machine's M GiB" (`limited`:
  // "the M GiB this process may use (ulimit -v)")
  std::string Describe(double memory, bool limited) const;
};

class ImitationCnn : public PositionEstimator, public TrainableEstimator, public ExportableEstimator {
 public:
  explicit ImitationCnn(const ComponentContext& context);
  static ParamSchema Schema();
  // Before anything is built (`mimic check`): the memory a network of these sizes needs against
  // the machine's, and the weights file.
  static std::vector<ParamProblem> Preflight(const Params& params);
  // The memory training a network of these parameters needs for `batch` frames on `threads`.
  static TrainingMemory EstimateTrainingMemory(const Params& params, int64_t batch, int threads);

  int grid() const override { return grid_; }
  // Estimate.probs: the softmax; point: soft-argmax over cell centres; confidence: max prob.
  Status Locate(const Frame& frame, Estimate& out) override;

  void BeginTraining(uint64_t seed, double learning_rate) override;
  double TrainBatch(const std::vector<cv::Mat>& images, const std::vector<ImagePoint>& points,
                    const std::vector<int>& cells) override;
  void SetLearningRate(double learning_rate) override;
  void SaveWeights(const std::filesystem::path& path) const override;
  void LoadWeights(const std::filesystem::path& path) override;
  void SaveCheckpoint(const std::filesystem::path& path) const override;
  void LoadCheckpoint(const std::filesystem::path& path) override;
  void PrepareCheckpoint() override;
  std::string ExportOnnx(const std::filesystem::path& path) const override;


 private:
  // Resizes an image to the input size and writes it, standardised (zero mean, unit standard
  // deviation over the image), as sample `index` of `batch`.
  void Preprocess(const cv::Mat& image, int index, nn::Tensor& batch);
  // Under mpirun: the gradients (and `loss`, this rank's share of it) summed over the ranks; then
  // Step. Returns the loss of the global batch.
  double SumAndStep(double loss);
  // The optimiser step of TrainBatch once the gradients are summed over the job; returns `loss`.
  double Step(double loss);

  // The network Locate, SaveWeights and ExportOnnx use: the average of the weights when
  // `average` is on, else the trained weights themselves.
  nn::Network& inference() { return average_ ? *average_ : *net_; }
  const nn::Network& inference() const { return average_ ? *average_ : *net_; }

  int grid_, input_;
  double weight_decay_;
  double average_decay_;  // 0: no averaged copy
  double label_sigma_;  // output cells; 0: one-hot targets
  double point_loss_;   // weight of the expected point's L1 error; 0: off
  int subcells_;        // outputs per grid cell along each side
  int outputs_;         // grid_ * subcells_: the output lattice's side
  std::vector<int> fine_cells_;
  std::unique_ptr<nn::Network> net_;
  // `average`: an exponential moving average of net_'s weights (Polyak averaging), updated after
  // every step; what validation sees and what is saved.
  std::unique_ptr<nn::Network> average_;
  std::unique_ptr<nn::Adam> adam_;
  // Adam's step under mpirun: each rank steps its shard of the large weights (ZeRO stage 1); with
  // one rank Adam itself.
  std::unique_ptr<nn::ShardedAdam> sharded_;
  const Collective* job_;     // the ranks of an MPI job train one network together
  // What Locate runs: the network planned for one frame (mimic/nn/inference.h) in fp32 or, with
  // `inference: bf16`, bf16; refreshed when the weights have changed.
  std::unique_ptr<nn::Inference> fast_;
  bool stale_ = false;
  TrainingMemory memory_;    // for a batch of one; TrainBatch checks each larger batch first
  int checked_batch_ = 0;
  // Workspace (no allocation per Locate once sized).
  nn::Tensor one_, batch_, grad_;
  nn::Matrix probs_, grad_logits_, targets_, point_targets_, grad_point_;
  cv::Mat resized_, floats_;
};

}  // namespace mimic::vision
