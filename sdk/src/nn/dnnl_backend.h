// mimic::nn's oneDNN backend (private to libmimic_nn): the engine and stream of the process, the
// run-time choice of kernels (mimic/nn/kernels.h), and the primitives behind Conv2d and Linear.
//
// Tensors stay in mimic's layout (tensor.h: one channel's planes for the whole batch contiguous,
// "c n h w"); each convolution reorders its operands to the blocked layouts oneDNN's kernels
// choose for this CPU, and back. Primitives are made once per batch size, input shape and
// thread count, and kept.
#pragma once

#include <memory>
#include <vector>

#include <oneapi/dnnl/dnnl.hpp>

#include "layouts.h"
#include "mimic/nn/kernels.h"
#include "mimic/nn/tensor.h"

namespace mimic::nn::dnnl_backend {

// True when the layers run on oneDNN (ActiveKernels() != kEigen).
bool Enabled();
// True when the path has bf16 dot products (oneDNN's avx512_core_bf16 or AMX).
bool Bf16Products();
dnnl::engine& Engine();
dnnl::stream& Stream();

// Sets OpenMP's thread count for the calling thread's next parallel regions (oneDNN's), and
// puts the previous one back: oneDNN takes omp_get_max_threads() threads, at primitive creation
// and at execution.
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads);
  ~ScopedThreads();
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;

 private:
  int previous_;
};

// A 2-D convolution (square kernel, zero padding) on oneDNN, fp32. Weights are mimic's
// (in_c*k*k) x out_c column-major matrix, which is oneDNN's "oihw".
class Convolution {
 public:
  Convolution(int in_c, int out_c, int k, int stride, int pad);
  ~Convolution();
  // Operands (input, weights, output gradient) rounded to bf16, sums and results in f32.
  void SetBf16(bool bf16) { bf16_ = bf16; }
  // What follows the convolution inside it: nothing, a ReLU (oneDNN's post-op), or a ReLU and a
  // 2x2 max-pool (stride 2) done on the kernels' layout, so that the convolution's output never
  // goes through mimic's layout (layouts.h).
  enum class Fuse { kNone, kRelu, kReluPool };
  // An activation or gradient left in the kernels' layout (layouts.h's grouped fp32), handed from
  // one fused convolution to the next without going through mimic's layout.
  struct Blocked {
    const float* data = nullptr;
    layouts::Geometry geo{};
  };
  // `out` is already sized for the output shape (the pool's with kReluPool). With `src` (checked
  // by TakesInput), the input is taken from it and `in` is not read; with `defer_out` (kReluPool) the pool's output
  // is left in the kernels' layout (PooledOutput) until FinishOutput writes `out`.
  bool Forward(const Tensor& in, const Matrix& weight, const Matrix& bias, Tensor& out, int threads,
               Fuse fuse = Fuse::kNone, const Blocked* src = nullptr, bool defer_out = false);
  Blocked PooledOutput() const;
  // True when Forward can take its input from `src` (its layout is the one this convolution
  // reads, forward and backward).
  bool TakesInput(int n, const Shape& in, int threads, Fuse fuse, const Blocked& src);
  void FinishOutput(Tensor& out);
  // True when Forward can fuse `fuse` for this input (the kernels' output layout is one layouts.h
  // converts; even sizes for the pool).
  bool CanFuse(int n, const Shape& in, int threads, Fuse fuse);
  // Adds to weight_grad and bias_grad (writes them when `accumulate` is false); writes grad_in
  // (sized by the caller) when not null. `grad_out` is the gradient of what Forward wrote, with
  // the same `fuse`: the ReLU's (and pool's) backward are done here.
  // With `grad_out_blocked` (kReluPool), the pool's output gradient is read from it instead of
  // `grad_out`. With `blocked_grad_in`, grad_in may be left in the kernels' layout (InputGradient):
  // true is then returned and grad_in is not written.
  bool Backward(const Tensor& in, const Matrix& weight, const Tensor& grad_out, Matrix& weight_grad,
                Matrix& bias_grad, Tensor* grad_in, int threads, bool accumulate = true, Fuse fuse = Fuse::kNone,
                const Blocked* grad_out_blocked = nullptr, const layouts::Geometry* blocked_grad_in = nullptr);
  Blocked InputGradient() const;

 private:
  struct Plan;
  Plan* last_ = nullptr;  // the plan of the last Forward or Backward
  Plan& PlanFor(int n, const Shape& in, int threads, Fuse fuse);
  void MakeBackward(Plan& p);
  int in_c_, out_c_, k_, stride_, pad_;
  bool bf16_ = false;
  std::vector<std::unique_ptr<Plan>> plans_;
};

// Inference in bf16 (mimic::nn::Bf16Inference on oneDNN): a convolution (stride 1 or not) or a
// fully connected layer whose weights are converted once (SetWeights: fp32 matrices as the
// layers keep them), the input rounded to bf16, sums and outputs in fp32. One thread.
class Bf16Layer {
 public:
  // A convolution: kernel > 0. A fully connected layer: in_c = inputs, out_c = outputs, k = 0.
  Bf16Layer(int in_c, int out_c, int k, int stride, int pad);
  ~Bf16Layer();
  void SetWeights(const Matrix& weight, const Matrix& bias);
  // `out` is already sized for the output shape.
  void Forward(const Tensor& in, Tensor& out);

 private:
  struct Plan;
  Plan& PlanFor(int n, const Shape& in);
  int in_c_, out_c_, k_, stride_, pad_;
  Matrix weight_, bias_;
  uint64_t version_ = 0;
  std::vector<std::unique_ptr<Plan>> plans_;
};

// Row-major sgemm as BLAS (oneDNN's, dispatched on the CPU): C = alpha op(A) op(B) + beta C.
void Sgemm(char transa, char transb, int m, int n, int k, float alpha, const float* a, int lda,
           const float* b, int ldb, float beta, float* c, int ldc, int threads);

}  // namespace mimic::nn::dnnl_backend
