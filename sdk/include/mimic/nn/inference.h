// One sample's forward pass in fp32 or bf16, planned once: what a perception loop runs every frame (the
// imitation CNN's Locate). On the oneDNN paths (kernels.h) the network's layers become one chain
// of inference primitives whose activations stay in the blocked layouts the kernels want (no
// conversion to mimic's layout between a convolution and the next), each ReLU after a
// convolution or a fully connected layer is applied as that layer writes its output, the
// convolutions' weights are reordered once, and a large fully connected layer reads only the
// weights of its non-zero inputs (after a ReLU about half of them: the layer is bound by the
// speed its 8 MB of weights come from memory). Results equal Network::Forward's to float
// rounding (the products' sum order).
//
// In bf16 (Precision::kBf16) on the AMX path (kernels.h) the same chain runs with bf16
// activations: the convolutions on AMX tiles with fp32 sums and bf16 outputs, pooling on bf16,
// and the large fully connected layer reading the bf16 weights (packed once, by Refresh) of its
// non-zero inputs, the last convolution's bf16 output in mimic's order. Small fully connected
// layers stay fp32. Results are as Bf16Inference's (operands rounded to bf16: about 1e-2
// relative to fp32). Without AMX, bf16 runs Bf16Inference (mimic's VDPBF16PS kernels), and any
// batch size other than one does too.
//
// Like Bf16Inference it reads the weights once: call Refresh after they change (training steps,
// Load, CopyFrom). In fp32, batches of other sizes, the Eigen path and networks with a layer it
// does not plan run Network::Forward itself.
#pragma once

#include <memory>
#include <string>

#include "mimic/nn/bf16.h"
#include "mimic/nn/network.h"

namespace mimic::nn {

class Inference {
 public:
  // `net` must be built and outlive this object. kBf16 throws mimic::Error when !Bf16Available(),
  // naming what the CPU lacks.
  explicit Inference(Network& net, Precision precision = Precision::kFp32);
  Inference(const Inference&) = delete;
  Inference& operator=(const Inference&) = delete;
  ~Inference();

  void Refresh();
  // The result stays valid until the next Forward. The chain is planned at the first sample;
  // after that nothing is allocated.
  const Tensor& Forward(const Tensor& input);
  // True when one sample runs the planned chain (false: Network::Forward, or in bf16
  // Bf16Inference). Plans it if not yet.
  bool planned();
  // The planned chain's steps in order, for logs and tests, e.g. "reorder > convolution(brgconv:
  // avx512_core) > pool16 > ... > sparse_linear(16384->128, relu) > linear(128->25)"; "network"
  // when Network::Forward runs (or "bf16_inference"). Plans it if not yet.
  std::string Describe();
  Precision precision() const { return precision_; }

  struct Plan;  // the chain (inference.cc)

 private:
  void MakePlan();
  Network& net_;
  Precision precision_;
  std::unique_ptr<Plan> plan_;
  std::unique_ptr<Bf16Inference> bf16_;  // bf16 where the chain is not planned
  bool tried_ = false;
  bool stale_ = true;
};

}  // namespace mimic::nn
