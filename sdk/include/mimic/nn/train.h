// Losses and the Adam optimiser of mimic::nn.
#pragma once

#include "mimic/collective.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "mimic/nn/layers.h"

namespace mimic::nn {

// Row-wise softmax of n x k logits.
void Softmax(const Matrix& logits, Matrix& probs);

// Mean over the batch of -log softmax(logits)[label]; `grad` (if not null) gets d loss / d logits.
// Labels must lie in [0, k).
double SoftmaxCrossEntropy(const Matrix& logits, const std::vector<int>& labels, Matrix* grad);

// The same with a target distribution per row (each row of `targets` sums to 1): mean over the
// batch of -sum_k targets_k log softmax(logits)_k.
double SoftmaxCrossEntropy(const Matrix& logits, const Matrix& targets, Matrix* grad);

// The expected position of softmax heat maps (integral regression): each row of `logits` is a
// side x side map, row-major from the top left, over a square of size `span` (cell j's centre is
// ((j % side + 0.5), (j / side + 0.5)) * span / side). Mean over the batch of |E_u - u*| + |E_v - v*|,
// E = sum_j softmax_j centre_j, for the targets' rows (u*, v*) in [0, span]; `grad` gets
// d loss / d logits (zero where a coordinate is exact).
double HeatmapPointL1(const Matrix& logits, int side, double span, const Matrix& targets, Matrix* grad);

// Mean over all elements of (pred - target)^2; `grad` gets d loss / d pred.
double MeanSquaredError(const Matrix& pred, const Matrix& target, Matrix* grad);

struct AdamOptions {
  double learning_rate = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
  double weight_decay = 0.0;  // L2, added to the gradient
  // Threads a large parameter's update is shared among (elementwise: the same result for any
  // count); a network's, Network::SetThreads.
  int threads = 1;
};

// Adam (Kingma & Ba), with bias correction.
class Adam {
 public:
  Adam(std::vector<Parameter*> parameters, AdamOptions options);
  // One step of every parameter (one fused pass over each: weight decay, moments, bias
  // correction and update; the gradients are only read).
  void Step();
  // One step of elements [first, second) of each parameter (one range per parameter, in order;
  // empty ranges allowed): the others and their moments are left as they are. The step count
  // advances once. What a rank of a sharded optimiser steps (ShardedAdam). Throws mimic::Error
  // on a range outside its parameter.
  void Step(const std::vector<std::pair<int64_t, int64_t>>& ranges);
  void set_learning_rate(double lr) { options_.learning_rate = lr; }
  const AdamOptions& options() const { return options_; }
  int64_t steps() const { return t_; }

  // The optimiser's state (moments and step count) as named arrays, for checkpoints. Sharded
  // over the ranks (ShardedAdam), a rank's moments are whole only after ShardedAdam::GatherState.
  std::vector<std::pair<std::string, const Matrix*>> State() const;
  void SetState(int64_t steps, const std::vector<std::pair<std::string, Matrix>>& state);

 private:
  friend class ShardedAdam;
  std::vector<Parameter*> params_;
  AdamOptions options_;
  std::vector<Matrix> m_, v_;
  int64_t t_ = 0;
};

// Data-parallel training over the ranks of a job (mimic/collective.h), as OpenAI Baselines'
// MpiAdam and PyTorch's DDP: parameters start the same on every rank (BroadcastParameters from
// rank 0), each rank's gradients are summed with the others' in one flat buffer per step
// (SumGradients), every rank takes the same optimiser step, and the weights are compared now and
// then (HashParameters + Collective::SameOnEveryRank). With one rank all three do nothing.
class GradientSum {
 public:
  // Replaces each parameter's gradient by sum over ranks of (weight_r * grad_r) / sum of
  // weight_r, and each of `extras` (e.g. the loss) likewise: with weight = this rank's samples
  // and per-rank mean gradients, the mean gradient over the whole global batch, whatever the
  // split. A rank may bring weight 0 (no samples: its gradients are ignored). Returns the sum of
  // the weights over the ranks; throws mimic::Error if it is 0.
  double Sum(const Collective& job, const std::vector<Parameter*>& params, double weight,
             std::vector<double*> extras = {});

 private:
  std::vector<float> buffer_;
};
// Adam sharded over the ranks of a data-parallel job: ZeRO stage 1 (Rajbhandari et al., "ZeRO:
// Memory optimizations toward training trillion parameter models", 2020; PyTorch's
// ZeroRedundancyOptimizer, DeepSpeed's stage 1). Instead of an allreduce of the gradients and the
// same Adam step on every rank: a reduce-scatter of each large parameter's gradients (each rank
// ends with its 1/N shard summed, Collective::Shard), Adam on that shard alone, and an all-gather
// of the new weights. The same bytes on the wire as the allreduce, 1/N of Adam's work on each
// rank, and the same weights on every rank (the all-gather copies). Parameters smaller than
// `min_shard` (a network's biases and small kernels) are summed in one packed allreduce and
// stepped whole by every rank (Adam there is cheaper than a second message). With one rank it
// is Adam itself. Each rank holds its shards' moments up to date; GatherState before a
// checkpoint makes every rank's whole, so the checkpoint holds the whole optimiser state and can
// be resumed with any number of ranks (each takes its shards from it).
class ShardedAdam {
 public:
  ShardedAdam(const Collective& job, Adam& adam, size_t min_shard = size_t(1) << 16);
  // The gradients summed over the ranks (the callers scale each rank's by its share of the global
  // batch, so the sum is the mean): a large parameter's on this rank's shard only (the rest of
  // its gradient is left undefined), the small ones' and `extras` (e.g. the loss) whole.
  void SumGradients(std::vector<float*> extras = {});
  // Adam on this rank's shards and on the small parameters; then the shards' new weights to every
  // rank. After SumGradients, on every rank (collective).
  void Step();
  // Every rank's shards of the moments to every rank (collective): Adam::State is then whole.
  void GatherState();
  // The elements of each parameter this rank steps.
  const std::vector<std::pair<int64_t, int64_t>>& ranges() const { return ranges_; }

 private:
  const Collective& job_;
  Adam& adam_;
  std::vector<bool> sharded_;  // per parameter
  std::vector<std::pair<int64_t, int64_t>> ranges_;
};

void BroadcastParameters(const Collective& job, const std::vector<Parameter*>& params, int root = 0);
uint64_t HashParameters(const std::vector<Parameter*>& params);

}  // namespace mimic::nn
