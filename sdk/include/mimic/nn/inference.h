// One sample's forward pass in fp32, planned once: what a perception loop runs every frame (the
// imitation CNN's Locate). On the oneDNN paths (kernels.h) the network's layers become one chain
// of inference primitives whose activations stay in the blocked layouts the kernels want (no
// conversion to mimic's layout between a convolution and the next), each ReLU after a
// convolution or a fully connected layer is applied as that layer writes its output, the
// convolutions' weights are reordered once, and a large fully connected layer reads only the
// weights of its non-zero inputs (after a ReLU about half of them: the layer is bound by the
// speed its 8 MB of weights come from memory). Results equal Network::Forward's to float
// rounding (the products' sum order).
//
// Like Bf16Inference it reads the weights once: call Refresh after they change (training steps,
// Load, CopyFrom). Batches of other sizes, the Eigen path and networks with a layer it does not
// plan run Network::Forward itself.
#pragma once

#include <memory>

#include "mimic/nn/network.h"

namespace mimic::nn {

class Inference {
 public:
  // `net` must be built and outlive this object.
  explicit Inference(Network& net);
  Inference(const Inference&) = delete;
  Inference& operator=(const Inference&) = delete;
  ~Inference();

  void Refresh();
  // The result stays valid until the next Forward. The chain is planned at the first sample;
  // after that nothing is allocated.
  const Tensor& Forward(const Tensor& input);
  // True when one sample runs the planned chain (false: Network::Forward). Plans it if not yet.
  bool planned();

  struct Plan;  // the chain (inference.cc)

 private:
  void MakePlan();
  Network& net_;
  std::unique_ptr<Plan> plan_;
  bool tried_ = false;
  bool stale_ = true;
};

}  // namespace mimic::nn
