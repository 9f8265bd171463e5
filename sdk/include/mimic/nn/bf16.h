// Inference in bfloat16: a network's convolutions and fully connected layers run on AVX512_BF16
// dot products (each instruction does twice the multiply-adds of an fp32 FMA, and the weights are
// half the bytes), accumulating in fp32; the other layers (ReLU, pooling, Flatten, Tanh) run as
// they do in fp32. Inputs of those layers and their weights are rounded to bfloat16 (8 bits of
// mantissa), so outputs differ from fp32 by about 1e-2 relative: for estimators and policies that
// read an arg-max or an action, not for training (Backward stays fp32, on the Network).
#pragma once

#include <cstdint>
#include <vector>

#include "mimic/nn/network.h"

namespace mimic::nn {

// True when this build has the bf16 kernels and this CPU runs them (AVX512_BF16).
bool Bf16Available();

// Rounds to bfloat16 and back (round to nearest even), as the kernels round their operands.
float RoundToBf16(float x);

// A bf16 copy of a built network's weights and the kernels that run it. It reads the weights once;
// call Refresh after they change (training steps, Load, CopyFrom): it does not see them change.
// The other layers it runs are the network's own (max-pooling keeps its arg-max there), so do
// not call Forward between the network's Forward and its Backward.
class Bf16Inference {
 public:
  // Throws mimic::Error when !Bf16Available(), naming what the CPU lacks.
  explicit Bf16Inference(Network& net);
  Bf16Inference(const Bf16Inference&) = delete;
  Bf16Inference& operator=(const Bf16Inference&) = delete;
  ~Bf16Inference();

  void Refresh();
  // Any batch size (samples run one at a time); the result stays valid until the next Forward.
  // Allocates nothing once sized.
  const Tensor& Forward(const Tensor& input);

  struct Step;  // one layer's packed weights and geometry (defined in bf16.cc)

 private:
  Network& net_;
  std::vector<Step> steps_;
  std::vector<Tensor> activations_;
  std::vector<uint32_t> cols_;    // packed im2col block: bf16 pairs of taps
  std::vector<uint16_t> pairs_;   // a fully connected layer's input in bf16
};

}  // namespace mimic::nn
