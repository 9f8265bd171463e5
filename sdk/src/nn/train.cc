#include "mimic/nn/train.h"

#include <algorithm>
#include <cmath>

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

void Adam::Step() {
  ++t_;
  const float b1 = float(options_.beta1), b2 = float(options_.beta2);
  const float correction1 = 1.0f - std::pow(b1, float(t_));
  const float correction2 = 1.0f - std::pow(b2, float(t_));
  const float step = float(options_.learning_rate) * std::sqrt(correction2) / correction1;
  const float eps = float(options_.epsilon) * std::sqrt(correction2);
  const float decay = float(options_.weight_decay);
  const float keep1 = 1.0f - b1, keep2 = 1.0f - b2;
  // One pass over each parameter's four arrays (value, gradient, moments): the optimiser reads and
  // writes ~35 MB per step for the CNN's 2.2 M weights, so passes cost more than arithmetic.
  // (The arrays as restrict pointers of the loop's own: through the lambda's captures GCC sees
  // possible aliasing and keeps it scalar.)
  const auto update = [=](float* __restrict w, float* __restrict g, float* __restrict m, float* __restrict v,
                          int64_t n) {
    if (decay > 0) {
      for (int64_t k = 0; k < n; ++k) g[k] += decay * w[k];
    }
    for (int64_t k = 0; k < n; ++k) {
      m[k] = b1 * m[k] + keep1 * g[k];
      v[k] = b2 * v[k] + keep2 * (g[k] * g[k]);
      w[k] -= step * m[k] / (std::sqrt(v[k]) + eps);
    }
  };
  for (size_t i = 0; i < params_.size(); ++i) {
    Parameter& p = *params_[i];
    float* w = p.value.data();
    float* g = p.grad.data();
    float* m = m_[i].data();
    float* v = v_[i].data();
    parallel::ForRange(options_.threads, p.value.size(), [&](int64_t begin, int64_t end) {
      update(w + begin, g + begin, m + begin, v + begin, end - begin);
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
  for (const Parameter* p : params) n += size_t(p->grad.size());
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
