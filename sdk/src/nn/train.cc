#include "mimic/nn/train.h"

#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include "mimic/error.h"
#include "parallel.h"

namespace mimic::nn {

void Softmax(const Matrix& logits, Matrix& probs) {
  probs.resize(logits.rows(), logits.cols());
  for (Eigen::Index r = 0; r < logits.rows(); ++r) {
    const float max = logits.row(r).maxCoeff();
    probs.row(r) = (logits.row(r).array() - max).exp();
    probs.row(r) /= probs.row(r).sum();
  }
}

double SoftmaxCrossEntropy(const Matrix& logits, const std::vector<int>& labels, Matrix* grad) {
  if (static_cast<Eigen::Index>(labels.size()) != logits.rows()) {
    throw Error("SoftmaxCrossEntropy: " + std::to_string(labels.size()) + " labels for " +
                std::to_string(logits.rows()) + " rows");
  }
  Matrix probs;
  Softmax(logits, probs);
  double loss = 0.0;
  const double n = static_cast<double>(logits.rows());
  for (Eigen::Index r = 0; r < logits.rows(); ++r) {
    const int y = labels[r];
    if (y < 0 || y >= logits.cols()) throw Error("SoftmaxCrossEntropy: label " + std::to_string(y) + " out of range");
    loss -= std::log(std::max(probs(r, y), 1e-30f));
  }
  if (grad) {
    *grad = probs;
    for (Eigen::Index r = 0; r < logits.rows(); ++r) (*grad)(r, labels[r]) -= 1.0f;
    *grad /= static_cast<float>(n);
  }
  return loss / n;
}

double SoftmaxCrossEntropy(const Matrix& logits, const Matrix& targets, Matrix* grad) {
  if (targets.rows() != logits.rows() || targets.cols() != logits.cols()) {
    throw Error("SoftmaxCrossEntropy: targets and logits differ in shape");
  }
  Matrix probs;
  Softmax(logits, probs);
  const double n = static_cast<double>(logits.rows());
  const double loss = -(targets.array() * probs.array().max(1e-30f).log()).sum() / n;
  if (grad) *grad = (probs - targets) / static_cast<float>(n);
  return loss;
}

double HeatmapPointL1(const Matrix& logits, int side, double span, const Matrix& targets, Matrix* grad) {
  if (side <= 0 || logits.cols() != Eigen::Index(side) * side) {
    throw Error("HeatmapPointL1: " + std::to_string(logits.cols()) + " logits per row are not a " +
                std::to_string(side) + "x" + std::to_string(side) + " map");
  }
  if (targets.rows() != logits.rows() || targets.cols() != 2) {
    throw Error("HeatmapPointL1: targets must be one (u, v) row per row of logits");
  }
  Matrix probs;
  Softmax(logits, probs);
  const Eigen::Index n = logits.rows(), k = logits.cols();
  const double cell = span / side;
  auto cu = [&](Eigen::Index j) { return (double(j % side) + 0.5) * cell; };
  auto cv = [&](Eigen::Index j) { return (double(j / side) + 0.5) * cell; };
  if (grad) grad->resize(n, k);
  double loss = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    double eu = 0.0, ev = 0.0;
    for (Eigen::Index j = 0; j < k; ++j) {
      eu += probs(i, j) * cu(j);
      ev += probs(i, j) * cv(j);
    }
    const double du = eu - targets(i, 0), dv = ev - targets(i, 1);
    loss += std::abs(du) + std::abs(dv);
    if (!grad) continue;
    // d E / d logit_j = p_j (centre_j - E).
    const double su = (du > 0) - (du < 0), sv = (dv > 0) - (dv < 0);
    for (Eigen::Index j = 0; j < k; ++j) {
      (*grad)(i, j) = float(probs(i, j) * (su * (cu(j) - eu) + sv * (cv(j) - ev)) / double(n));
    }
  }
  return loss / double(n);
}

double MeanSquaredError(const Matrix& pred, const Matrix& target, Matrix* grad) {
  if (pred.rows() != target.rows() || pred.cols() != target.cols()) {
    throw Error("MeanSquaredError: shapes differ");
  }
  const Matrix diff = pred - target;
  const double n = static_cast<double>(pred.size());
  if (grad) *grad = diff * static_cast<float>(2.0 / n);
  return diff.squaredNorm() / n;
}

Adam::Adam(std::vector<Parameter*> parameters, AdamOptions options)
    : params_(std::move(parameters)), options_(options) {
  for (Parameter* p : params_) {
    m_.push_back(Matrix::Zero(p->value.rows(), p->value.cols()));
    v_.push_back(Matrix::Zero(p->value.rows(), p->value.cols()));
  }
}

namespace {

struct AdamScalars {
  float b1, b2, keep1, keep2, step, eps, decay;
};

// Adam's update of n elements in one pass over the parameter's four arrays: the weight decay, both
// moments, the bias correction (folded into `step` and `eps`) and the update, each element read
// once and written once (the gradient only read). For the CNN's 2.2 M weights the pass moves
// ~60 MB (memory-bound); for DDPG's 0.14 M (in cache) the square roots and divisions bound it,
// hence whole 512-bit vectors where the CPU has them (GCC prefers 256 on this machine otherwise).
// The restrict pointers are the function's own: through a lambda's captures GCC sees possible
// aliasing and keeps the loop scalar.
//
// Subnormal moments are taken as zero and their products flushed to zero (the MXCSR's DAZ and FTZ
// bits, set for the pass and put back after it). A unit that stops getting gradients (a ReLU that
// went dead) has its first moment shrink by beta1 each step, into subnormal numbers within ~700
// steps, where every multiply takes a microcode assist of ~100 cycles: Adam was 20% of a DDPG
// pendulum run (docs/RESULTS.md, issue 22, "Session 13", found on the way). A subnormal moment moves no weight:
// step * m / (sqrt(v) + eps) is then below 1e-30, below half an ulp of any weight larger than
// ~1e-23 in magnitude, so the weights (and every figure measured: docs/RESULTS.md) stay the same
// to the bit; only the moments' subnormal values become zeros.
class FlushSubnormals {
 public:
#if defined(__SSE__)
  FlushSubnormals() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | kBits); }
  // Only the two bits put back: the exception flags the pass raised stay raised.
  ~FlushSubnormals() { _mm_setcsr((_mm_getcsr() & ~kBits) | (saved_ & kBits)); }

 private:
  static constexpr unsigned kBits = 0x8040u;  // FTZ | DAZ
  unsigned saved_;
#endif
};

#if defined(__AVX512F__)
__attribute__((target("prefer-vector-width=512")))
#endif
void AdamPass(float* __restrict w, const float* __restrict g, float* __restrict m, float* __restrict v, int64_t n,
              const AdamScalars s) {
  [[maybe_unused]] const FlushSubnormals flush;
  for (int64_t k = 0; k < n; ++k) {
    const float gk = g[k] + s.decay * w[k];
    const float mk = s.b1 * m[k] + s.keep1 * gk;
    const float vk = s.b2 * v[k] + s.keep2 * (gk * gk);
    m[k] = mk;
    v[k] = vk;
    w[k] -= s.step * mk / (std::sqrt(vk) + s.eps);
  }
}

}  // namespace

void Adam::Step() { Step({}); }

void Adam::Step(const std::vector<std::pair<int64_t, int64_t>>& ranges) {
  if (!ranges.empty() && ranges.size() != params_.size()) {
    throw Error("mimic::nn::Adam: " + std::to_string(ranges.size()) + " ranges for " + std::to_string(params_.size()) + " parameters");
  }
  ++t_;
  AdamScalars s;
  s.b1 = float(options_.beta1);
  s.b2 = float(options_.beta2);
  const float correction1 = 1.0f - std::pow(s.b1, float(t_));
  const float correction2 = 1.0f - std::pow(s.b2, float(t_));
  s.step = float(options_.learning_rate) * std::sqrt(correction2) / correction1;
  s.eps = float(options_.epsilon) * std::sqrt(correction2);
  s.decay = float(options_.weight_decay);
  s.keep1 = 1.0f - s.b1;
  s.keep2 = 1.0f - s.b2;
  for (size_t i = 0; i < params_.size(); ++i) {
    Parameter& p = *params_[i];
    p.MaterializeGrad();  // a ZeroGrad with no Backward since (a rank without frames): zero
    int64_t first = 0, last = p.value.size();
    if (!ranges.empty()) {
      first = ranges[i].first;
      last = ranges[i].second;
      if (first < 0 || first > last || last > p.value.size()) {
        throw Error("mimic::nn::Adam: elements [" + std::to_string(first) + ", " + std::to_string(last) + ") of parameter " +
                    std::to_string(i) + " ('" + p.name + "'), which has " + std::to_string(p.value.size()));
      }
    }
    float* w = p.value.data() + first;
    const float* g = p.grad.data() + first;
    float* m = m_[i].data() + first;
    float* v = v_[i].data() + first;
    parallel::ForRange(options_.threads, last - first, [&](int64_t begin, int64_t end) {
      AdamPass(w + begin, g + begin, m + begin, v + begin, end - begin, s);
    });
  }
}

std::vector<std::pair<std::string, const Matrix*>> Adam::State() const {
  std::vector<std::pair<std::string, const Matrix*>> out;
  for (size_t i = 0; i < params_.size(); ++i) {
    out.emplace_back("adam.m." + std::to_string(i), &m_[i]);
    out.emplace_back("adam.v." + std::to_string(i), &v_[i]);
  }
  return out;
}

void Adam::SetState(int64_t steps, const std::vector<std::pair<std::string, Matrix>>& state) {
  for (const auto& [name, value] : state) {
    for (size_t i = 0; i < params_.size(); ++i) {
      if (name == "adam.m." + std::to_string(i) || name == "adam.v." + std::to_string(i)) {
        Matrix& target = name[5] == 'm' ? m_[i] : v_[i];
        if (value.rows() != target.rows() || value.cols() != target.cols()) {
          throw Error("Adam state '" + name + "' has the wrong shape");
        }
        target = value;
      }
    }
  }
  t_ = steps;
}

double GradientSum::Sum(const Collective& job, const std::vector<Parameter*>& params, double weight,
                        std::vector<double*> extras) {
  if (job.size() == 1) {
    if (!(weight > 0)) throw Error("mimic::nn: a training step with no samples");
    return weight;
  }
  size_t n = 0;
  for (Parameter* p : params) {
    p->MaterializeGrad();
    n += size_t(p->grad.size());
  }
  buffer_.resize(n + extras.size() + 1);
  const float w = float(weight);
  size_t at = 0;
  for (const Parameter* p : params) {
    const float* g = p->grad.data();
    const size_t k = size_t(p->grad.size());
    if (w == 0) {
      std::fill(buffer_.begin() + long(at), buffer_.begin() + long(at + k), 0.0f);
    } else {
      for (size_t i = 0; i < k; ++i) buffer_[at + i] = w * g[i];
    }
    at += k;
  }
  for (double* e : extras) buffer_[at++] = w == 0 ? 0.0f : float(*e * weight);
  buffer_[at] = w;
  job.AllreduceSum(buffer_.data(), buffer_.size());
  const float total = buffer_[at];
  if (!(total > 0)) throw Error("mimic::nn: a training step with no samples on any of the " + std::to_string(job.size()) + " ranks");
  const float inv = 1.0f / total;
  at = 0;
  for (Parameter* p : params) {
    float* g = p->grad.data();
    const size_t k = size_t(p->grad.size());
    for (size_t i = 0; i < k; ++i) g[i] = buffer_[at + i] * inv;
    at += k;
  }
  for (double* e : extras) *e = double(buffer_[at++]) * inv;
  return total;
}

ShardedAdam::ShardedAdam(const Collective& job, Adam& adam, size_t min_shard) : job_(job), adam_(adam) {
  for (const Parameter* p : adam_.params_) {
    const size_t n = size_t(p->value.size());
    const bool shard = job_.size() > 1 && n >= min_shard;
    sharded_.push_back(shard);
    const auto [lo, hi] = shard ? Collective::Shard(n, job_.rank(), job_.size()) : std::pair<size_t, size_t>{0, n};
    ranges_.emplace_back(int64_t(lo), int64_t(hi));
  }
}

void ShardedAdam::SumGradients(std::vector<float*> extras) {
  if (job_.size() == 1) return;
  std::vector<std::pair<float*, size_t>> small;
  for (size_t i = 0; i < adam_.params_.size(); ++i) {
    Parameter& p = *adam_.params_[i];
    p.MaterializeGrad();  // a rank with no frames in this step brings zeros
    if (sharded_[i]) {
      job_.ReduceScatterSum(p.grad.data(), size_t(p.grad.size()));
    } else {
      small.emplace_back(p.grad.data(), size_t(p.grad.size()));
    }
  }
  for (float* e : extras) small.emplace_back(e, 1);
  job_.AllreduceSumEach(small, std::numeric_limits<size_t>::max());  // all in one packed sum
}

void ShardedAdam::Step() {
  adam_.Step(ranges_);
  if (job_.size() == 1) return;
  for (size_t i = 0; i < adam_.params_.size(); ++i) {
    if (sharded_[i]) job_.AllGather(adam_.params_[i]->value.data(), size_t(adam_.params_[i]->value.size()));
  }
}

void ShardedAdam::GatherState() {
  if (job_.size() == 1) return;
  for (size_t i = 0; i < adam_.params_.size(); ++i) {
    if (!sharded_[i]) continue;
    job_.AllGather(adam_.m_[i].data(), size_t(adam_.m_[i].size()));
    job_.AllGather(adam_.v_[i].data(), size_t(adam_.v_[i].size()));
  }
}

void BroadcastParameters(const Collective& job, const std::vector<Parameter*>& params, int root) {
  if (job.size() == 1) return;
  for (Parameter* p : params) job.Broadcast(p->value.data(), size_t(p->value.size()) * sizeof(float), root);
}

uint64_t HashParameters(const std::vector<Parameter*>& params) {
  uint64_t h = HashBytes(nullptr, 0);
  for (const Parameter* p : params) h = HashBytes(p->value.data(), size_t(p->value.size()) * sizeof(float), h);
  return h;
}

}  // namespace mimic::nn
