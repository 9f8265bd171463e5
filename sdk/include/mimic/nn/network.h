// Network: a sequence of layers with its activations kept for the backward pass; weights files
// with a versioned header, the layer description and a checksum, written atomically.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "mimic/nn/layers.h"

namespace mimic::nn {

class Network {
 public:
  Network() = default;
  Network(const Network&) = delete;
  Network& operator=(const Network&) = delete;

  // Appends a layer; returns it for configuration.
  template <class L, class... Args>
  L& Add(Args&&... args) {
    layers_.push_back(std::make_unique<L>(std::forward<Args>(args)...));
    return static_cast<L&>(*layers_.back());
  }
  // Checks every layer's shape for `input`; throws mimic::Error naming the layer that does not
  // fit. Must be called once, after the last Add.
  void Build(const Shape& input);
  void Initialize(uint64_t seed);

  // Runs every layer; the result stays valid until the next Forward. Allocates only when the
  // batch size changes.
  const Tensor& Forward(const Tensor& input);
  // Back-propagates d loss / d output (same shape as the last Forward's output), accumulating
  // every parameter's gradient. With `input_gradient`, also returns d loss / d input (valid
  // until the next Backward): what DDPG's actor update needs from the critic.
  const Tensor* Backward(const Tensor& grad_output, bool input_gradient = false);
  // Back-propagates d loss / d output to d loss / d input (returned; valid until the next
  // Backward) without any parameter's gradient: every Parameter's `grad` and `grad_is_zero` stay
  // as they were. For a network whose input gradient is wanted and whose weights are not being
  // trained by this loss (DDPG's actor update through the critic; an adversarial input; a
  // saliency map): Linear skips its weight and bias products (a third of its backward's work),
  // and a layer with no such path (Conv2d, a plugin's own layer) computes them into its
  // parameters' gradients, which are then put back as they were (the same input gradient, no
  // time saved). The input gradient is bit for bit Backward(grad_output, true)'s.
  const Tensor& BackwardInput(const Tensor& grad_output);
  // Gradients count as zero again: flagged, not written (Parameter::grad_is_zero); the next
  // Backward writes them, a later one adds.
  void ZeroGrad();
  // Lets the layers share a batch among this many threads (and ZeroGrad, SoftUpdateFrom their
  // passes over the weights); 1 by default. The same thread count gives the same results;
  // another may differ in the last bits (the products' sum order).
  void SetThreads(int threads);
  int threads() const { return threads_; }
  // Every layer's product precision (Layer::SetPrecision); throws mimic::Error, changing nothing,
  // when this CPU cannot run it.
  void SetPrecision(Precision precision);

  std::vector<Parameter*> Parameters();
  size_t layer_count() const { return layers_.size(); }
  const Layer& layer(size_t i) const { return *layers_.at(i); }
  Layer& layer(size_t i) { return *layers_.at(i); }
  // The input shape of layer i; layer_shape(layer_count()) is the output shape.
  const Shape& layer_shape(size_t i) const { return shapes_.at(i); }
  int64_t ParameterCount();
  const Shape& input_shape() const { return input_shape_; }
  const Shape& output_shape() const { return output_shape_; }
  // "in 3x64x64 | conv(3->16,k5,s1,p2) | relu | ...": what a weights file must match.
  std::string Describe() const;
  // Multiply-adds of one sample's forward pass.
  int64_t ForwardMacs() const;
  // Layers the last Forward ran fused into a convolution (a ReLU, a ReLU and a 2x2 max-pool:
  // Conv2d::ForwardFused, on oneDNN's kernels), 0 when none was.
  int fused_layers() const;

  // Weights to `path` (atomically), and back. Load refuses a file from another architecture,
  // or a corrupt or truncated one, with a mimic::Error naming the file.
  void Save(const std::filesystem::path& path) const;
  void Load(const std::filesystem::path& path);

  // Copies the values of another network of the same architecture (target networks).
  void CopyFrom(Network& other);
  // value = tau * other + (1 - tau) * value, for every parameter (soft target updates).
  void SoftUpdateFrom(Network& other, float tau);

 private:
  std::vector<std::unique_ptr<Layer>> layers_;
  std::vector<Shape> shapes_;  // input shape of each layer, then the output shape
  Shape input_shape_, output_shape_;
  const Tensor* BackwardPass(const Tensor& grad_output, bool input_gradient, bool parameter_gradients);
  std::vector<Tensor> activations_;  // activations_[i] = output of layer i
  std::vector<Tensor> grads_;        // gradients w.r.t. activations
  static constexpr int kLinearRelu = -2;  // in fusable_ and fused_: a Linear and the ReLU after it
  std::vector<int> fusable_;         // per layer: a run of this many layers Conv2d can fuse, kLinearRelu, or 0
  std::vector<int> fused_;           // the same, for the runs the last Forward fused
  std::vector<char> handed_;         // per layer: a fused run that took its input in the kernels' layout
  Tensor input_grad_;
  const Tensor* last_input_ = nullptr;
  bool built_ = false;
  int threads_ = 1;
};

}  // namespace mimic::nn
