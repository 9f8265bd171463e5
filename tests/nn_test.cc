// mimic::nn: every layer's gradient against central finite differences, losses, Adam, and
// weights files (round trip, refusal of corrupt, truncated and mismatching files).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <random>

#include <mimic/error.h>
#include <mimic/nn/bf16.h>
#include <mimic/nn/blob_file.h>
#include <mimic/nn/inference.h>
#include <mimic/nn/kernels.h>
#include <mimic/nn/network.h>
#include <mimic/nn/train.h>

namespace mimic::nn {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

void Randomize(Matrix& m, std::mt19937_64& rng, float scale = 1.0f) {
  std::normal_distribution<float> d(0.0f, scale);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = d(rng);
}

// Loss = sum(out .* r) for a fixed random r: its gradient w.r.t. out is r.
double Loss(Network& net, const Tensor& x, const Matrix& r) {
  return double((net.Forward(x).m.array() * r.array()).sum());
}

// Checks d loss / d parameter for every parameter entry (or a sample of them) and
// d loss / d input through a leading identity-like probe, with central differences.
// `eps` is small where ReLU or max-pool kinks could be crossed by the perturbation.
void CheckGradients(Network& net, Tensor x, double tolerance, float eps = 1e-2f) {
  std::mt19937_64 rng(7);
  const Tensor& y = net.Forward(x);
  Matrix r(y.m.rows(), y.m.cols());
  Randomize(r, rng);
  net.ZeroGrad();
  net.Forward(x);
  Tensor grad;
  grad.Resize(y.n, y.shape);
  grad.m = r;
  net.Backward(grad);
  int checked = 0;
  for (Parameter* p : net.Parameters()) {
    const Eigen::Index step = std::max<Eigen::Index>(1, p->value.size() / 40);
    for (Eigen::Index i = 0; i < p->value.size(); i += step) {
      const float saved = p->value.data()[i];
      p->value.data()[i] = saved + eps;
      const double up = Loss(net, x, r);
      p->value.data()[i] = saved - eps;
      const double down = Loss(net, x, r);
      p->value.data()[i] = saved;
      const double numeric = (up - down) / (2 * eps);
      const double analytic = p->grad.data()[i];
      const double scale = std::max({1.0, std::abs(numeric), std::abs(analytic)});
      EXPECT_NEAR(analytic, numeric, tolerance * scale) << p->name << "[" << i << "] of " << net.Describe();
      ++checked;
    }
  }
  EXPECT_GT(checked, 0);
}

// n samples of shape s, each value from N(0, 1) with the seed: an input, or an output gradient
// (RandomInput(x.n, net.output_shape(), seed)).
Tensor RandomInput(int n, Shape s, uint64_t seed) {
  std::mt19937_64 rng(seed);
  Tensor x;
  x.Resize(n, s);
  Randomize(x.m, rng);
  return x;
}

TEST(Gradients, Conv2dWithPaddingAndStride) {
  Network net;
  net.Add<Conv2d>(2, 3, 3, 1, 1);
  net.Add<Conv2d>(3, 2, 3, 2, 0);
  net.Build({2, 7, 7});
  net.Initialize(1);
  CheckGradients(net, RandomInput(3, {2, 7, 7}, 2), 2e-2);
}

// A layer big enough for im2col to work in several row blocks (the CNN's second layer): its
// weight and input gradients, through a probe, against central differences.
TEST(Gradients, Conv2dInRowBlocks) {
  Network net;
  net.Add<Conv2d>(16, 16, 1, 1, 0);  // the probe: its weight gradient checks the next layer's input gradient
  net.Add<Conv2d>(16, 2, 5, 1, 2);   // 32 wide: 12,800 floats of columns per output row, blocks of 5 rows
  net.Build({16, 12, 32});           // 5 + 5 + 2 rows
  net.Initialize(4);
  // Both layers are linear, so a large step has no kink to cross and keeps float rounding small.
  CheckGradients(net, RandomInput(2, {16, 12, 32}, 5), 1e-2, 0.1f);
}

// A batch shared among threads: outputs and input gradients bit for bit (each sample is one
// thread's), weight gradients to float rounding (per-thread sums added in thread order), and the
// same thread count twice gives the same bits.
TEST(Gradients, Conv2dSharedAmongThreadsGivesTheSameResults) {
  const auto run = [](int threads, Matrix* out, Matrix* input_grad, std::vector<Matrix>* grads) {
    Network net;  // big enough to be shared (>= 8 M multiply-adds per thread): 19 M and 74 M
    net.Add<Conv2d>(3, 16, 5, 1, 2);
    net.Add<ReLU>();
    net.Add<Conv2d>(16, 32, 3, 1, 1);
    net.Build({3, 48, 48});
    net.Initialize(5);
    net.SetThreads(threads);
    const Tensor x = RandomInput(7, {3, 48, 48}, 8);  // 7 samples: uneven shares
    *out = net.Forward(x).m;
    const Tensor g = RandomInput(x.n, net.output_shape(), 2);  // the output gradient
    net.ZeroGrad();
    *input_grad = net.Backward(g, true)->m;
    grads->clear();
    for (Parameter* p : net.Parameters()) grads->push_back(p->grad);
  };
  Matrix out1, in1, out2, in2, out2b, in2b;
  std::vector<Matrix> g1, g2, g2b;
  run(1, &out1, &in1, &g1);
  run(2, &out2, &in2, &g2);
  run(2, &out2b, &in2b, &g2b);
  EXPECT_EQ(out1, out2);
  EXPECT_EQ(in1, in2);
  ASSERT_EQ(g1.size(), g2.size());
  for (size_t i = 0; i < g1.size(); ++i) {
    EXPECT_LT((g1[i] - g2[i]).cwiseAbs().maxCoeff(), 1e-4f * (1.0f + g1[i].cwiseAbs().maxCoeff())) << "parameter " << i;
    EXPECT_GT(g1[i].cwiseAbs().maxCoeff(), 0.0f);
    EXPECT_EQ(g2[i], g2b[i]) << "parameter " << i;
  }
  // The weight gradients were summed in two parts: not the same bits as one thread's sum. mimic's
  // own kernels (eigen) share the batch and add the threads' parts; on the oneDNN paths the
  // primitive shares it, and its AVX-512 and AMX backward-weights convolutions reduce per thread
  // too, but its AVX2 one (MIMIC_NN_ISA=avx2, or a CPU without AVX-512) reduces in an order that
  // does not depend on the thread count: the same bits, and nothing to tell the sharing by.
  if (ActiveKernels() != Kernels::kAvx2) {
    EXPECT_NE(g1[0], g2[0]) << "the batch was not shared among threads (" << KernelsDescription() << ")";
    EXPECT_NE(g1[2], g2[2]) << "the batch was not shared among threads (" << KernelsDescription() << ")";
  }
}

// The memory-bound passes (ReLU, max-pooling of either kind, Flatten, ZeroGrad, Adam, the soft
// update) are elementwise or per channel: shared among threads they give the one-thread bits.
TEST(Gradients, ElementwisePassesSharedAmongThreadsGiveTheSameBits) {
  struct Result {
    Matrix out, input_grad;
    std::vector<Matrix> values;
  };
  const auto run = [](int threads, int window) {
    Network net;  // 6 x 16 x 48 x 48: 221,184 elements, more than two threads' minimum share
    net.Add<ReLU>();
    net.Add<MaxPool2d>(window);
    net.Add<Flatten>();
    net.Add<Linear>(16 * (48 / window) * (48 / window), 8);
    net.Add<ReLU>();
    net.Build({16, 48, 48});
    net.Initialize(3);
    Network average;
    average.Add<ReLU>();
    average.Add<MaxPool2d>(window);
    average.Add<Flatten>();
    average.Add<Linear>(16 * (48 / window) * (48 / window), 8);
    average.Add<ReLU>();
    average.Build({16, 48, 48});
    average.Initialize(4);
    net.SetThreads(threads);
    average.SetThreads(threads);
    AdamOptions options;
    options.learning_rate = 1e-5;  // small steps: the outputs stay positive, the gradients non-zero
    options.threads = threads;
    options.weight_decay = 1e-4;
    Adam adam(net.Parameters(), options);
    const Tensor x = RandomInput(6, {16, 48, 48}, 9);
    Result r;
    for (int step = 0; step < 2; ++step) {
      net.ZeroGrad();
      r.out = net.Forward(x).m;
      Tensor g;
      g.Resize(x.n, net.output_shape());
      g.m = r.out;
      r.input_grad = net.Backward(g, true)->m;
      adam.Step();
      average.SoftUpdateFrom(net, 0.1f);
    }
    for (Parameter* p : net.Parameters()) r.values.push_back(p->value);
    for (Parameter* p : average.Parameters()) r.values.push_back(p->value);
    return r;
  };
  for (const int window : {2, 3}) {
    const Result one = run(1, window), two = run(2, window);
    EXPECT_EQ(one.out, two.out) << "window " << window;
    EXPECT_EQ(one.input_grad, two.input_grad) << "window " << window;
    EXPECT_GT(one.input_grad.cwiseAbs().maxCoeff(), 0.0f);
    ASSERT_EQ(one.values.size(), two.values.size());
    for (size_t i = 0; i < one.values.size(); ++i) EXPECT_EQ(one.values[i], two.values[i]) << "parameter " << i;
  }
}

// A small layer stays on one thread whatever SetThreads says: bit for bit the one-thread result.
TEST(Gradients, ASmallConv2dStaysOnOneThread) {
  const auto grads = [](int threads) {
    Network net;
    net.Add<Conv2d>(3, 6, 5, 1, 2);
    net.Build({3, 12, 12});
    net.Initialize(5);
    net.SetThreads(threads);
    const Tensor x = RandomInput(7, {3, 12, 12}, 8);
    Tensor g;
    g.Resize(x.n, net.output_shape());
    g.m = net.Forward(x).m;
    net.ZeroGrad();
    net.Backward(g);
    return Matrix(net.Parameters()[0]->grad);
  };
  EXPECT_EQ(grads(1), grads(2));
}

TEST(Gradients, MaxPoolReluFlattenLinear) {
  Network net;
  net.Add<Conv2d>(1, 2, 3, 1, 1);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Flatten>();
  net.Add<Linear>(2 * 3 * 3, 4);
  net.Build({1, 6, 6});
  net.Initialize(3);
  CheckGradients(net, RandomInput(2, {1, 6, 6}, 4), 2e-2, 1e-3f);
}

TEST(Gradients, TanhMlp) {
  Network net;
  net.Add<Linear>(5, 8, Init::kXavier);
  net.Add<Tanh>();
  net.Add<Linear>(8, 3, Init::kXavier);
  net.Add<Tanh>();
  net.Build({5, 1, 1});
  net.Initialize(5);
  CheckGradients(net, RandomInput(4, {5, 1, 1}, 6), 1e-2);
}

// d loss / d input: the first layer's grad_in, checked by perturbing the input of a network
// whose second layer reads it (so the first layer's Backward computes it).
TEST(Gradients, InputGradientsOfEveryLayerKind) {
  for (int kind = 0; kind < 7; ++kind) {
    Network net;
    Shape in{2, 5, 5};
    net.Add<Conv2d>(2, 2, 1, 1, 0);  // a probe in front, so the layer under test gets grad_out
    switch (kind) {
      case 0: net.Add<Conv2d>(2, 3, 3, 1, 1); break;
      case 1: net.Add<MaxPool2d>(2); break;
      case 2: net.Add<ReLU>(); break;
      case 3: net.Add<Tanh>(); break;
      case 4: net.Add<Flatten>(); net.Add<Linear>(50, 3); break;
      case 5: net.Add<Conv2d>(2, 3, 5, 2, 2); break;
      case 6: net.Add<MaxPool2d>(3); break;
    }
    net.Build(in);
    net.Initialize(9);
    // The probe's weight gradient is sum over positions of input x grad_in(layer under test):
    // checking it checks the layer's input gradient.
    CheckGradients(net, RandomInput(2, in, 10 + kind), 2e-2, 1e-3f);
  }
}

// The imitation CNN's pattern at a training batch: convolutions with 16 and 32 channels (the
// layouts oneDNN blocks by 16), each followed by a ReLU and a 2x2 pool or a ReLU alone.
void BuildFusable(Network& net, int first_channels = 16) {
  net.Add<Conv2d>(3, first_channels, 5, 1, 2);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Conv2d>(first_channels, 32, 3, 1, 1);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Conv2d>(32, 16, 3, 1, 1);
  net.Add<ReLU>();
  net.Add<Flatten>();
  net.Add<Linear>(16 * 4 * 4, 20);
  net.Build({3, 16, 16});
  net.Initialize(11);
}

// Network fuses a convolution with its ReLU (and pool) on oneDNN; the same layers run one by one
// (each Layer's own Forward and Backward, the unfused path on the same kernels) give the same
// output, input gradient and parameter gradients.
// On AVX-512 and AMX (oneDNN's 16-channel blocks: layouts.h); `fused` layers are then expected
// to run fused (a CPU with AVX2 only blocks by 8: nothing is).
bool FusesOnThisPath() { return ActiveKernels() == Kernels::kAvx512 || ActiveKernels() == Kernels::kAmx; }

// The network as a user runs it: the gradients flagged zero, Forward, then Backward with the input
// gradient; its output, input gradient and every parameter's gradient (fused where it fuses).
struct NetworkPass {
  Matrix out, grad_in;
  std::vector<Matrix> grads;
};
NetworkPass ForwardBackward(Network& net, const Tensor& x, const Tensor& g) {
  NetworkPass pass;
  net.ZeroGrad();
  pass.out = net.Forward(x).m;
  pass.grad_in = net.Backward(g, true)->m;
  for (Parameter* p : net.Parameters()) pass.grads.push_back(p->grad);
  return pass;
}

// The network's layers one by one, each its own Forward and Backward (the parameters' gradients
// zeroed first, then added to): the reference the fused runs are held to. acts[i] is layer i's
// output, grad_in d loss / d x.
void LayerByLayer(Network& net, const Tensor& x, const Tensor& g, std::vector<Tensor>& acts, Tensor& grad_in) {
  acts.assign(net.layer_count(), Tensor());
  std::vector<Tensor> grads(net.layer_count());
  const Tensor* in = &x;
  for (size_t i = 0; i < net.layer_count(); ++i) {
    net.layer(i).Forward(*in, acts[i]);
    in = &acts[i];
  }
  for (Parameter* p : net.Parameters()) p->grad.setZero();
  const Tensor* go = &g;
  for (size_t i = net.layer_count(); i-- > 0;) {
    Tensor* gi = i == 0 ? &grad_in : &grads[i - 1];
    net.layer(i).Backward(i == 0 ? x : acts[i - 1], acts[i], *go, gi);
    go = gi;
  }
}

void CheckFusedMatchesLayerByLayer(Precision precision, int first_channels = 16, int fused = 5) {
  Network net;
  BuildFusable(net, first_channels);
  try {
    net.SetPrecision(precision);
  } catch (const Error& e) {
    GTEST_SKIP() << e.what();
  }
  const Tensor x = RandomInput(32, {3, 16, 16}, 12);
  const Tensor g = RandomInput(x.n, net.output_shape(), 13);  // the output gradient
  const NetworkPass fused_pass = ForwardBackward(net, x, g);
  if (FusesOnThisPath()) {
    EXPECT_EQ(net.fused_layers(), fused) << "the convolutions with their ReLUs and pools";
  }

  std::vector<Tensor> acts;
  Tensor grad_in;
  LayerByLayer(net, x, g, acts, grad_in);
  const auto close = [](const Matrix& a, const Matrix& b, const char* what) {
    ASSERT_EQ(a.rows(), b.rows()) << what;
    ASSERT_EQ(a.cols(), b.cols()) << what;
    const float scale = std::max(1e-6f, b.cwiseAbs().maxCoeff());
    EXPECT_LE((a - b).cwiseAbs().maxCoeff(), 1e-5f * scale) << what;
  };
  close(fused_pass.out, acts.back().m, "output");
  close(fused_pass.grad_in, grad_in.m, "input gradient");
  const auto params = net.Parameters();
  for (size_t k = 0; k < params.size(); ++k) close(fused_pass.grads[k], params[k]->grad, "parameter gradient");
}

TEST(Fusion, ConvolutionReluPoolMatchesTheLayersOneByOne) { CheckFusedMatchesLayerByLayer(Precision::kFp32); }

// A Linear and its ReLU run as one (Linear::ForwardRelu: the bias and the ReLU in one pass, the
// backward masking by the output): bit for bit the layers one by one, on oneDNN's sgemm (batch
// 64) and on Eigen's small products (batch 2), with a ReLU between two fused pairs' products and
// one as the last layer.
TEST(Fusion, LinearReluIsBitForBitTheLayersOneByOne) {
  for (const int n : {64, 2}) {
    Network net;
    net.Add<Linear>(40, 300);
    net.Add<ReLU>();
    net.Add<Linear>(300, 200);
    net.Add<ReLU>();
    net.Add<Linear>(200, 5);
    net.Add<ReLU>();
    net.Build({40, 1, 1});
    net.Initialize(31);
    std::mt19937_64 rng(33);
    for (Parameter* p : net.Parameters()) {
      if (p->name == "bias") Randomize(p->value, rng, 0.5f);  // He initialises them to zero
    }
    const Tensor x = RandomInput(n, {40, 1, 1}, 32);
    Tensor g;
    g.Resize(x.n, net.output_shape());
    Randomize(g.m, rng);
    const NetworkPass pass = ForwardBackward(net, x, g);
    std::vector<Tensor> acts;
    Tensor one_by_one_grad_in;
    LayerByLayer(net, x, g, acts, one_by_one_grad_in);
    EXPECT_EQ(pass.out, acts.back().m) << n;
    EXPECT_GT(pass.out.cwiseAbs().maxCoeff(), 0.0f);
    EXPECT_EQ(pass.out.minCoeff(), 0.0f) << "the last ReLU cut";
    EXPECT_EQ(pass.grad_in, one_by_one_grad_in.m) << n;
    const auto params = net.Parameters();
    for (size_t k = 0; k < params.size(); ++k) EXPECT_EQ(pass.grads[k], params[k]->grad) << params[k]->name << " " << k << " " << n;
  }
}

TEST(Fusion, Bf16ConvolutionReluPoolMatchesTheLayersOneByOne) {
  if (!Bf16Available()) GTEST_SKIP() << "this CPU has no AVX512_BF16";
  CheckFusedMatchesLayerByLayer(Precision::kBf16);
}

// A channel count oneDNN does not block by 16 (8) is not fused, and still right.
TEST(Fusion, AnUnblockedLayoutRunsTheLayersApart) { CheckFusedMatchesLayerByLayer(Precision::kFp32, 8, 3); }

// ZeroGrad only flags the gradients: the first Backward writes them, a second adds (a gradient
// reaching a parameter twice, as DDPG's critic between its two uses), and ZeroGrad starts over.
TEST(Network, ZeroGradThenBackwardWritesAndASecondBackwardAdds) {
  Network net;
  BuildFusable(net);
  net.Add<ReLU>();
  net.Add<Linear>(20, 6);  // small: Eigen's product
  net.Build({3, 16, 16});
  net.Initialize(14);
  const Tensor x = RandomInput(8, {3, 16, 16}, 15);
  const Tensor g = RandomInput(x.n, net.output_shape(), 16);  // the output gradient
  for (Parameter* p : net.Parameters()) p->grad.setConstant(1e3f);  // stale values: must not leak in
  net.ZeroGrad();
  net.Forward(x);
  net.Backward(g);
  std::vector<Matrix> once;
  for (Parameter* p : net.Parameters()) once.push_back(p->grad);
  net.Backward(g);
  auto params = net.Parameters();
  for (size_t k = 0; k < params.size(); ++k) {
    const float scale = std::max(1e-6f, once[k].cwiseAbs().maxCoeff());
    EXPECT_LE((params[k]->grad - 2.0f * once[k]).cwiseAbs().maxCoeff(), 1e-5f * scale) << params[k]->name << " " << k;
    EXPECT_GT(once[k].cwiseAbs().maxCoeff(), 0.0f);
    EXPECT_LT(once[k].cwiseAbs().maxCoeff(), 1e2f) << "the stale 1000s were added to";
  }
  net.ZeroGrad();
  net.Backward(g);
  params = net.Parameters();
  for (size_t k = 0; k < params.size(); ++k) EXPECT_EQ(params[k]->grad, once[k]) << k;
  // A step with no Backward (a rank with no frames): the gradients read through Parameters() are zeros.
  net.ZeroGrad();
  for (Parameter* p : net.Parameters()) EXPECT_EQ(p->grad.cwiseAbs().maxCoeff(), 0.0f) << p->name;
}

// BackwardInput: the input gradient of Backward(g, true), bit for bit, and no parameter's
// gradient or zero flag changed, whatever state each was in (stale values flagged as zero, a
// gradient held): fused convolutions (their gradients computed, then put back), a Linear large
// enough for oneDNN's sgemm and a small one on Eigen (their products skipped), Tanh.
TEST(Network, BackwardInputGivesTheInputGradientAndLeavesTheParametersAlone) {
  Network net;
  BuildFusable(net);
  net.Add<ReLU>();
  net.Add<Linear>(20, 300);  // 16 x 20 x 300 multiply-adds: oneDNN's sgemm
  net.Add<Tanh>();
  net.Add<Linear>(300, 6);   // 16 x 300 x 6: Eigen
  net.Add<ReLU>();
  net.Add<Linear>(6, 3);
  net.Build({3, 16, 16});
  net.Initialize(21);
  const Tensor x = RandomInput(16, {3, 16, 16}, 22);
  const Tensor g = RandomInput(x.n, net.output_shape(), 23);  // the output gradient
  net.Forward(x);
  net.ZeroGrad();
  const Matrix full = net.Backward(g, true)->m;  // writes every gradient
  std::vector<Matrix> grads;
  auto params = net.Parameters();
  for (size_t k = 0; k < params.size(); ++k) {
    // Every other layer's weight and bias (flagged together): stale values flagged as zero stay so.
    if (k / 2 % 2 == 1) params[k]->grad_is_zero = true;
    grads.push_back(params[k]->grad);
  }
  net.Forward(x);
  const Matrix input = net.BackwardInput(g).m;
  EXPECT_EQ(input, full);
  EXPECT_GT(input.cwiseAbs().maxCoeff(), 0.0f);
  for (size_t k = 0; k < params.size(); ++k) {
    EXPECT_EQ(params[k]->grad_is_zero, k / 2 % 2 == 1) << params[k]->name << " " << k;
    EXPECT_EQ(params[k]->grad, grads[k]) << params[k]->name << " " << k;
  }
  // After it, a Backward still writes where flagged and adds elsewhere.
  net.Backward(g);
  for (size_t k = 0; k < params.size(); ++k) {
    const Matrix expected = k / 2 % 2 == 1 ? grads[k] : Matrix(2.0f * grads[k]);
    const float scale = std::max(1e-6f, grads[k].cwiseAbs().maxCoeff());
    EXPECT_LE((params[k]->grad - expected).cwiseAbs().maxCoeff(), 1e-5f * scale) << params[k]->name << " " << k;
  }
  EXPECT_THROW(Network().BackwardInput(g), Error);
}

// An optimiser holds the parameters it was given once: a step after ZeroGrad with no Backward
// (imitation_cnn's rank with no frames in a batch) must see zeros, not the last step's gradients.
TEST(Adam, AStepAfterZeroGradWithoutBackwardSeesZeroGradients) {
  const auto make = [](Network& net) {
    net.Add<Linear>(12, 7);
    net.Add<ReLU>();
    net.Add<Linear>(7, 3);
    net.Build({12});
    net.Initialize(21);
  };
  Network a, b;
  make(a);
  make(b);
  const Tensor x = RandomInput(5, {12}, 22);
  const Tensor g = RandomInput(x.n, a.output_shape(), 23);  // the output gradient
  Adam adam_a(a.Parameters(), AdamOptions{}), adam_b(b.Parameters(), AdamOptions{});
  for (Network* net : {&a, &b}) {
    net->ZeroGrad();
    net->Forward(x);
    net->Backward(g);
  }
  adam_a.Step();
  adam_b.Step();
  a.ZeroGrad();
  adam_a.Step();  // reads the parameters it holds: their flags
  b.ZeroGrad();
  for (Parameter* p : b.Parameters()) p->grad.setZero();  // the zeros written out by hand
  adam_b.Step();
  const auto pa = a.Parameters(), pb = b.Parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t k = 0; k < pa.size(); ++k) EXPECT_EQ(pa[k]->value, pb[k]->value) << pa[k]->name;
}

// The layers' fast paths (im2col by valid ranges, the 2x2 pool) against nested loops that
// follow the definitions, on odd sizes, strides and paddings.
TEST(Layers, ConvolutionAndPoolingMatchTheirDefinitions) {
  struct Case { int in_c, out_c, k, stride, pad, h, w; };
  const Case cases[] = {{3, 4, 5, 1, 2, 9, 7}, {2, 3, 3, 2, 1, 8, 5}, {1, 2, 5, 2, 0, 11, 11},
                        {2, 2, 3, 3, 2, 7, 10}, {3, 5, 1, 1, 0, 4, 6},
                        {16, 3, 5, 1, 2, 30, 32}};  // im2col in blocks of 5 output rows, the last short
  for (const Case& c : cases) {
    Conv2d conv(c.in_c, c.out_c, c.k, c.stride, c.pad);
    std::mt19937_64 rng(c.k * 10 + c.stride);
    conv.Initialize(rng);
    conv.Parameters()[1]->value.setRandom();
    const Tensor x = RandomInput(2, {c.in_c, c.h, c.w}, 3);
    Tensor y;
    conv.Forward(x, y);
    const Matrix& wt = conv.Parameters()[0]->value;
    for (int s = 0; s < 2; ++s) {
      for (int o = 0; o < c.out_c; ++o) {
        for (int oy = 0; oy < y.shape.h; ++oy) {
          for (int ox = 0; ox < y.shape.w; ++ox) {
            double want = conv.Parameters()[1]->value(0, o);
            for (int ic = 0; ic < c.in_c; ++ic) {
              for (int ky = 0; ky < c.k; ++ky) {
                for (int kx = 0; kx < c.k; ++kx) {
                  const int iy = oy * c.stride - c.pad + ky, ix = ox * c.stride - c.pad + kx;
                  if (iy < 0 || iy >= c.h || ix < 0 || ix >= c.w) continue;
                  want += wt((ic * c.k + ky) * c.k + kx, o) * x.at(s, ic, iy, ix);
                }
              }
            }
            ASSERT_NEAR(y.at(s, o, oy, ox), want, 1e-4) << "k" << c.k << " s" << c.stride << " p" << c.pad;
          }
        }
      }
    }
  }
  for (int k : {2, 3}) {
    MaxPool2d pool(k);
    const Tensor x = RandomInput(2, {3, 7, 9}, 4 + k);
    Tensor y;
    pool.Forward(x, y);
    ASSERT_EQ(y.shape, (Shape{3, 7 / k, 9 / k}));
    for (int s = 0; s < 2; ++s) {
      for (int ch = 0; ch < 3; ++ch) {
        for (int oy = 0; oy < y.shape.h; ++oy) {
          for (int ox = 0; ox < y.shape.w; ++ox) {
            float want = -1e30f;
            for (int dy = 0; dy < k; ++dy) {
              for (int dx = 0; dx < k; ++dx) want = std::max(want, x.at(s, ch, oy * k + dy, ox * k + dx));
            }
            ASSERT_EQ(y.at(s, ch, oy, ox), want) << "pool " << k;
          }
        }
      }
    }
  }
}

TEST(Losses, SoftmaxCrossEntropyGradient) {
  std::mt19937_64 rng(1);
  Matrix logits(4, 5);
  Randomize(logits, rng);
  const std::vector<int> labels = {0, 3, 4, 1};
  Matrix grad;
  const double loss = SoftmaxCrossEntropy(logits, labels, &grad);
  EXPECT_GT(loss, 0.0);
  const float eps = 1e-3f;
  for (Eigen::Index i = 0; i < logits.size(); ++i) {
    Matrix up = logits, down = logits;
    up.data()[i] += eps;
    down.data()[i] -= eps;
    const double numeric = (SoftmaxCrossEntropy(up, labels, nullptr) - SoftmaxCrossEntropy(down, labels, nullptr)) / (2 * eps);
    EXPECT_NEAR(grad.data()[i], numeric, 1e-3);
  }
  EXPECT_THROW(SoftmaxCrossEntropy(logits, std::vector<int>{0, 1, 2, 9}, nullptr), Error);
}

TEST(Losses, HeatmapPointL1GradientAndValue) {
  std::mt19937_64 rng(3);
  Matrix logits(3, 9), targets(3, 2);
  Randomize(logits, rng);
  targets << 0.2f, 4.1f, 2.5f, 0.3f, 4.9f, 4.9f;  // a 3x3 map over a square of side 5
  Matrix grad;
  const double loss = HeatmapPointL1(logits, 3, 5.0, targets, &grad);
  const float eps = 1e-3f;
  for (Eigen::Index i = 0; i < logits.size(); ++i) {
    Matrix up = logits, down = logits;
    up.data()[i] += eps;
    down.data()[i] -= eps;
    const double numeric = (HeatmapPointL1(up, 3, 5.0, targets, nullptr) - HeatmapPointL1(down, 3, 5.0, targets, nullptr)) / (2 * eps);
    EXPECT_NEAR(grad.data()[i], numeric, 1e-3);
  }
  // A map peaked on one cell puts the point on its centre: cell 5 (u 2, v 1) of side 5/3.
  Matrix peaked = Matrix::Constant(1, 9, -40.0f), at(1, 2);
  peaked(0, 5) = 40.0f;
  at << float(2.5 * 5.0 / 3.0) + 0.25f, float(1.5 * 5.0 / 3.0) - 0.5f;
  EXPECT_NEAR(HeatmapPointL1(peaked, 3, 5.0, at, nullptr), 0.75, 1e-5);
  EXPECT_GT(loss, 0.0);
  EXPECT_THROW(HeatmapPointL1(logits, 4, 5.0, targets, nullptr), Error);
  EXPECT_THROW(HeatmapPointL1(logits, 3, 5.0, Matrix(2, 2), nullptr), Error);
}

TEST(Losses, SoftTargetCrossEntropyGradientAndOneHotAgreement) {
  std::mt19937_64 rng(2);
  Matrix logits(3, 4), targets(3, 4);
  Randomize(logits, rng);
  targets << 0.7f, 0.3f, 0, 0, 0, 0.5f, 0.5f, 0, 0.25f, 0.25f, 0.25f, 0.25f;
  Matrix grad;
  SoftmaxCrossEntropy(logits, targets, &grad);
  const float eps = 1e-3f;
  for (Eigen::Index i = 0; i < logits.size(); ++i) {
    Matrix up = logits, down = logits;
    up.data()[i] += eps;
    down.data()[i] -= eps;
    const double numeric = (SoftmaxCrossEntropy(up, targets, nullptr) - SoftmaxCrossEntropy(down, targets, nullptr)) / (2 * eps);
    EXPECT_NEAR(grad.data()[i], numeric, 1e-3);
  }
  // One-hot targets give the same loss as labels.
  Matrix onehot = Matrix::Zero(3, 4);
  onehot(0, 1) = onehot(1, 3) = onehot(2, 0) = 1.0f;
  EXPECT_NEAR(SoftmaxCrossEntropy(logits, onehot, nullptr), SoftmaxCrossEntropy(logits, std::vector<int>{1, 3, 0}, nullptr), 1e-6);
}

TEST(Losses, SoftmaxIsStableForLargeLogits) {
  Matrix logits(1, 3);
  logits << 1000.0f, 1001.0f, 999.0f;
  Matrix p;
  Softmax(logits, p);
  EXPECT_TRUE(p.allFinite());
  EXPECT_NEAR(p.sum(), 1.0f, 1e-6f);
}

TEST(Losses, MeanSquaredErrorGradient) {
  Matrix pred(2, 2), target(2, 2), grad;
  pred << 1, 2, 3, 4;
  target << 1, 1, 1, 1;
  EXPECT_DOUBLE_EQ(MeanSquaredError(pred, target, &grad), (0 + 1 + 4 + 9) / 4.0);
  EXPECT_FLOAT_EQ(grad(1, 1), 2.0f * 3 / 4);
}

TEST(Adam, MinimisesAQuadratic) {
  Parameter p{"x", Matrix::Constant(3, 1, 5.0f), Matrix::Zero(3, 1)};
  Adam adam({&p}, {0.1});
  for (int i = 0; i < 500; ++i) {
    p.grad = 2.0f * (p.value.array() - 1.0f).matrix();  // d/dx (x - 1)^2
    adam.Step();
  }
  EXPECT_NEAR(p.value(0), 1.0f, 1e-2f);
  EXPECT_EQ(adam.steps(), 500);
}

// The fused pass against the textbook formulas in double (Kingma & Ba's algorithm 1, L2 decay
// added to the gradient), over 37 elements (whole vectors and a tail) and a few steps.
TEST(Adam, IsTheTextbookUpdateWithWeightDecay) {
  const int n = 37;
  Parameter p{"w", Matrix::Zero(1, n), Matrix::Zero(1, n)};
  std::vector<double> w(n), m(n, 0.0), v(n, 0.0);
  for (int k = 0; k < n; ++k) w[k] = p.value(0, k) = 0.1f * float(k - 18);
  AdamOptions o;
  o.learning_rate = 0.01;
  o.weight_decay = 0.05;
  Adam adam({&p}, o);
  for (int t = 1; t <= 5; ++t) {
    for (int k = 0; k < n; ++k) p.grad(0, k) = std::sin(float(k * t));
    adam.Step();
    for (int k = 0; k < n; ++k) {
      const double g = double(std::sin(float(k * t))) + o.weight_decay * w[k];
      m[k] = o.beta1 * m[k] + (1 - o.beta1) * g;
      v[k] = o.beta2 * v[k] + (1 - o.beta2) * g * g;
      const double mhat = m[k] / (1 - std::pow(o.beta1, t)), vhat = v[k] / (1 - std::pow(o.beta2, t));
      w[k] -= o.learning_rate * mhat / (std::sqrt(vhat) + o.epsilon);
    }
  }
  for (int k = 0; k < n; ++k) EXPECT_NEAR(p.value(0, k), w[k], 1e-5) << "element " << k;
  // The gradient is only read.
  EXPECT_EQ(p.grad(0, 3), std::sin(float(3 * 5)));
}

// Stepping a range leaves the rest (weights and moments) as it is; two optimisers stepping the two
// halves give the bits one gives stepping all.
TEST(Adam, StepsARangeOfEachParameterAsTheWholeStepDoesThere) {
  Parameter a{"a", Matrix::Constant(4, 5, 0.5f), Matrix::Zero(4, 5)}, b{"b", Matrix::Constant(1, 3, -1.0f), Matrix::Zero(1, 3)};
  Parameter a1 = a, b1 = b, a2 = a, b2 = b;
  AdamOptions o;
  o.weight_decay = 0.01;
  Adam whole({&a, &b}, o), first({&a1, &b1}, o), second({&a2, &b2}, o);
  for (int t = 0; t < 3; ++t) {
    for (Parameter* p : {&a, &b, &a1, &b1, &a2, &b2}) {
      for (int k = 0; k < p->grad.size(); ++k) p->grad.data()[k] = float((k * 7 + t) % 5) - 2.0f;
    }
    whole.Step();
    first.Step({{0, 9}, {0, 3}});
    second.Step({{9, 20}, {3, 3}});
  }
  for (int k = 0; k < 20; ++k) EXPECT_EQ(a.value.data()[k], (k < 9 ? a1 : a2).value.data()[k]) << k;
  for (int k = 0; k < 3; ++k) EXPECT_EQ(b.value(0, k), b1.value(0, k)) << k;
  EXPECT_EQ(a1.value.data()[12], 0.5f) << "outside the range";
  EXPECT_EQ(b2.value(0, 1), -1.0f) << "an empty range";
  EXPECT_EQ(first.steps(), 3);
  EXPECT_EQ((*second.State()[0].second)(0, 0), 0.0f) << "the moments outside the range stay";
  EXPECT_THROW(first.Step({{0, 21}, {0, 3}}), Error);
  EXPECT_THROW(first.Step({{0, 1}}), Error);
}

// N ranks as N threads of this process: every call waits for all of them, then each rank computes
// from all the buffers (sums in rank order, the same on every rank). ReduceScatterSum and
// AllGather are Collective's defaults (the whole sum; broadcasts of each shard).
class ThreadJob {
 public:
  explicit ThreadJob(int n) : n_(n), slots_(size_t(n)) {
    for (int r = 0; r < n; ++r) ranks_.emplace_back(new Rank(*this, r));
  }
  const Collective& rank(int r) const { return *ranks_[size_t(r)]; }
  // fn(rank) on n threads at once.
  void Run(const std::function<void(int)>& fn) {
    std::vector<std::thread> threads;
    for (int r = 0; r < n_; ++r) threads.emplace_back(fn, r);
    for (auto& t : threads) t.join();
  }

 private:
  struct Rank final : Collective {
    Rank(ThreadJob& job, int r) : job_(job), r_(r) {}
    int rank() const override { return r_; }
    int size() const override { return job_.n_; }
    int local_size() const override { return job_.n_; }
    void AllreduceSum(float* data, size_t n) const override { job_.Reduce(r_, data, n, [](float& a, float b) { a += b; }); }
    void AllreduceSum(double* data, size_t n) const override { job_.Reduce(r_, data, n, [](double& a, double b) { a += b; }); }
    void AllreduceMax(double* data, size_t n) const override {
      job_.Reduce(r_, data, n, [](double& a, double b) { a = std::max(a, b); });
    }
    void Broadcast(void* data, size_t bytes, int root) const override {
      job_.slots_[size_t(r_)] = data;
      job_.Wait();
      if (r_ != root) std::memcpy(data, job_.slots_[size_t(root)], bytes);
      job_.Wait();
    }
    void Barrier() const override { job_.Wait(); }
    ThreadJob& job_;
    int r_;
  };
  template <class T, class Op>
  void Reduce(int r, T* data, size_t n, Op op) {
    slots_[size_t(r)] = data;
    Wait();
    std::vector<T> sum(static_cast<T*>(slots_[0]), static_cast<T*>(slots_[0]) + n);
    for (int k = 1; k < n_; ++k) {
      for (size_t i = 0; i < n; ++i) op(sum[i], static_cast<T*>(slots_[size_t(k)])[i]);
    }
    Wait();
    std::copy(sum.begin(), sum.end(), data);
    Wait();
  }
  void Wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    const long generation = generation_;
    if (++arrived_ == n_) {
      arrived_ = 0;
      ++generation_;
      cv_.notify_all();
    } else {
      cv_.wait(lock, [&] { return generation_ != generation; });
    }
  }
  int n_;
  std::vector<void*> slots_;
  std::vector<std::unique_ptr<Rank>> ranks_;
  std::mutex mutex_;
  std::condition_variable cv_;
  int arrived_ = 0;
  long generation_ = 0;
};

// ZeRO stage 1: three ranks each stepping their shard of a large parameter (35 elements: shards
// of 12, 12 and 11) give, bit for bit, the weights one Adam gives on the summed gradients; after
// GatherState every rank holds the whole optimiser state, and that state (or a one-rank one)
// resumed on two ranks goes on as one rank does.
TEST(ShardedAdam, ThreeRanksStepTheirShardsAsOneAdamAndTheStateResumesOnAnyN) {
  AdamOptions o;
  o.learning_rate = 0.01;
  o.weight_decay = 0.01;
  const auto fresh = [] {
    return std::vector<Parameter>{{"large", Matrix::Constant(5, 7, 0.25f), Matrix::Zero(5, 7)},
                                  {"small", Matrix::Constant(1, 3, -0.5f), Matrix::Zero(1, 3)}};
  };
  // Rank r's gradient of element k at step t; the one-rank reference gets their sum, in rank order.
  const auto grad = [](int r, int t, int k) { return std::cos(float(1 + k + 31 * t + 7 * r)); };
  const auto fill = [&](std::vector<Parameter>& ps, int t, int rank, int ranks) {
    for (Parameter& p : ps) {
      for (int k = 0; k < p.grad.size(); ++k) {
        float g = grad(rank < 0 ? 0 : rank, t, k);
        for (int q = 1; rank < 0 && q < ranks; ++q) g += grad(q, t, k);
        p.grad.data()[k] = g;
      }
    }
  };
  std::vector<Parameter> one = fresh();
  Adam reference({&one[0], &one[1]}, o);
  std::vector<std::vector<Parameter>> three(3, fresh());
  std::vector<std::vector<std::pair<std::string, Matrix>>> states(3);
  ThreadJob job3(3);
  for (int t = 0; t < 4; ++t) {
    fill(one, t, -1, 3);
    reference.Step();
  }
  job3.Run([&](int r) {
    Adam adam({&three[r][0], &three[r][1]}, o);
    ShardedAdam sharded(job3.rank(r), adam, 16);
    for (int t = 0; t < 4; ++t) {
      fill(three[r], t, r, 3);
      float loss = float(r);
      sharded.SumGradients({&loss});
      EXPECT_EQ(loss, 3.0f) << "the extras are summed";
      sharded.Step();
    }
    // Each rank stepped its 12, 12 or 11 of the large parameter's elements alone (the others'
    // moments untouched here), the small one whole.
    const std::pair<int64_t, int64_t> mine{12 * r, std::min(35, 12 * (r + 1))};
    EXPECT_EQ(sharded.ranges()[0], mine);
    EXPECT_EQ(sharded.ranges()[1], (std::pair<int64_t, int64_t>{0, 3}));
    const Matrix& m0 = *adam.State()[0].second;
    for (int k = 0; k < 35; ++k) EXPECT_EQ(m0.data()[k] != 0.0f, k >= mine.first && k < mine.second) << "rank " << r << " element " << k;
    sharded.GatherState();
    for (const auto& [name, m] : adam.State()) states[r].emplace_back(name, *m);
  });
  for (int r = 0; r < 3; ++r) {
    for (int i = 0; i < 2; ++i) {
      for (int k = 0; k < one[i].value.size(); ++k) {
        ASSERT_EQ(three[r][i].value.data()[k], one[i].value.data()[k]) << "rank " << r << " parameter " << i << " element " << k;
      }
    }
    const auto whole = reference.State();
    ASSERT_EQ(states[r].size(), whole.size());
    for (size_t s = 0; s < whole.size(); ++s) {
      for (int k = 0; k < whole[s].second->size(); ++k) {
        ASSERT_EQ(states[r][s].second.data()[k], whole[s].second->data()[k]) << "rank " << r << " " << whole[s].first << " element " << k;
      }
    }
  }
  // Resumed on two ranks, from the gathered three-rank state and from the one-rank one.
  std::vector<std::pair<std::string, Matrix>> single;
  for (const auto& [name, m] : reference.State()) single.emplace_back(name, *m);
  for (int t = 4; t < 7; ++t) {
    fill(one, t, -1, 2);
    reference.Step();
  }
  for (const auto* state : {&states[0], &single}) {
    std::vector<std::vector<Parameter>> two(2, three[0]);
    ThreadJob job2(2);
    job2.Run([&](int r) {
      Adam adam({&two[r][0], &two[r][1]}, o);
      adam.SetState(4, *state);
      ShardedAdam sharded(job2.rank(r), adam, 16);
      for (int t = 4; t < 7; ++t) {
        fill(two[r], t, r, 2);
        sharded.SumGradients();
        sharded.Step();
      }
    });
    for (int r = 0; r < 2; ++r) {
      for (int k = 0; k < one[0].value.size(); ++k) ASSERT_EQ(two[r][0].value.data()[k], one[0].value.data()[k]) << "rank " << r << " element " << k;
    }
  }
}

TEST(Training, ASmallCnnLearnsWhereTheBrightSquareIs) {
  // 4 classes: a bright 3x3 square in one quadrant of an 8x8 image.
  Network net;
  net.Add<Conv2d>(1, 4, 3, 1, 1);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Flatten>();
  net.Add<Linear>(4 * 4 * 4, 4);
  net.Build({1, 8, 8});
  net.Initialize(1);
  Adam adam(net.Parameters(), {0.01});
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<int> q(0, 3), off(0, 1);
  auto batch = [&](Tensor& x, std::vector<int>& y) {
    x.Resize(16, {1, 8, 8});
    x.m.setZero();
    y.resize(16);
    for (int s = 0; s < 16; ++s) {
      y[s] = q(rng);
      const int oy = (y[s] / 2) * 4 + off(rng), ox = (y[s] % 2) * 4 + off(rng);
      for (int dy = 0; dy < 3; ++dy)
        for (int dx = 0; dx < 3; ++dx) x.at(s, 0, oy + dy, ox + dx) = 1.0f;
    }
  };
  Tensor x, g;
  std::vector<int> y;
  Matrix grad;
  for (int step = 0; step < 200; ++step) {
    batch(x, y);
    net.ZeroGrad();
    SoftmaxCrossEntropy(net.Forward(x).m, y, &grad);
    g.Resize(x.n, net.output_shape());
    g.m = grad;
    net.Backward(g);
    adam.Step();
  }
  batch(x, y);
  const Matrix& logits = net.Forward(x).m;
  int correct = 0;
  for (int s = 0; s < 16; ++s) {
    Eigen::Index best;
    logits.row(s).maxCoeff(&best);
    correct += best == y[s];
  }
  EXPECT_EQ(correct, 16);
}

class WeightsFile : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = fs::temp_directory_path() / ("mimic_nn_" + std::to_string(::getpid()) + ".weights");
    Build(net_);
    net_.Initialize(42);
  }
  void TearDown() override { fs::remove(path_); }
  static void Build(Network& n, int hidden = 6) {
    n.Add<Conv2d>(1, 2, 3, 1, 1);
    n.Add<ReLU>();
    n.Add<Flatten>();
    n.Add<Linear>(2 * 4 * 4, hidden);
    n.Build({1, 4, 4});
  }
  std::string LoadError() {
    Network other;
    Build(other);
    try {
      other.Load(path_);
    } catch (const Error& e) {
      return e.what();
    }
    return "(loaded)";
  }
  fs::path path_;
  Network net_;
};

TEST_F(WeightsFile, RoundTripGivesIdenticalOutputs) {
  net_.Save(path_);
  Network other;
  Build(other);
  other.Initialize(7);  // different weights before loading
  other.Load(path_);
  const Tensor x = RandomInput(3, {1, 4, 4}, 1);
  const Matrix a = net_.Forward(x).m;
  const Matrix b = other.Forward(x).m;
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0f);
}

TEST_F(WeightsFile, TruncatedFileIsRefused) {
  net_.Save(path_);
  fs::resize_file(path_, fs::file_size(path_) - 20);
  EXPECT_THAT(LoadError(), HasSubstr("truncated"));
}

TEST_F(WeightsFile, FlippedByteIsRefusedByTheChecksum) {
  net_.Save(path_);
  std::fstream f(path_, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(static_cast<std::streamoff>(fs::file_size(path_) / 2));
  f.put('\x5a');
  f.close();
  EXPECT_THAT(LoadError(), HasSubstr("checksum"));
}

TEST_F(WeightsFile, AnotherArchitectureIsRefused) {
  net_.Save(path_);
  Network other;
  Build(other, 7);
  try {
    other.Load(path_);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("linear(32->6)"));
    EXPECT_THAT(e.what(), HasSubstr("linear(32->7)"));
  }
}

TEST_F(WeightsFile, NotAWeightsFile) {
  std::ofstream(path_) << "hello";
  EXPECT_THAT(LoadError(), HasSubstr("not a mimic weights file"));
  fs::remove(path_);
  EXPECT_THAT(LoadError(), HasSubstr("does not exist"));
}

TEST_F(WeightsFile, NanWeightsAreNotSaved) {
  net_.Parameters()[0]->value(0) = NAN;
  EXPECT_THROW(net_.Save(path_), Error);
  EXPECT_FALSE(fs::exists(path_));
}

TEST(Network, ShapeErrorsNameTheLayer) {
  Network net;
  net.Add<Conv2d>(3, 4, 3);
  net.Add<Linear>(10, 2);
  try {
    net.Build({3, 8, 8});
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("layer 1"));
    EXPECT_THAT(e.what(), HasSubstr("add a Flatten"));
  }
}

TEST(Network, ForwardAllocatesOnlyWhenTheBatchChanges) {
  Network net;
  net.Add<Conv2d>(1, 2, 3, 1, 1);
  net.Add<Flatten>();
  net.Add<Linear>(2 * 4 * 4, 3);
  net.Build({1, 4, 4});
  net.Initialize(1);
  const Tensor x = RandomInput(2, {1, 4, 4}, 3);
  const float* before = net.Forward(x).m.data();
  const float* after = net.Forward(x).m.data();
  EXPECT_EQ(before, after);
}

TEST(Network, SoftUpdateMovesTowardsTheSource) {
  Network a, b;
  for (Network* n : {&a, &b}) {
    n->Add<Linear>(2, 2);
    n->Build({2, 1, 1});
  }
  a.Initialize(1);
  b.Initialize(2);
  const float before = b.Parameters()[0]->value(0);
  const float target = a.Parameters()[0]->value(0);
  b.SoftUpdateFrom(a, 0.25f);
  EXPECT_NEAR(b.Parameters()[0]->value(0), 0.25f * target + 0.75f * before, 1e-6f);
  b.CopyFrom(a);
  EXPECT_EQ(b.Parameters()[0]->value, a.Parameters()[0]->value);
}

TEST(Bf16, RoundsToNearestEven) {
  EXPECT_EQ(RoundToBf16(1.0f + std::ldexp(1.0f, -8)), 1.0f);  // halfway: to the even neighbour
  EXPECT_EQ(RoundToBf16(1.0f + std::ldexp(1.0f, -8) + std::ldexp(1.0f, -20)), 1.0f + std::ldexp(1.0f, -7));
  EXPECT_EQ(RoundToBf16(-3.0f), -3.0f);
  EXPECT_EQ(RoundToBf16(1e-40f), 0.0f);  // denormals to zero, as the instruction does
  EXPECT_TRUE(std::isnan(RoundToBf16(std::numeric_limits<float>::quiet_NaN())));
}

// Rounds a network's weights (not its biases: the kernels add them in fp32) to bf16.
void RoundWeights(Network& net) {
  for (Parameter* p : net.Parameters()) {
    if (p->name == "weight") p->value = p->value.unaryExpr([](float v) { return RoundToBf16(v); });
  }
}

// Each bf16 kernel against fp32 with its weights and input rounded to bf16 first: what is left is
// the order of fp32 sums, so a misplaced tap, channel, pair or tile shows. The layers cover odd
// tap counts (a zero tap pads the last pair), channel counts that are not multiples of 8, rows of
// 16k positions and not, several row blocks, outputs above one 128-wide pass, odd input
// features, and batches of more than one sample.
TEST(Bf16, EachKernelMatchesFp32WithRoundedOperands) {
  if (!Bf16Available()) GTEST_SKIP() << "this CPU has no AVX512_BF16";
  struct Case {
    std::string what;
    std::function<void(Network&)> add;
    Shape input;
    int batch;
  };
  const std::vector<Case> cases = {
      {"conv 3->5 k3 (27 taps)", [](Network& n) { n.Add<Conv2d>(3, 5, 3, 1, 1); }, {3, 32, 32}, 1},
      {"conv 3->16 k5 (the CNN's first)", [](Network& n) { n.Add<Conv2d>(3, 16, 5, 1, 2); }, {3, 64, 64}, 1},
      {"conv 5->12 k5, 12 columns", [](Network& n) { n.Add<Conv2d>(5, 12, 5, 1, 2); }, {5, 20, 12}, 2},
      {"conv 16->8 k1, no padding", [](Network& n) { n.Add<Conv2d>(16, 8, 1, 1, 0); }, {16, 16, 16}, 3},
      {"conv 4->9 k3, no padding", [](Network& n) { n.Add<Conv2d>(4, 9, 3, 1, 0); }, {4, 18, 18}, 1},
      {"linear 1001->141", [](Network& n) { n.Add<Linear>(1001, 141); }, {1001, 1, 1}, 1},
      {"linear 1001->141, batch 3", [](Network& n) { n.Add<Linear>(1001, 141); }, {1001, 1, 1}, 3},
      {"linear 141->7", [](Network& n) { n.Add<Linear>(141, 7); }, {141, 1, 1}, 1},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    Network net, rounded;
    for (Network* n : {&net, &rounded}) {
      c.add(*n);
      n->Build(c.input);
    }
    net.Initialize(11);
    net.Parameters()[1]->value.setRandom();  // non-zero biases, so a lost bias shows
    rounded.CopyFrom(net);
    RoundWeights(rounded);
    const Tensor x = RandomInput(c.batch, c.input, 5);
    Tensor xr = x;
    xr.m = x.m.unaryExpr([](float v) { return RoundToBf16(v); });
    const Matrix want = rounded.Forward(xr).m;
    Bf16Inference fast(net);
    const Tensor& got = fast.Forward(x);
    ASSERT_EQ(got.m.rows(), want.rows());
    ASSERT_EQ(got.m.cols(), want.cols());
    const float scale = 1.0f + want.cwiseAbs().maxCoeff();
    for (Eigen::Index i = 0; i < want.size(); ++i) {
      ASSERT_NEAR(got.m.data()[i], want.data()[i], 1e-5f * scale) << "output " << i;
    }
    const Matrix& exact = net.Forward(x).m;  // fp32 throughout: close, not equal
    EXPECT_GT((exact - got.m).cwiseAbs().maxCoeff(), 1e-6f);
    EXPECT_LT((exact - got.m).cwiseAbs().maxCoeff(), 0.02f * scale);
  }
}

// A whole network: convolutions, pools, a stride-2 convolution (run in fp32), Tanh, two fully
// connected layers; rounding each layer's input compounds, so it is close to fp32, not exact.
TEST(Bf16, AWholeNetworkIsCloseToFp32) {
  if (!Bf16Available()) GTEST_SKIP() << "this CPU has no AVX512_BF16";
  Network net;
  net.Add<Conv2d>(3, 16, 5, 1, 2);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Conv2d>(16, 12, 3, 2, 1);
  net.Add<Tanh>();
  net.Add<Conv2d>(12, 24, 3, 1, 1);
  net.Add<ReLU>();
  net.Add<Flatten>();
  net.Add<Linear>(24 * 8 * 8, 64);
  net.Add<ReLU>();
  net.Add<Linear>(64, 25, Init::kXavier);
  net.Build({3, 32, 32});
  net.Initialize(2);
  Bf16Inference fast(net);
  for (int batch : {1, 4}) {
    const Tensor x = RandomInput(batch, {3, 32, 32}, 9 + batch);
    const Matrix got = fast.Forward(x).m;
    const Matrix& exact = net.Forward(x).m;
    const float scale = exact.cwiseAbs().maxCoeff();
    EXPECT_GT(scale, 0.1f);
    EXPECT_LT((exact - got).cwiseAbs().maxCoeff(), 0.02f * scale) << "batch " << batch;
  }
}

TEST(Bf16, RefreshReadsChangedWeights) {
  if (!Bf16Available()) GTEST_SKIP() << "this CPU has no AVX512_BF16";
  Network net;
  net.Add<Conv2d>(1, 8, 3, 1, 1);
  net.Add<Flatten>();
  net.Add<Linear>(8 * 16 * 16, 4);
  net.Build({1, 16, 16});
  net.Initialize(3);
  Bf16Inference fast(net);
  const Tensor x = RandomInput(1, {1, 16, 16}, 4);
  const Matrix before = fast.Forward(x).m;
  for (Parameter* p : net.Parameters()) p->value *= 2.0f;  // conv x2, linear x2 on top: outputs ~x4
  EXPECT_EQ(fast.Forward(x).m, before);  // it keeps its own copy until told
  fast.Refresh();
  const Matrix after = fast.Forward(x).m;
  const Matrix& exact = net.Forward(x).m;
  EXPECT_LT((after - exact).cwiseAbs().maxCoeff(), 0.05f * (1.0f + exact.cwiseAbs().maxCoeff()));
  EXPECT_GT((after - before).cwiseAbs().maxCoeff(), 0.5f * before.cwiseAbs().maxCoeff());
}

// |a - b| / |a| (Euclidean norms).
double RelativeDistance(const float* a, const float* b, size_t n) {
  double d = 0, s = 0;
  for (size_t i = 0; i < n; ++i) {
    d += double(a[i] - b[i]) * double(a[i] - b[i]);
    s += double(a[i]) * double(a[i]);
  }
  return std::sqrt(d / std::max(s, 1e-30));
}

// ---- One sample's planned forward pass (mimic/nn/inference.h) ---------------------------------

// The imitation CNN's shape of network (a stride-2 convolution too, and a Tanh on flat features):
// one sample through the planned chain against Network::Forward, to float rounding; other batch
// sizes are Network::Forward's own result.
TEST(Inference, OneSampleMatchesTheNetwork) {
  Network net;
  net.Add<Conv2d>(3, 16, 5, 1, 2);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Conv2d>(16, 32, 3, 2, 1);
  net.Add<ReLU>();
  net.Add<Conv2d>(32, 64, 3, 1, 1);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Flatten>();
  net.Add<Linear>(64 * 4 * 4, 136);  // large: the sparse product (128 outputs, then 8)
  net.Add<Tanh>();                    // every output counts
  net.Add<Linear>(136, 40);          // small: Eigen's, then a ReLU
  net.Add<ReLU>();
  net.Add<Linear>(40, 25, Init::kXavier);
  net.Build({3, 32, 32});
  net.Initialize(6);
  Inference fast(net);
  EXPECT_EQ(fast.planned(), ActiveKernels() != Kernels::kEigen) << KernelsDescription();
  // Describe names the chain: the layers' steps in order, the large product sparse.
  const std::string plan = fast.Describe();
  if (fast.planned()) {
    EXPECT_NE(plan.find("convolution("), std::string::npos) << plan;
    EXPECT_NE(plan.find("sparse_linear(1024->136)"), std::string::npos) << plan;
    EXPECT_LT(plan.find("convolution("), plan.find("sparse_linear(")) << plan;
  } else {
    EXPECT_EQ(plan, "network");
  }
  for (uint64_t seed : {1, 2, 3}) {
    const Tensor x = RandomInput(1, {3, 32, 32}, seed);
    const Matrix got = fast.Forward(x).m;
    const Matrix& want = net.Forward(x).m;
    ASSERT_EQ(got.rows(), 1);
    ASSERT_EQ(got.cols(), 25);
    const float scale = want.cwiseAbs().maxCoeff();
    EXPECT_GT(scale, 0.01f);
    EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-5f * (1.0f + scale)) << "seed " << seed;
  }
  const Tensor batch = RandomInput(3, {3, 32, 32}, 4);
  const Matrix got = fast.Forward(batch).m;
  EXPECT_EQ(got, net.Forward(batch).m);
}

// The chain keeps its own reordered weights until Refresh; then it follows the network again
// (to `tolerance` of the largest output, the precision's).
void CheckRefreshReadsChangedWeights(Precision precision, float tolerance) {
  Network net;
  net.Add<Conv2d>(1, 16, 3, 1, 1);
  net.Add<ReLU>();
  net.Add<Flatten>();
  net.Add<Linear>(16 * 16 * 16, 24);  // the sparse product, then a ReLU
  net.Add<ReLU>();
  net.Add<Linear>(24, 8);
  net.Build({1, 16, 16});
  net.Initialize(3);
  Inference fast(net, precision);
  if (precision == Precision::kFp32 && !fast.planned()) {
    GTEST_SKIP() << "the Eigen path runs Network::Forward: " << KernelsDescription();
  }
  const Tensor x = RandomInput(1, {1, 16, 16}, 4);
  const Matrix before = fast.Forward(x).m;
  for (Parameter* p : net.Parameters()) p->value *= 2.0f;  // three layers x2: outputs ~x8
  EXPECT_EQ(fast.Forward(x).m, before);
  fast.Refresh();
  const Matrix after = fast.Forward(x).m;
  const Matrix& exact = net.Forward(x).m;
  EXPECT_LT((after - exact).cwiseAbs().maxCoeff(), tolerance * (1.0f + exact.cwiseAbs().maxCoeff()));
  EXPECT_GT((after - before).cwiseAbs().maxCoeff(), 0.5f * before.cwiseAbs().maxCoeff());
}

TEST(Inference, RefreshReadsChangedWeights) { CheckRefreshReadsChangedWeights(Precision::kFp32, 1e-5f); }

// A layer the chain does not plan (a Tanh on a convolution's maps: oneDNN's own approximation)
// leaves the whole network to Network::Forward: the same bits.
TEST(Inference, AnUnplannedLayerRunsTheNetworkItself) {
  Network net;
  net.Add<Conv2d>(3, 8, 3, 1, 1);
  net.Add<Tanh>();
  net.Add<Flatten>();
  net.Add<Linear>(8 * 8 * 8, 4);
  net.Build({3, 8, 8});
  net.Initialize(2);
  Inference fast(net);
  EXPECT_FALSE(fast.planned());
  const Tensor x = RandomInput(1, {3, 8, 8}, 5);
  const Matrix got = fast.Forward(x).m;
  EXPECT_EQ(got, net.Forward(x).m);
}

// In bf16 the chain (AMX) rounds each layer's operands to bf16 as Bf16Inference does: close to
// fp32, not equal; a misplaced weight row (the last convolution's blocked layout is read as it
// lies) would be far off. Other batch sizes, and the paths without AMX, run Bf16Inference.
TEST(Inference, Bf16OneSampleIsCloseToTheNetwork) {
  if (!Bf16Available()) GTEST_SKIP() << "this CPU has no AVX512_BF16";
  for (const int channels : {64, 24}) {  // 24: not a multiple of the blocked layouts' 16
    SCOPED_TRACE(std::to_string(channels) + " channels last");
    Network net;
    net.Add<Conv2d>(3, 16, 5, 1, 2);
    net.Add<ReLU>();
    net.Add<MaxPool2d>(2);
    net.Add<Conv2d>(16, 32, 3, 2, 1);
    net.Add<ReLU>();
    net.Add<Conv2d>(32, channels, 3, 1, 1);
    net.Add<ReLU>();
    net.Add<MaxPool2d>(2);
    net.Add<Flatten>();
    net.Add<Linear>(channels * 4 * 4, 136);  // the sparse product: 128 outputs, then 8
    net.Add<ReLU>();
    net.Add<Linear>(136, 25, Init::kXavier);
    net.Build({3, 32, 32});
    net.Initialize(6);
    net.Parameters()[1]->value.setConstant(0.05f);  // biases, so a lost one shows
    Inference fast(net, Precision::kBf16);
    EXPECT_EQ(fast.planned(), ActiveKernels() == Kernels::kAmx) << KernelsDescription();
    Bf16Inference reference(net);
    for (uint64_t seed : {1, 2, 3}) {
      const Tensor x = RandomInput(1, {3, 32, 32}, seed);
      const Matrix got = fast.Forward(x).m;
      const Matrix& want = net.Forward(x).m;
      ASSERT_EQ(got.rows(), 1);
      ASSERT_EQ(got.cols(), 25);
      const float scale = want.cwiseAbs().maxCoeff();
      EXPECT_GT(scale, 0.01f);
      const float off = (got - want).cwiseAbs().maxCoeff();
      EXPECT_LT(off, 0.02f * scale) << "seed " << seed;
      EXPECT_GT(off, 1e-6f * scale) << "bf16 should round (seed " << seed << ")";
      const Matrix bf16 = reference.Forward(x).m;
      EXPECT_LT(RelativeDistance(bf16.data(), got.data(), size_t(got.size())), 0.01) << "seed " << seed;
    }
    const Tensor batch = RandomInput(3, {3, 32, 32}, 4);
    const Matrix got = fast.Forward(batch).m;
    EXPECT_EQ(got, reference.Forward(batch).m);
  }
}

TEST(Inference, Bf16RefreshReadsChangedWeights) {
  if (!Bf16Available()) GTEST_SKIP() << "this CPU has no AVX512_BF16";
  CheckRefreshReadsChangedWeights(Precision::kBf16, 0.02f);
}

// ---- Run-time dispatch (mimic/nn/kernels.h) ---------------------------------------------------

// A seeded network with every layer kind (a stride-2 convolution, products large enough for
// oneDNN's sgemm and small ones that stay on Eigen): output, input gradient and every parameter
// gradient of one batch (in `out`), and the bf16 inference output where the CPU has it (`bf16`).
void DispatchProbe(std::string* path, std::vector<float>* fp32, std::vector<float>* bf16) {
  Network net;
  net.Add<Conv2d>(3, 8, 5, 1, 2);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Conv2d>(8, 16, 3, 2, 1);
  net.Add<Tanh>();
  net.Add<Flatten>();
  net.Add<Linear>(16 * 4 * 4, 100);  // 4 x 256 x 100 multiply-adds: oneDNN's sgemm
  net.Add<ReLU>();
  net.Add<Linear>(100, 10);  // small: Eigen
  net.Build({3, 16, 16});
  net.Initialize(3);
  const Tensor x = RandomInput(4, {3, 16, 16}, 6);
  std::vector<float>& out = *fp32;
  const auto append = [&out](const Matrix& m) { out.insert(out.end(), m.data(), m.data() + m.size()); };
  append(net.Forward(x).m);
  Tensor g;
  g.Resize(x.n, net.output_shape());
  std::mt19937_64 rng(8);
  Randomize(g.m, rng);
  net.ZeroGrad();
  append(net.Backward(g, true)->m);
  for (Parameter* p : net.Parameters()) append(p->grad);
  // The input gradient alone (Network::BackwardInput), the parameters' gradients left as they are.
  net.Forward(x);
  append(net.BackwardInput(g).m);
  for (Parameter* p : net.Parameters()) append(p->grad);
  // The fused convolutions (ReLU, pool) at a batch oneDNN blocks, and a second Backward adding.
  {
    Network fusable;
    BuildFusable(fusable);
    const Tensor xf = RandomInput(16, {3, 16, 16}, 9);
    append(fusable.Forward(xf).m);
    if (FusesOnThisPath()) {
      EXPECT_EQ(fusable.fused_layers(), 5);
    }
    Tensor gf;
    gf.Resize(xf.n, fusable.output_shape());
    Randomize(gf.m, rng);
    fusable.ZeroGrad();
    append(fusable.Backward(gf, true)->m);
    fusable.Backward(gf);
    for (Parameter* p : fusable.Parameters()) append(p->grad);
  }
  if (Bf16Available()) {
    Bf16Inference fast(net);
    const Matrix& y = fast.Forward(x).m;
    bf16->assign(y.data(), y.data() + y.size());
  }
  // One sample through the planned chain (mimic/nn/inference.h), fp32 and bf16: a network it
  // plans (the imitation CNN's shape, 24 channels last: a blocked layout may pad them).
  Network cnn;
  cnn.Add<Conv2d>(3, 16, 5, 1, 2);
  cnn.Add<ReLU>();
  cnn.Add<MaxPool2d>(2);
  cnn.Add<Conv2d>(16, 24, 3, 1, 1);
  cnn.Add<ReLU>();
  cnn.Add<Flatten>();
  cnn.Add<Linear>(24 * 8 * 8, 72);  // the sparse product
  cnn.Add<ReLU>();
  cnn.Add<Linear>(72, 10);
  cnn.Build({3, 16, 16});
  cnn.Initialize(5);
  const Tensor one = RandomInput(1, {3, 16, 16}, 7);
  Inference planned(cnn);
  append(planned.Forward(one).m);
  if (Bf16Available()) {
    Inference half(cnn, Precision::kBf16);
    const Matrix& y = half.Forward(one).m;
    bf16->insert(bf16->end(), y.data(), y.data() + y.size());
  } else {
    EXPECT_THROW(Inference(cnn, Precision::kBf16), Error) << "no AVX512_BF16 here: refused, never a fault";
  }
  *path = KernelsName(ActiveKernels());
}

void WriteFloats(std::ostream& f, const std::vector<float>& v) {
  f << v.size() << "\n";
  f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(float)));
}

std::vector<float> ReadFloats(std::istream& f) {
  size_t size = 0;
  f >> size;
  f.get();
  std::vector<float> v(size);
  f.read(reinterpret_cast<char*>(v.data()), std::streamsize(size * sizeof(float)));
  return v;
}

// Not a test on its own: the child of EveryForcedPathGivesTheSameResults, one process per path
// (oneDNN's ISA limit holds for a whole process), writes its path and probe to MIMIC_NN_DUMP.
TEST(Kernels, DumpProbeForThePathComparison) {
  const char* dump = std::getenv("MIMIC_NN_DUMP");
  if (dump == nullptr) GTEST_SKIP() << "run by Kernels.EveryForcedPathGivesTheSameResults";
  std::string path;
  std::vector<float> fp32, bf16;
  DispatchProbe(&path, &fp32, &bf16);
  std::ofstream f(dump, std::ios::binary);
  f << path << "\n";
  WriteFloats(f, fp32);
  WriteFloats(f, bf16);
}

// Each path forced in its own process (MIMIC_NN_ISA) gives the results of mimic's own Eigen
// kernels to float rounding (another order of sums): 1e-4 of the largest value; bf16 inference
// (mimic's VDPBF16PS kernels, or oneDNN's AMX ones) within 1% (each layer's input is rounded to
// bf16 after sums in another order). A path the CPU lacks runs the best it has (the log says
// which); none may fault.
TEST(Kernels, EveryForcedPathGivesTheSameResults) {
  const fs::path self = fs::read_symlink("/proc/self/exe");
  const fs::path dir = fs::temp_directory_path() / ("mimic_nn_paths_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::vector<float> reference, reference_bf16;
  for (const std::string isa : {"eigen", "avx2", "avx512", "amx"}) {
    SCOPED_TRACE("MIMIC_NN_ISA=" + isa);
    const fs::path dump = dir / isa;
    const std::string command = "MIMIC_NN_ISA=" + isa + " MIMIC_NN_DUMP='" + dump.string() + "' '" + self.string() +
                                "' --gtest_filter=Kernels.DumpProbeForThePathComparison > /dev/null 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    std::ifstream f(dump, std::ios::binary);
    std::string ran;
    f >> ran;
    f.get();
    const std::vector<float> probe = ReadFloats(f), bf16 = ReadFloats(f);
    ASSERT_TRUE(f) << "no probe from " << command;
    std::cout << "MIMIC_NN_ISA=" << isa << " ran the " << ran << " path" << (bf16.empty() ? ", no bf16" : "") << "\n";
    if (isa == "eigen") {
      EXPECT_EQ(ran, "eigen");
      reference = probe;
      reference_bf16 = bf16;
      continue;
    }
    ASSERT_EQ(probe.size(), reference.size());
    float scale = 0.0f;
    for (float v : reference) scale = std::max(scale, std::abs(v));
    for (size_t i = 0; i < probe.size(); ++i) {
      ASSERT_NEAR(probe[i], reference[i], 1e-4f * scale) << "value " << i << " of " << probe.size();
    }
    if (!bf16.empty() && !reference_bf16.empty()) {
      ASSERT_EQ(bf16.size(), reference_bf16.size());
      EXPECT_LT(RelativeDistance(reference_bf16.data(), bf16.data(), bf16.size()), 0.01);
    }
  }
  fs::remove_all(dir);
}

// Mixed precision (bf16 operands, fp32 sums) where the path has it: outputs and gradients within
// 2% of fp32's (Euclidean norm of the difference; 0.3% per layer measured). Smooth activations
// only: where a ReLU's input or a max-pool's two largest inputs are within a rounding of each
// other, bf16 may take the other side and pass that element's whole gradient elsewhere (3% and
// 8% of the norm in this network with a ReLU or a pool: training does not mind, a test would).
TEST(Kernels, Bf16ProductsAreCloseToFp32) {
  const auto run = [](bool bf16, std::vector<Matrix>* results) {
    Network net;
    net.Add<Conv2d>(3, 16, 5, 1, 2);
    net.Add<Tanh>();
    net.Add<Conv2d>(16, 32, 3, 2, 1);
    net.Add<Tanh>();
    net.Add<Flatten>();
    net.Add<Linear>(32 * 8 * 8, 10);
    net.Build({3, 16, 16});
    net.Initialize(4);
    if (bf16) net.SetPrecision(Precision::kBf16);
    const Tensor x = RandomInput(8, {3, 16, 16}, 2);
    results->push_back(net.Forward(x).m);
    const Tensor g = RandomInput(x.n, net.output_shape(), 3);  // the output gradient
    net.ZeroGrad();
    results->push_back(net.Backward(g, true)->m);
    for (Parameter* p : net.Parameters()) results->push_back(p->grad);
  };
  std::vector<Matrix> fp32, bf16;
  run(false, &fp32);
  try {
    run(true, &bf16);
  } catch (const Error& e) {
    GTEST_SKIP() << e.what();
  }
  ASSERT_EQ(fp32.size(), bf16.size());
  for (size_t i = 0; i < fp32.size(); ++i) {
    EXPECT_LT(RelativeDistance(fp32[i].data(), bf16[i].data(), size_t(fp32[i].size())), 0.02) << "result " << i;
  }
  EXPECT_NE(fp32[0], bf16[0]) << "bf16 products should round";
}

TEST(Kernels, AnUnknownPathIsRefusedByName) {
  const fs::path self = fs::read_symlink("/proc/self/exe");
  const std::string command = "MIMIC_NN_ISA=avx9 MIMIC_NN_DUMP=/dev/null '" + self.string() +
                              "' --gtest_filter=Kernels.DumpProbeForThePathComparison > /dev/null 2>&1";
  EXPECT_NE(std::system(command.c_str()), 0);
}

// A job of two ranks seen from rank 0, the other rank simulated: its buffer is what the sum adds
// (the peer's weighted gradients, extras and weight); a broadcast from rank 0 changes nothing.
class TwoRanks final : public Collective {
 public:
  std::vector<float> peer;
  int rank() const override { return 0; }
  int size() const override { return 2; }
  int local_size() const override { return 2; }
  void AllreduceSum(float* data, size_t n) const override {
    ASSERT_EQ(n, peer.size());
    for (size_t i = 0; i < n; ++i) data[i] += peer[i];
  }
  void AllreduceSum(double*, size_t) const override {}
  void AllreduceMax(double*, size_t) const override {}
  void Broadcast(void*, size_t, int) const override {}
  void Barrier() const override {}
};

TEST(GradientSum, IsTheMeanGradientOverTheGlobalBatchWhateverTheSplit) {
  Parameter a{"a", Matrix::Zero(2, 2), Matrix::Zero(2, 2)}, b{"b", Matrix::Zero(1, 3), Matrix::Zero(1, 3)};
  a.grad << 1, 2, 3, 4;
  b.grad << -1, 0, 5;
  // Rank 0: 3 samples, mean gradient as above, loss 2. The peer: 1 sample, gradient all 10s,
  // loss 6 (so it sends 10 * 1 per entry, 6 * 1, and its weight 1).
  TwoRanks job;
  job.peer.assign(4 + 3, 10.0f);
  job.peer.push_back(6.0f);
  job.peer.push_back(1.0f);
  double loss = 2.0;
  GradientSum sum;
  EXPECT_DOUBLE_EQ(sum.Sum(job, {&a, &b}, 3.0, {&loss}), 4.0);
  EXPECT_FLOAT_EQ(a.grad(0, 0), (3 * 1 + 10) / 4.0f);
  EXPECT_FLOAT_EQ(a.grad(1, 1), (3 * 4 + 10) / 4.0f);
  EXPECT_FLOAT_EQ(b.grad(0, 0), (3 * -1 + 10) / 4.0f);
  EXPECT_FLOAT_EQ(b.grad(0, 2), (3 * 5 + 10) / 4.0f);
  EXPECT_NEAR(loss, (3 * 2.0 + 6.0) / 4.0, 1e-6);

  // A rank with no samples brings nothing but takes the step: the peer's mean.
  a.grad.setConstant(123.0f);
  b.grad.setConstant(123.0f);
  loss = 99;
  EXPECT_DOUBLE_EQ(sum.Sum(job, {&a, &b}, 0.0, {&loss}), 1.0);
  EXPECT_FLOAT_EQ(a.grad(0, 1), 10.0f);
  EXPECT_FLOAT_EQ(b.grad(0, 1), 10.0f);
  EXPECT_NEAR(loss, 6.0, 1e-6);

  // No samples anywhere is an error, not a step of zeros.
  job.peer.assign(job.peer.size(), 0.0f);
  EXPECT_THROW(sum.Sum(job, {&a, &b}, 0.0, {&loss}), Error);
}

TEST(GradientSum, OneProcessLeavesTheGradientsAsTheyAre) {
  Parameter a{"a", Matrix::Zero(1, 2), Matrix::Zero(1, 2)};
  a.grad << 0.25f, -7.0f;
  double loss = 1.5;
  GradientSum sum;
  EXPECT_DOUBLE_EQ(sum.Sum(SingleProcess(), {&a}, 32.0, {&loss}), 32.0);
  EXPECT_EQ(a.grad(0, 0), 0.25f);
  EXPECT_EQ(a.grad(0, 1), -7.0f);
  EXPECT_EQ(loss, 1.5);
  EXPECT_TRUE(SingleProcess().SameOnEveryRank(42));
  // The weights' hash sees every bit of every parameter.
  Parameter b = a;
  const uint64_t before = HashParameters({&a, &b});
  b.value(0, 1) = 1e-30f;
  EXPECT_NE(HashParameters({&a, &b}), before);
}

}  // namespace
}  // namespace mimic::nn
