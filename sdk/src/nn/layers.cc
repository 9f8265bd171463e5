#include "mimic/nn/layers.h"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "dnnl_backend.h"
#include "mimic/nn/kernels.h"
#include "mimic/error.h"
#include "parallel.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mimic::nn {

std::string Shape::ToString() const {
  return std::to_string(c) + "x" + std::to_string(h) + "x" + std::to_string(w);
}

Layer::~Layer() = default;

namespace {

void InitWeights(Matrix& w, int fan_in, int fan_out, Init init, float scale, std::mt19937_64& rng) {
  if (init == Init::kHe) {
    std::normal_distribution<float> d(0.0f, std::sqrt(2.0f / fan_in) * scale);
    for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = d(rng);
  } else {
    const float a = std::sqrt(6.0f / (fan_in + fan_out)) * scale;
    std::uniform_real_distribution<float> d(-a, a);
    for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = d(rng);
  }
}

void MakeParameter(Parameter& p, const std::string& name, int rows, int cols) {
  p.name = name;
  p.value = Matrix::Zero(rows, cols);
  p.grad = Matrix::Zero(rows, cols);
}

}  // namespace

// ---- Conv2d ---------------------------------------------------------------------------------

namespace {
int ThreadIndex() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
}  // namespace

Conv2d::Conv2d(int in_channels, int out_channels, int kernel, int stride, int padding, Init init)
    : in_c_(in_channels), out_c_(out_channels), k_(kernel), stride_(stride), pad_(padding), init_(init) {
  if (in_c_ <= 0 || out_c_ <= 0 || k_ <= 0 || stride_ <= 0 || pad_ < 0) {
    throw Error("Conv2d: channels, kernel and stride must be positive, padding >= 0");
  }
  MakeParameter(weight_, "weight", in_c_ * k_ * k_, out_c_);
  MakeParameter(bias_, "bias", 1, out_c_);
  if (dnnl_backend::Enabled()) dnnl_ = std::make_unique<dnnl_backend::Convolution>(in_c_, out_c_, k_, stride_, pad_);
}

Conv2d::~Conv2d() = default;

std::string Conv2d::Describe() const {
  return "conv(" + std::to_string(in_c_) + "->" + std::to_string(out_c_) + ",k" +
         std::to_string(k_) + ",s" + std::to_string(stride_) + ",p" + std::to_string(pad_) + ")";
}

Shape Conv2d::OutputShape(const Shape& in) const {
  if (in.c != in_c_) {
    throw Error(Describe() + " takes " + std::to_string(in_c_) + " channels, got " + in.ToString());
  }
  const int h = (in.h + 2 * pad_ - k_) / stride_ + 1, w = (in.w + 2 * pad_ - k_) / stride_ + 1;
  if (h <= 0 || w <= 0) throw Error(Describe() + ": input " + in.ToString() + " is smaller than the kernel");
  return {out_c_, h, w};
}

void Conv2d::Initialize(std::mt19937_64& rng) {
  InitWeights(weight_.value, in_c_ * k_ * k_, out_c_ * k_ * k_, init_, 1.0f, rng);
  bias_.value.setZero();
}

namespace {

// The output columns [lo, hi) whose input pixel for kernel tap `k` lies inside the image
// (0 <= o*stride - pad + k < size): outside it is zero padding.
void ValidRange(int size, int out, int k, int stride, int pad, int* lo, int* hi) {
  const int first = pad - k;  // o*stride >= first
  *lo = first <= 0 ? 0 : (first + stride - 1) / stride;
  const int last = size - 1 + pad - k;  // o*stride <= last
  *hi = last < 0 ? 0 : std::min(out, last / stride + 1);
  if (*lo > *hi) *lo = *hi;
}

}  // namespace

// Output rows per block of im2col columns: a block of (rows*ow) x (in_c*k*k) floats is kept near
// 256 KB, so that it stays in L2 between being written and being read by the product (a whole
// sample's columns are 1.2-1.6 MB for the CNN's first two layers; a whole batch's, tens of MB,
// made training 6x slower in session 1).
int Conv2d::BlockRows(int oh, int ow) const {
  const int per_row = ow * in_c_ * k_ * k_;
  return std::clamp(65536 / std::max(1, per_row), 1, oh);
}

// cols is (rows*ow) x (in_c*k*k) for output rows [oy0, oy0 + rows) of one sample: column
// (c, ky, kx) holds, for every output position, the input pixel that the kernel's tap (ky, kx)
// of channel c sees.
void Conv2d::Im2Col(const Tensor& in, int sample, int oy0, int rows, int ow, Matrix& cols) const {
  const int ih = in.shape.h, iw = in.shape.w;
  cols.resize(static_cast<Eigen::Index>(rows) * ow, in_c_ * k_ * k_);
  for (int c = 0; c < in_c_; ++c) {
    const float* src = in.m.col(c).data() + static_cast<Eigen::Index>(sample) * ih * iw;
    for (int ky = 0; ky < k_; ++ky) {
      for (int kx = 0; kx < k_; ++kx) {
        float* dst = cols.col((c * k_ + ky) * k_ + kx).data();
        int lo, hi;
        ValidRange(iw, ow, kx, stride_, pad_, &lo, &hi);
        for (int oy = oy0; oy < oy0 + rows; ++oy, dst += ow) {
          const int iy = oy * stride_ - pad_ + ky;
          if (iy < 0 || iy >= ih) {
            std::fill(dst, dst + ow, 0.0f);
            continue;
          }
          const int base = iy * iw - pad_ + kx;  // src[base + ox * stride] is the tap's pixel
          std::fill(dst, dst + lo, 0.0f);
          if (stride_ == 1) {
            std::copy(src + base + lo, src + base + hi, dst + lo);
          } else {
            for (int ox = lo; ox < hi; ++ox) dst[ox] = src[base + ox * stride_];
          }
          std::fill(dst + hi, dst + ow, 0.0f);
        }
      }
    }
  }
}

void Conv2d::SetThreads(int threads) {
  threads_ = std::max(1, threads);
  work_.resize(size_t(threads_));
}

void Conv2d::SetPrecision(Precision precision) {
  if (precision == Precision::kBf16 && !dnnl_backend::Bf16Products()) {
    throw Error(Describe() + ": bf16 products need oneDNN kernels with AVX512_BF16 or AMX; this path is " +
                KernelsDescription());
  }
  if (dnnl_) dnnl_->SetBf16(precision == Precision::kBf16);
}

// Threads for a batch of n samples: one unless each thread gets at least ~8 M multiply-adds. Below
// that, waking and joining the threads costs more than it saves, and far more when the cores are
// busy with other work (a waiting thread is descheduled): tiny networks stay on one thread.
int Conv2d::ThreadsFor(int n, Eigen::Index positions) const {
  const double macs = double(n) * double(positions) * double(weight_.value.size());
  return std::max(1, std::min({threads_, n, int(macs / 8.0e6)}));
}

// Samples are shared among the threads in contiguous runs (OpenMP's static schedule): each writes
// its own samples' outputs and input gradients, and sums its weight gradient apart; those are
// added in thread order, so a run is the same for the same thread count.
void Conv2d::Forward(const Tensor& in, Tensor& out) {
  const Shape os = OutputShape(in.shape);
  out.Resize(in.n, os);
  const Eigen::Index positions = static_cast<Eigen::Index>(os.h) * os.w;
  const int threads = ThreadsFor(in.n, positions);
  if (dnnl_) {
    dnnl_->Forward(in, weight_.value, bias_.value, out, threads);
    return;
  }
  const int block = BlockRows(os.h, os.w);
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1)
  for (int s = 0; s < in.n; ++s) {
    Matrix& cols = work_[size_t(ThreadIndex())].cols;
    for (int oy0 = 0; oy0 < os.h; oy0 += block) {
      const int rows = std::min(block, os.h - oy0);
      Im2Col(in, s, oy0, rows, os.w, cols);
      out.m.middleRows(s * positions + Eigen::Index(oy0) * os.w, Eigen::Index(rows) * os.w).noalias() = cols * weight_.value;
    }
  }
  out.m.rowwise() += bias_.value.row(0);
}

int Conv2d::ForwardFused(const Tensor& in, Tensor& out, bool pool, Conv2d* from, bool defer_out) {
  if (!dnnl_) {
    if (from != nullptr) from->FinishFusedOutput(const_cast<Tensor&>(in));
    return 0;
  }
  const Shape os = OutputShape(in.shape);
  const Eigen::Index positions = static_cast<Eigen::Index>(os.h) * os.w;
  const int threads = ThreadsFor(in.n, positions);
  using Fuse = dnnl_backend::Convolution::Fuse;
  const Fuse fuse = pool ? Fuse::kReluPool : Fuse::kRelu;
  dnnl_backend::Convolution::Blocked src;
  if (from != nullptr) src = from->dnnl_->PooledOutput();
  const bool fusable = dnnl_->CanFuse(in.n, in.shape, threads, fuse);
  const bool take = fusable && src.data != nullptr && dnnl_->TakesInput(in.n, in.shape, threads, fuse, src);
  // `in` is read: the previous run writes it first.
  if (from != nullptr && !take) from->FinishFusedOutput(const_cast<Tensor&>(in));
  if (!fusable) return 0;
  out.Resize(in.n, pool ? Shape{os.c, os.h / 2, os.w / 2} : os);
  dnnl_->Forward(in, weight_.value, bias_.value, out, threads, fuse, take ? &src : nullptr, pool && defer_out);
  return take ? 2 : 1;
}

void Conv2d::FinishFusedOutput(Tensor& out) { dnnl_->FinishOutput(out); }

bool Conv2d::BackwardFused(const Tensor& in, const Tensor& grad_out, Tensor* grad_in, bool pool, Conv2d* grad_from,
                           Conv2d* grad_to) {
  const Shape os = OutputShape(in.shape);
  const int threads = ThreadsFor(in.n, static_cast<Eigen::Index>(os.h) * os.w);
  if (grad_in) grad_in->Resize(in.n, in.shape);
  const bool add = weight_.TakeAccumulate();
  bias_.TakeAccumulate();
  using Convolution = dnnl_backend::Convolution;
  Convolution::Blocked from;
  if (grad_from != nullptr && grad_from->dnnl_) from = grad_from->dnnl_->InputGradient();
  Convolution::Blocked to;
  if (grad_to != nullptr && grad_to->dnnl_) to = grad_to->dnnl_->PooledOutput();
  return dnnl_->Backward(in, weight_.value, grad_out, weight_.grad, bias_.grad, grad_in, threads, add,
                         pool ? Convolution::Fuse::kReluPool : Convolution::Fuse::kRelu, from.data ? &from : nullptr,
                         to.data ? &to.geo : nullptr);
}

void Conv2d::Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) {
  const int ih = in.shape.h, iw = in.shape.w, oh = out.shape.h, ow = out.shape.w;
  const Eigen::Index positions = static_cast<Eigen::Index>(oh) * ow;
  const int threads = ThreadsFor(in.n, positions);
  if (grad_in) grad_in->Resize(in.n, in.shape);
  const bool add = weight_.TakeAccumulate();
  bias_.TakeAccumulate();  // the two are flagged together (Network::ZeroGrad)
  if (dnnl_) {
    dnnl_->Backward(in, weight_.value, grad_out, weight_.grad, bias_.grad, grad_in, threads, add);
    return;
  }
  if (!add) {
    weight_.grad.setZero();
    bias_.grad.setZero();
  }
  bias_.grad += grad_out.m.colwise().sum();
  if (grad_in) grad_in->m.setZero();
  const int block = BlockRows(oh, ow);
  for (int t = 1; t < threads; ++t) work_[size_t(t)].weight_grad.setZero(weight_.grad.rows(), weight_.grad.cols());
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1)
  for (int s = 0; s < in.n; ++s) {
    Workspace& w = work_[size_t(ThreadIndex())];
    Matrix& weight_grad = &w == &work_[0] ? weight_.grad : w.weight_grad;  // thread 0 adds in place
    for (int oy0 = 0; oy0 < oh; oy0 += block) {
      const int rows = std::min(block, oh - oy0);
      Im2Col(in, s, oy0, rows, ow, w.cols);
      const auto g = grad_out.m.middleRows(s * positions + Eigen::Index(oy0) * ow, Eigen::Index(rows) * ow);
      weight_grad.noalias() += w.cols.transpose() * g;
      if (grad_in == nullptr) continue;
      w.grad_cols.noalias() = g * weight_.value.transpose();
      // col2im: every column's gradient goes back to the input pixel its tap saw.
      for (int c = 0; c < in_c_; ++c) {
        float* dst = grad_in->m.col(c).data() + static_cast<Eigen::Index>(s) * ih * iw;
        for (int ky = 0; ky < k_; ++ky) {
          for (int kx = 0; kx < k_; ++kx) {
            const float* src = w.grad_cols.col((c * k_ + ky) * k_ + kx).data();
            int lo, hi;
            ValidRange(iw, ow, kx, stride_, pad_, &lo, &hi);
            for (int oy = oy0; oy < oy0 + rows; ++oy, src += ow) {
              const int iy = oy * stride_ - pad_ + ky;
              if (iy < 0 || iy >= ih) continue;
              float* row = dst + (iy * iw - pad_ + kx + lo * stride_);  // the pixel of column lo
              if (stride_ == 1) {
                for (int ox = lo; ox < hi; ++ox) row[ox - lo] += src[ox];
              } else {
                for (int ox = lo; ox < hi; ++ox) row[(ox - lo) * stride_] += src[ox];
              }
            }
          }
        }
      }
    }
  }
  for (int t = 1; t < threads; ++t) weight_.grad += work_[size_t(t)].weight_grad;
}

// ---- MaxPool2d ------------------------------------------------------------------------------

namespace {

// MIMIC_NN_ISA=avx2 stands for a CPU without AVX-512 (kernels.h): this code too then takes the
// path such a CPU would.
bool HasAvx512() { return __builtin_cpu_supports("avx512f") && ActiveKernels() != Kernels::kAvx2; }

// One output row of a 2x2 pool, 16 outputs at a time: the two input rows' even and odd columns
// apart (two permutes each), then the scalar loop's comparisons as masked blends in the same
// order (a later tap wins only when strictly greater: the first max in scan order, the same
// values and arg-max). Returns the outputs done; the caller does the rest (< 16).
__attribute__((target("avx512f"))) int Pool2Row512(const float* src, int iw, int r0, int ow, float* dst, int* arg) {
  const __m512i even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
  const __m512i odd = _mm512_add_epi32(even, _mm512_set1_epi32(1));
  const __m512i one = _mm512_set1_epi32(1), down = _mm512_set1_epi32(iw), diagonal = _mm512_set1_epi32(iw + 1);
  int ox = 0;
  for (; ox + 16 <= ow; ox += 16) {
    const int i = r0 + 2 * ox;
    const float* top = src + i;
    const float* bottom = top + iw;
    const __m512 t0 = _mm512_loadu_ps(top), t1 = _mm512_loadu_ps(top + 16);
    const __m512 b0 = _mm512_loadu_ps(bottom), b1 = _mm512_loadu_ps(bottom + 16);
    const __m512 a = _mm512_permutex2var_ps(t0, even, t1), b = _mm512_permutex2var_ps(t0, odd, t1);
    const __m512 c = _mm512_permutex2var_ps(b0, even, b1), d = _mm512_permutex2var_ps(b0, odd, b1);
    const __m512i at0 = _mm512_add_epi32(_mm512_set1_epi32(i), even);  // the top-left taps
    __m512 best = a;
    __m512i at = at0;
    __mmask16 m = _mm512_cmp_ps_mask(b, best, _CMP_GT_OQ);
    best = _mm512_mask_blend_ps(m, best, b);
    at = _mm512_mask_blend_epi32(m, at, _mm512_add_epi32(at0, one));
    m = _mm512_cmp_ps_mask(c, best, _CMP_GT_OQ);
    best = _mm512_mask_blend_ps(m, best, c);
    at = _mm512_mask_blend_epi32(m, at, _mm512_add_epi32(at0, down));
    m = _mm512_cmp_ps_mask(d, best, _CMP_GT_OQ);
    best = _mm512_mask_blend_ps(m, best, d);
    at = _mm512_mask_blend_epi32(m, at, _mm512_add_epi32(at0, diagonal));
    _mm512_storeu_ps(dst + ox, best);
    _mm512_storeu_si512(arg + ox, at);
  }
  return ox;
}

}  // namespace

MaxPool2d::MaxPool2d(int window) : k_(window) {
  if (k_ <= 0) throw Error("MaxPool2d: the window must be positive");
}

std::string MaxPool2d::Describe() const { return "maxpool(" + std::to_string(k_) + ")"; }

Shape MaxPool2d::OutputShape(const Shape& in) const {
  if (in.h < k_ || in.w < k_) throw Error(Describe() + ": input " + in.ToString() + " is smaller than the window");
  return {in.c, in.h / k_, in.w / k_};
}

void MaxPool2d::Forward(const Tensor& in, Tensor& out) {
  const Shape os = OutputShape(in.shape);
  out.Resize(in.n, os);
  argmax_.resize(static_cast<size_t>(out.m.size()));
  const int ih = in.shape.h, iw = in.shape.w;
  const Eigen::Index per_channel = out.m.rows();
  // Each channel's outputs and winners apart: channels are shared among the threads.
  if (k_ == 2) {  // the CNN's pools: four reads, selects instead of branches
    const bool avx512 = HasAvx512();
    parallel::ForEach(threads_, in.shape.c, in.m.size(), [&](int c) {
      const float* src = in.m.col(c).data();
      float* dst = out.m.col(c).data();
      int* arg = argmax_.data() + c * per_channel;
      for (int s = 0; s < in.n; ++s) {
        for (int oy = 0; oy < os.h; ++oy) {
          const int r0 = static_cast<int>(static_cast<Eigen::Index>(s) * ih * iw) + 2 * oy * iw;
          const int done = avx512 ? Pool2Row512(src, iw, r0, os.w, dst, arg) : 0;
          dst += done;
          arg += done;
          for (int ox = done; ox < os.w; ++ox) {
            const int i = r0 + 2 * ox;  // first max in scan order, like the general case
            float best = src[i];
            int at = i;
            if (src[i + 1] > best) best = src[i + 1], at = i + 1;
            if (src[i + iw] > best) best = src[i + iw], at = i + iw;
            if (src[i + iw + 1] > best) best = src[i + iw + 1], at = i + iw + 1;
            *dst++ = best;
            *arg++ = at;
          }
        }
      }
    });
    return;
  }
  parallel::ForEach(threads_, in.shape.c, in.m.size(), [&](int c) {
    const float* src = in.m.col(c).data();
    float* dst = out.m.col(c).data();
    int* arg = argmax_.data() + c * per_channel;
    for (int s = 0; s < in.n; ++s) {
      const Eigen::Index base = static_cast<Eigen::Index>(s) * ih * iw;
      for (int oy = 0; oy < os.h; ++oy) {
        for (int ox = 0; ox < os.w; ++ox) {
          float best = -std::numeric_limits<float>::infinity();
          int best_row = 0;
          for (int dy = 0; dy < k_; ++dy) {
            const Eigen::Index r = base + (oy * k_ + dy) * iw + ox * k_;
            for (int dx = 0; dx < k_; ++dx) {
              if (src[r + dx] > best) {
                best = src[r + dx];
                best_row = static_cast<int>(r + dx);
              }
            }
          }
          *dst++ = best;
          *arg++ = best_row;
        }
      }
    }
  });
}

void MaxPool2d::Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) {
  if (grad_in == nullptr) return;
  grad_in->Resize(in.n, in.shape);
  const Eigen::Index per_channel = out.m.rows();
  parallel::ForEach(threads_, in.shape.c, in.m.size(), [&](int c) {
    const float* g = grad_out.m.col(c).data();
    float* dst = grad_in->m.col(c).data();
    std::fill(dst, dst + grad_in->m.rows(), 0.0f);
    const int* arg = argmax_.data() + c * per_channel;
    for (Eigen::Index i = 0; i < per_channel; ++i) dst[arg[i]] += g[i];
  });
}

// ---- Linear ---------------------------------------------------------------------------------

Linear::Linear(int in_features, int out_features, Init init)
    : in_(in_features), out_(out_features), init_(init) {
  if (in_ <= 0 || out_ <= 0) throw Error("Linear: feature counts must be positive");
  MakeParameter(weight_, "weight", in_, out_);
  MakeParameter(bias_, "bias", 1, out_);
}

std::string Linear::Describe() const {
  return "linear(" + std::to_string(in_) + "->" + std::to_string(out_) + ")";
}

Shape Linear::OutputShape(const Shape& in) const {
  if (in.size() != in_ || in.h != 1 || in.w != 1) {
    throw Error(Describe() + " takes " + std::to_string(in_) + " flat features, got " + in.ToString() +
                (in.h != 1 || in.w != 1 ? " (add a Flatten before it)" : ""));
  }
  return {out_, 1, 1};
}

void Linear::Initialize(std::mt19937_64& rng) {
  InitWeights(weight_.value, in_, out_, init_, init_scale_, rng);
  bias_.value.setZero();
  if (init_scale_ != 1.0f) {
    // Lillicrap et al. draw the last layers' weights and biases from U(-s, s).
    std::uniform_real_distribution<float> d(-init_scale_, init_scale_);
    for (Eigen::Index i = 0; i < weight_.value.size(); ++i) weight_.value.data()[i] = d(rng);
    for (Eigen::Index i = 0; i < bias_.value.size(); ++i) bias_.value.data()[i] = d(rng);
  }
}

int Linear::ThreadsFor(int n) const {
  const double macs = double(n) * double(in_) * double(out_);
  return std::max(1, std::min(threads_, int(macs / 8.0e6)));
}

namespace {
// Products below this many multiply-adds stay on Eigen's inlined kernels: a library call costs
// more than they do (DDPG's actor on one state: 3.7 us against 7 us through sgemm).
bool SmallProduct(int n, int in, int out) { return double(n) * in * out < 65536.0; }
}  // namespace

// On oneDNN, row-major sgemm on mimic's column-major matrices: a column-major r x c matrix is
// its transpose, row-major. out^T = W^T in^T, W_grad^T += g^T in, grad_in^T = W g^T.
namespace {
// out = in * weight (an in x out_features matrix), out already sized: Forward's and ForwardRelu's product.
void LinearProduct(const Tensor& in, const Matrix& weight, int threads, Tensor& out) {
  const int in_f = int(weight.rows()), out_f = int(weight.cols());
  if (dnnl_backend::Enabled() && !SmallProduct(in.n, in_f, out_f)) {
    dnnl_backend::Sgemm('N', 'N', out_f, in.n, in_f, 1.0f, weight.data(), in_f, in.m.data(), in.n, 0.0f, out.m.data(),
                        in.n, threads);
  } else {
    out.m.noalias() = in.m * weight;
  }
}
}  // namespace

void Linear::Forward(const Tensor& in, Tensor& out) {
  out.Resize(in.n, OutputShape(in.shape));
  LinearProduct(in, weight_.value, ThreadsFor(in.n), out);
  out.m.rowwise() += bias_.value.row(0);
}

void Linear::ForwardRelu(const Tensor& in, Tensor& out, int relu_threads) {
  out.Resize(in.n, OutputShape(in.shape));
  LinearProduct(in, weight_.value, ThreadsFor(in.n), out);
  // Column by column: (x + b) then max(., 0), the same two roundings as the bias add and ReLU::Forward.
  const Eigen::Index rows = out.m.rows();
  parallel::ForRange(relu_threads, out.m.size(), [&](int64_t b, int64_t e) {
    for (int64_t c = b / rows; c * rows < e; ++c) {
      const int64_t lo = std::max<int64_t>(b, c * rows), hi = std::min<int64_t>(e, (c + 1) * rows);
      auto col = Eigen::Map<Eigen::ArrayXf>(out.m.data() + lo, hi - lo);
      col = (col + bias_.value(0, Eigen::Index(c))).max(0.0f);
    }
  });
}

void Linear::Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) {
  const bool dnnl = dnnl_backend::Enabled() && !SmallProduct(in.n, in_, out_);
  const int threads = ThreadsFor(in.n);
  const bool add = weight_.TakeAccumulate();
  bias_.TakeAccumulate();
  if (dnnl) {
    dnnl_backend::Sgemm('N', 'T', out_, in_, in.n, 1.0f, grad_out.m.data(), in.n, in.m.data(), in.n, add ? 1.0f : 0.0f,
                        weight_.grad.data(), in_, threads);
  } else if (add) {
    weight_.grad.noalias() += in.m.transpose() * grad_out.m;
  } else {
    weight_.grad.noalias() = in.m.transpose() * grad_out.m;
  }
  if (add) {
    bias_.grad += grad_out.m.colwise().sum();
  } else {
    bias_.grad = grad_out.m.colwise().sum();
  }
  if (grad_in != nullptr) BackwardInput(in, grad_out, grad_in);
}

void Linear::BackwardInput(const Tensor& in, const Tensor& grad_out, Tensor* grad_in) {
  grad_in->Resize(in.n, in.shape);
  if (dnnl_backend::Enabled() && !SmallProduct(in.n, in_, out_)) {
    dnnl_backend::Sgemm('T', 'N', in_, in.n, out_, 1.0f, weight_.value.data(), in_, grad_out.m.data(), in.n, 0.0f,
                        grad_in->m.data(), in.n, ThreadsFor(in.n));
  } else {
    grad_in->m.noalias() = grad_out.m * weight_.value.transpose();
  }
}

// ---- ReLU, Tanh, Flatten --------------------------------------------------------------------

// Flat views of a tensor's elements [begin, end) (a column-major matrix is one array).
namespace {
Eigen::Map<const Eigen::ArrayXf> Span(const Matrix& m, int64_t begin, int64_t end) {
  return Eigen::Map<const Eigen::ArrayXf>(m.data() + begin, end - begin);
}
Eigen::Map<Eigen::ArrayXf> Span(Matrix& m, int64_t begin, int64_t end) {
  return Eigen::Map<Eigen::ArrayXf>(m.data() + begin, end - begin);
}
}  // namespace

void ReLU::Forward(const Tensor& in, Tensor& out) {
  out.Resize(in.n, in.shape);
  parallel::ForRange(threads_, in.m.size(), [&](int64_t b, int64_t e) {
    Span(out.m, b, e) = Span(in.m, b, e).max(0.0f);
  });
}

void ReLU::Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) {
  if (grad_in == nullptr) return;
  grad_in->Resize(in.n, in.shape);
  parallel::ForRange(threads_, in.m.size(), [&](int64_t b, int64_t e) {
    Span(grad_in->m, b, e) = (Span(in.m, b, e) > 0.0f).select(Span(grad_out.m, b, e), 0.0f);
  });
}

void Tanh::Forward(const Tensor& in, Tensor& out) {
  out.Resize(in.n, in.shape);
  out.m = in.m.array().tanh();
}

void Tanh::Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) {
  if (grad_in == nullptr) return;
  grad_in->Resize(in.n, in.shape);
  grad_in->m = grad_out.m.array() * (1.0f - out.m.array().square());
}

void Flatten::Forward(const Tensor& in, Tensor& out) {
  const int hw = in.shape.h * in.shape.w;
  out.Resize(in.n, {in.shape.size(), 1, 1});
  if (in.n == 1) {  // one sample: channel-major planes are already the flat order
    std::copy(in.m.data(), in.m.data() + in.m.size(), out.m.data());
    return;
  }
  parallel::ForEach(threads_, in.shape.c, in.m.size(), [&](int c) {
    const float* src = in.m.col(c).data();
    for (int p = 0; p < hw; ++p) {
      float* dst = out.m.col(c * hw + p).data();
      for (int s = 0; s < in.n; ++s) dst[s] = src[static_cast<Eigen::Index>(s) * hw + p];
    }
  });
}

void Flatten::Backward(const Tensor& in, const Tensor& out, const Tensor& grad_out, Tensor* grad_in) {
  if (grad_in == nullptr) return;
  const int hw = in.shape.h * in.shape.w;
  grad_in->Resize(in.n, in.shape);
  if (in.n == 1) {
    std::copy(grad_out.m.data(), grad_out.m.data() + grad_out.m.size(), grad_in->m.data());
    return;
  }
  parallel::ForEach(threads_, in.shape.c, in.m.size(), [&](int c) {
    float* dst = grad_in->m.col(c).data();
    for (int p = 0; p < hw; ++p) {
      const float* src = grad_out.m.col(c * hw + p).data();
      for (int s = 0; s < in.n; ++s) dst[static_cast<Eigen::Index>(s) * hw + p] = src[s];
    }
  });
}

}  // namespace mimic::nn
