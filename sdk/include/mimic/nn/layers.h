// Layers of mimic::nn: Conv2d, MaxPool2d, Linear, ReLU, Tanh, Flatten. Batched forward and
// backward; parameters with their gradients; seeded He or Xavier initialisation.
#pragma once

#include <algorithm>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "mimic/nn/tensor.h"

namespace mimic::nn {

namespace dnnl_backend {
class Convolution;  // oneDNN's primitives for one Conv2d (sdk/src/nn/dnnl_backend.h)
}

// A learnable array and its gradient (accumulated by Backward, cleared by ZeroGrad).
struct Parameter {
  std::string name;
  Matrix value;
  Matrix grad;
  // Set by Network::ZeroGrad instead of writing zeros over `grad` (8.8 MB a step for the CNN):
  // the next Backward writes the gradient instead of adding to it, and clears the flag. While it
  // is set, `grad` holds stale values that count as zero: code that reads `grad` calls
  // MaterializeGrad first (Network::Parameters(), Adam, ShardedAdam and GradientSum do).
  bool grad_is_zero = false;
  // For a layer's Backward: true when the gradient must be added to `grad` (false: written);
  // clears grad_is_zero.
  bool TakeAccumulate() {
    const bool add = !grad_is_zero;
    grad_is_zero = false;
    return add;
  }
  // For code that reads `grad` (optimisers, gradient sums): writes the zeros a flag stands for.
  void MaterializeGrad() {
    if (grad_is_zero) grad.setZero();
    grad_is_zero = false;
  }
};

enum class Init { kHe, kXavier };

// The numbers a layer multiplies in its products, forward and backward. kBf16 rounds the operands
// (inputs, weights, output gradients) to bfloat16 and keeps the sums, outputs and gradients in
// fp32 (mixed precision); it needs oneDNN kernels with AVX512_BF16 or AMX (kernels.h).
enum class Precision { kFp32, kBf16 };

class Layer {
 public:
  virtual ~Layer();
  // A short description with the layer's sizes, e.g. "conv(3->16,k5,s1,p2)"; networks compare
  // these to check that a weights file fits.
  virtual std::string Describe() const = 0;
  // The output shape for `input`; throws mimic::Error if the layer cannot take it.
  virtual Shape OutputShape(const Shape& input) const = 0;
  virtual void Forward(const Tensor& in, Tensor& out) = 0;
  // Adds the parameters' gradients and, when grad_in is not null, writes d loss / d input.
  // `in` and `out` are the tensors of the matching Forward.
  virtual void Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out,
                        Tensor* grad_in) = 0;
  virtual std::vector<Parameter*> Parameters() { return {}; }
  virtual void Initialize(std::mt19937_64& rng) {}
  // Threads a batch may be shared among (Conv2d, Linear, ReLU, MaxPool2d, Flatten); 1 by default.
  virtual void SetThreads(int threads) {}
  // The precision of the layer's products (layers that have a choice: Conv2d); kFp32 by default.
  // Throws mimic::Error when this CPU or path (kernels.h) cannot run it.
  virtual void SetPrecision(Precision precision) {}
};

// 2-D convolution, square kernel, zero padding.
class Conv2d : public Layer {
 public:
  Conv2d(int in_channels, int out_channels, int kernel, int stride = 1, int padding = 0,
         Init init = Init::kHe);
  ~Conv2d() override;
  std::string Describe() const override;
  Shape OutputShape(const Shape& input) const override;
  void Forward(const Tensor& in, Tensor& out) override;
  void Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) override;
  std::vector<Parameter*> Parameters() override { return {&weight_, &bias_}; }
  void Initialize(std::mt19937_64& rng) override;
  int in_channels() const { return in_c_; }
  int out_channels() const { return out_c_; }
  int kernel() const { return k_; }
  int stride() const { return stride_; }
  int padding() const { return pad_; }
  const Matrix& weight() const { return weight_.value; }  // (in_c*k*k) x out_c
  const Matrix& bias() const { return bias_.value; }      // 1 x out_c
  // Shares a batch's samples among this many threads (OpenMP), forward and backward.
  void SetThreads(int threads) override;
  void SetPrecision(Precision precision) override;
  // Forward and Backward with the ReLU that follows (and, with `pool`, the 2x2 max-pool after
  // it) done inside, on the kernels' layout: what Network runs for such a run of layers, with
  // the same results as the separate layers. `out` and `grad_out` are the last fused layer's.
  // ForwardFused returns false, doing nothing, when this input cannot be fused (the Eigen
  // kernels; a layout the conversions do not cover; odd sizes for the pool).
  //
  // Between two such runs (conv, ReLU, pool, then conv) the activation and its gradient can stay
  // in the kernels' layout: with `defer_out` the pool's output is not written to `out` until
  // FinishFusedOutput; with `from` (the convolution whose output `in` is, deferred) the input is
  // taken from it when its layout fits (returns 2: `in` is then never read), else `from` writes
  // `in` first (1: fused; 0: not fused). In BackwardFused, `grad_from` is the next convolution that left this run's
  // output gradient in its layout (BackwardFused returned true), and with `grad_to` (the previous
  // convolution, whose output this one took) grad_in may be left so: true is returned, and
  // grad_in is not written.
  int ForwardFused(const Tensor& in, Tensor& out, bool pool, Conv2d* from = nullptr, bool defer_out = false);
  void FinishFusedOutput(Tensor& out);
  bool BackwardFused(const Tensor& in, const Tensor& grad_out, Tensor* grad_in, bool pool, Conv2d* grad_from = nullptr,
                     Conv2d* grad_to = nullptr);

 private:
  struct Workspace {
    Matrix cols, grad_cols, weight_grad;
  };
  int BlockRows(int out_h, int out_w) const;
  int ThreadsFor(int n, Eigen::Index positions) const;
  void Im2Col(const Tensor& in, int sample, int first_row, int rows, int out_w, Matrix& cols) const;
  int in_c_, out_c_, k_, stride_, pad_;
  Init init_;
  Parameter weight_;  // (in_c*k*k) x out_c
  Parameter bias_;    // 1 x out_c
  int threads_ = 1;
  std::vector<Workspace> work_ = std::vector<Workspace>(1);  // one per thread (Eigen kernels)
  std::unique_ptr<dnnl_backend::Convolution> dnnl_;          // oneDNN kernels (kernels.h)
};

// Max pooling, square window, stride = window.
class MaxPool2d : public Layer {
 public:
  explicit MaxPool2d(int window);
  std::string Describe() const override;
  Shape OutputShape(const Shape& input) const override;
  void Forward(const Tensor& in, Tensor& out) override;
  void Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) override;
  int window() const { return k_; }
  // Shares a large batch's channels among this many threads (the same result for any count).
  void SetThreads(int threads) override { threads_ = std::max(1, threads); }

 private:
  int k_;
  int threads_ = 1;
  std::vector<int> argmax_;  // per output element: the row of the input that won
};

// Fully connected: out = in * W + b over flat features.
class Linear : public Layer {
 public:
  Linear(int in_features, int out_features, Init init = Init::kHe);
  std::string Describe() const override;
  Shape OutputShape(const Shape& input) const override;
  void Forward(const Tensor& in, Tensor& out) override;
  void Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) override;
  std::vector<Parameter*> Parameters() override { return {&weight_, &bias_}; }
  void Initialize(std::mt19937_64& rng) override;
  // Forward followed by the ReLU after it, the bias and the ReLU in one pass over the product
  // (out = max(in * W + b, 0), the same values as the two layers): what Network runs for a
  // Linear, ReLU pair. The pre-activation is not kept: the ReLU's backward masks by `out`.
  void ForwardRelu(const Tensor& in, Tensor& out, int relu_threads);
  // Backward's input gradient alone (grad_in = grad_out * W^T): no parameter's gradient is
  // computed or touched (Network::BackwardInput).
  void BackwardInput(const Tensor& in, const Tensor& grad_out, Tensor* grad_in);
  // Scales the initial weights (e.g. 1e-3 for DDPG's last layers, as Lillicrap et al.).
  void ScaleInit(float scale) { init_scale_ = scale; }
  int in_features() const { return in_; }
  int out_features() const { return out_; }
  const Matrix& weight() const { return weight_.value; }  // in x out
  const Matrix& bias() const { return bias_.value; }      // 1 x out
  // Shares a large product (a batch's, >= 8 M multiply-adds per thread) among this many threads.
  void SetThreads(int threads) override { threads_ = std::max(1, threads); }

 private:
  int ThreadsFor(int n) const;
  int in_, out_;
  int threads_ = 1;
  Init init_;
  float init_scale_ = 1.0f;
  Parameter weight_;  // in x out
  Parameter bias_;    // 1 x out
};

class ReLU : public Layer {
 public:
  std::string Describe() const override { return "relu"; }
  Shape OutputShape(const Shape& input) const override { return input; }
  void Forward(const Tensor& in, Tensor& out) override;
  void Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) override;
  // Shares a large batch among this many threads (the same result for any count).
  void SetThreads(int threads) override { threads_ = std::max(1, threads); }

 private:
  int threads_ = 1;
};

class Tanh : public Layer {
 public:
  std::string Describe() const override { return "tanh"; }
  Shape OutputShape(const Shape& input) const override { return input; }
  void Forward(const Tensor& in, Tensor& out) override;
  void Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) override;
};

// (c, h, w) maps to c*h*w flat features, in channel, row, column order.
class Flatten : public Layer {
 public:
  std::string Describe() const override { return "flatten"; }
  Shape OutputShape(const Shape& input) const override { return {input.size(), 1, 1}; }
  void Forward(const Tensor& in, Tensor& out) override;
  void Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) override;
  // Shares a large batch's channels among this many threads.
  void SetThreads(int threads) override { threads_ = std::max(1, threads); }

 private:
  int threads_ = 1;
};

}  // namespace mimic::nn
