#include "mimic/nn/network.h"

#include <optional>
#include <utility>

#include "mimic/error.h"
#include "mimic/nn/blob_file.h"
#include "parallel.h"

namespace mimic::nn {

void Network::Build(const Shape& input) {
  if (layers_.empty()) throw Error("Network::Build: the network has no layers");
  shapes_.assign(1, input);
  for (size_t i = 0; i < layers_.size(); ++i) {
    try {
      shapes_.push_back(layers_[i]->OutputShape(shapes_.back()));
    } catch (const Error& e) {
      throw Error("layer " + std::to_string(i) + ": " + e.what());
    }
  }
  input_shape_ = input;
  output_shape_ = shapes_.back();
  activations_.assign(layers_.size(), Tensor());
  grads_.assign(layers_.size(), Tensor());
  // Runs the layers can do as one (Conv2d::ForwardFused): a convolution, its ReLU and a 2x2
  // max-pool (3), or a convolution and its ReLU (2).
  fusable_.assign(layers_.size(), 0);
  fused_.assign(layers_.size(), 0);
  for (size_t i = 0; i + 1 < layers_.size(); ++i) {
    if (dynamic_cast<Conv2d*>(layers_[i].get()) == nullptr || dynamic_cast<ReLU*>(layers_[i + 1].get()) == nullptr) continue;
    const auto* pool = i + 2 < layers_.size() ? dynamic_cast<MaxPool2d*>(layers_[i + 2].get()) : nullptr;
    fusable_[i] = pool != nullptr && pool->window() == 2 ? 3 : 2;
  }
  // A Linear and its ReLU (Linear::ForwardRelu): marked kLinearRelu, run whenever it is met.
  for (size_t i = 0; i + 1 < layers_.size(); ++i) {
    if (dynamic_cast<Linear*>(layers_[i].get()) != nullptr && dynamic_cast<ReLU*>(layers_[i + 1].get()) != nullptr) {
      fusable_[i] = kLinearRelu;
    }
  }
  built_ = true;
}

void Network::Initialize(uint64_t seed) {
  std::mt19937_64 rng(seed);
  for (auto& l : layers_) l->Initialize(rng);
}

const Tensor& Network::Forward(const Tensor& input) {
  if (!built_) throw Error("Network::Forward before Build");
  if (input.shape != input_shape_) {
    throw Error("Network::Forward: input is " + input.shape.ToString() + ", the network takes " +
                input_shape_.ToString());
  }
  const Tensor* x = &input;
  fused_.assign(layers_.size(), 0);
  handed_.assign(layers_.size(), 0);
  Conv2d* deferred = nullptr;  // a fused run's convolution whose pooled output is still in its layout
  for (size_t i = 0; i < layers_.size(); ++i) {
    if (fusable_[i] > 0) {
      // Conv2d, ReLU (, MaxPool2d): the last one's output, the others' left empty. A pool's
      // output feeding another fused run stays in the kernels' layout when that run can take it.
      const size_t last = i + size_t(fusable_[i]) - 1;
      const bool pool = fusable_[i] == 3;
      const bool defer = pool && last + 1 < layers_.size() && fusable_[last + 1] > 0;
      auto& conv = static_cast<Conv2d&>(*layers_[i]);
      // The convolution writes `deferred`'s output itself when it does not take it.
      const int r = conv.ForwardFused(*x, activations_[last], pool, deferred, defer);
      deferred = nullptr;
      if (r > 0) {
        handed_[i] = r == 2;
        deferred = defer ? &conv : nullptr;
        fused_[i] = fusable_[i];
        x = &activations_[last];
        i = last;
        continue;
      }
    }
    if (deferred != nullptr) {
      deferred->FinishFusedOutput(activations_[i - 1]);
      deferred = nullptr;
    }
    if (fusable_[i] == kLinearRelu) {
      // The ReLU's output only: activations_[i] (the product) stays empty.
      static_cast<Linear&>(*layers_[i]).ForwardRelu(*x, activations_[i + 1], threads_);
      fused_[i] = kLinearRelu;
      x = &activations_[++i];
      continue;
    }
    layers_[i]->Forward(*x, activations_[i]);
    x = &activations_[i];
  }
  if (deferred != nullptr) deferred->FinishFusedOutput(activations_.back());
  last_input_ = &input;
  return activations_.back();
}

const Tensor* Network::Backward(const Tensor& grad_output, bool input_gradient) {
  return BackwardPass(grad_output, input_gradient, true);
}

const Tensor& Network::BackwardInput(const Tensor& grad_output) { return *BackwardPass(grad_output, true, false); }

namespace {
// A layer's parameters' gradients (and zero flags) kept over a Backward that must not change them.
class KeepGradients {
 public:
  explicit KeepGradients(std::vector<Parameter*> params) : params_(std::move(params)) {
    for (Parameter* p : params_) kept_.emplace_back(p->grad, p->grad_is_zero);
  }
  ~KeepGradients() {
    for (size_t k = 0; k < params_.size(); ++k) {
      params_[k]->grad.swap(kept_[k].first);
      params_[k]->grad_is_zero = kept_[k].second;
    }
  }
  KeepGradients(const KeepGradients&) = delete;
  KeepGradients& operator=(const KeepGradients&) = delete;

 private:
  std::vector<Parameter*> params_;
  std::vector<std::pair<Matrix, bool>> kept_;
};
}  // namespace

const Tensor* Network::BackwardPass(const Tensor& grad_output, bool input_gradient, bool parameter_gradients) {
  if (last_input_ == nullptr) throw Error("Network::Backward before Forward");
  const Tensor* g = &grad_output;
  Conv2d* grad_from = nullptr;  // a fused run that left this one's output gradient in its layout
  for (size_t i = layers_.size(); i-- > 0;) {
    size_t first = i;  // the first layer of a fused run that ends at i
    for (size_t k = 1; k < 3 && k <= i; ++k) {
      if (fused_[i - k] == int(k) + 1) first = i - k;
    }
    // The ReLU of a fused Linear, ReLU pair masks by its output (> 0 exactly where its input is).
    const Tensor& in = first == 0 ? *last_input_ : fused_[first - 1] == kLinearRelu ? activations_[first] : activations_[first - 1];
    Tensor* grad_in = first == 0 ? (input_gradient ? &input_grad_ : nullptr) : &grads_[first - 1];
    if (first != i) {
      // The run before, when this one took its output: handed the input gradient the same way.
      Conv2d* to = handed_[first] && first >= 3 && fused_[first - 3] == 3 ? static_cast<Conv2d*>(layers_[first - 3].get())
                                                                          : nullptr;
      auto& conv = static_cast<Conv2d&>(*layers_[first]);
      std::optional<KeepGradients> keep;
      if (!parameter_gradients) keep.emplace(conv.Parameters());
      const bool left = conv.BackwardFused(in, *g, grad_in, fused_[first] == 3, grad_from, to);
      grad_from = left ? &conv : nullptr;
      i = first;
    } else if (i > 0 && fused_[i - 1] == kLinearRelu && g == &grads_[i]) {
      // A fused pair's ReLU masks the gradient the layer after it wrote, in place (elementwise:
      // the same values), and the Linear reads it there.
      layers_[i]->Backward(in, activations_[i], grads_[i], &grads_[i]);
      continue;
    } else if (parameter_gradients) {
      layers_[i]->Backward(in, activations_[i], *g, grad_in);
    } else if (auto* linear = dynamic_cast<Linear*>(layers_[i].get())) {
      if (grad_in == nullptr) break;  // nothing below needs a gradient
      linear->BackwardInput(in, *g, grad_in);
    } else {
      KeepGradients keep(layers_[i]->Parameters());
      layers_[i]->Backward(in, activations_[i], *g, grad_in);
    }
    g = grad_in;
  }
  return input_gradient ? &input_grad_ : nullptr;
}

void Network::SetThreads(int threads) {
  threads_ = std::max(1, threads);
  for (auto& l : layers_) l->SetThreads(threads);
}

void Network::SetPrecision(Precision precision) {
  for (auto& l : layers_) l->SetPrecision(precision);
}

// No pass over the gradients: each is flagged, and the next Backward writes it (Parameter).
void Network::ZeroGrad() {
  for (auto& l : layers_) {
    for (Parameter* p : l->Parameters()) p->grad_is_zero = true;
  }
}

int Network::fused_layers() const {
  int n = 0;
  for (int f : fused_) n += f > 0 ? f - 1 : 0;
  return n;
}

std::vector<Parameter*> Network::Parameters() {
  std::vector<Parameter*> out;
  for (auto& l : layers_) {
    for (Parameter* p : l->Parameters()) {
      p->MaterializeGrad();  // a ZeroGrad with no Backward since: the zeros, for whoever reads them
      out.push_back(p);
    }
  }
  return out;
}

int64_t Network::ParameterCount() {
  int64_t n = 0;
  for (Parameter* p : Parameters()) n += p->value.size();
  return n;
}

std::string Network::Describe() const {
  std::string d = "in " + input_shape_.ToString();
  for (const auto& l : layers_) d += " | " + l->Describe();
  return d;
}

int64_t Network::ForwardMacs() const {
  int64_t macs = 0;
  for (size_t i = 0; i < layers_.size(); ++i) {
    const std::string d = layers_[i]->Describe();
    if (d.rfind("conv", 0) == 0 || d.rfind("linear", 0) == 0) {
      // weight rows x cols per output position
      auto* layer = const_cast<Layer*>(layers_[i].get());
      const Matrix& w = layer->Parameters()[0]->value;
      macs += int64_t(w.rows()) * w.cols() * shapes_[i + 1].h * shapes_[i + 1].w;
    }
  }
  return macs;
}

namespace {
std::string ParamName(size_t index, const Parameter& p) { return std::to_string(index) + "." + p.name; }
}  // namespace

void Network::Save(const std::filesystem::path& path) const {
  std::vector<std::pair<std::string, const Matrix*>> blobs;
  size_t index = 0;
  for (const auto& l : layers_) {
    for (Parameter* p : l->Parameters()) blobs.emplace_back(ParamName(index, *p), &p->value);
    ++index;
  }
  SaveBlobFile(path, "weights", Describe(), blobs);
}

void Network::Load(const std::filesystem::path& path) {
  const BlobFile file = LoadBlobFile(path);
  if (file.description != Describe()) {
    throw Error(path.string() + ": these weights are for the network \"" + file.description +
                "\", not for \"" + Describe() + "\"");
  }
  size_t index = 0;
  for (auto& l : layers_) {
    for (Parameter* p : l->Parameters()) {
      const std::string name = ParamName(index, *p);
      const Matrix* m = file.Find(name);
      if (m == nullptr) throw Error(path.string() + ": no array '" + name + "'");
      if (m->rows() != p->value.rows() || m->cols() != p->value.cols()) {
        throw Error(path.string() + ": array '" + name + "' is " + std::to_string(m->rows()) + "x" +
                    std::to_string(m->cols()) + ", expected " + std::to_string(p->value.rows()) +
                    "x" + std::to_string(p->value.cols()));
      }
      p->value = *m;
    }
    ++index;
  }
}

void Network::CopyFrom(Network& other) {
  if (other.Describe() != Describe()) throw Error("Network::CopyFrom: different architectures");
  auto mine = Parameters(), theirs = other.Parameters();
  for (size_t i = 0; i < mine.size(); ++i) mine[i]->value = theirs[i]->value;
}

void Network::SoftUpdateFrom(Network& other, float tau) {
  auto mine = Parameters(), theirs = other.Parameters();
  for (size_t i = 0; i < mine.size(); ++i) {
    float* w = mine[i]->value.data();
    const float* o = theirs[i]->value.data();
    parallel::ForRange(threads_, mine[i]->value.size(), [&](int64_t b, int64_t e) {
      Eigen::Map<Eigen::ArrayXf> a(w + b, e - b);
      a = tau * Eigen::Map<const Eigen::ArrayXf>(o + b, e - b) + (1.0f - tau) * a;
    });
  }
}

}  // namespace mimic::nn
