// mimic::nn on the reference architecture of the imitation CNN (3x64x64; conv5 16, pool,
// conv5 32, pool, conv3 64, FC 128, FC 25; about 50 MFLOP per image), one core:
// training images/s at batch 32 and single-image inference latency.
#include <benchmark/benchmark.h>

#include <random>

#include <mimic/nn/network.h>
#include <mimic/nn/train.h>

namespace mimic::nn {
namespace {

void BuildReference(Network& net) {
  net.Add<Conv2d>(3, 16, 5, 1, 2);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Conv2d>(16, 32, 5, 1, 2);
  net.Add<ReLU>();
  net.Add<MaxPool2d>(2);
  net.Add<Conv2d>(32, 64, 3, 1, 1);
  net.Add<ReLU>();
  net.Add<Flatten>();
  net.Add<Linear>(64 * 16 * 16, 128);
  net.Add<ReLU>();
  net.Add<Linear>(128, 25, Init::kXavier);
  net.Build({3, 64, 64});
  net.Initialize(1);
}

Tensor Input(int n) {
  Tensor x;
  x.Resize(n, {3, 64, 64});
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<float> u(0, 1);
  for (Eigen::Index i = 0; i < x.m.size(); ++i) x.m.data()[i] = u(rng);
  return x;
}

void BM_CnnTrainStep(benchmark::State& state) {
  Network net;
  BuildReference(net);
  Adam adam(net.Parameters(), {1e-3});
  const int n = static_cast<int>(state.range(0));
  const Tensor x = Input(n);
  std::vector<int> labels(n);
  for (int i = 0; i < n; ++i) labels[i] = i % 25;
  Tensor g;
  Matrix grad;
  for (auto _ : state) {
    net.ZeroGrad();
    const Tensor& y = net.Forward(x);
    SoftmaxCrossEntropy(y.m, labels, &grad);
    g.Resize(n, net.output_shape());
    g.m = grad;
    net.Backward(g);
    adam.Step();
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["GFLOP/s"] = benchmark::Counter(3.0 * 2.0 * net.ForwardMacs() * n * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_CnnTrainStep)->Arg(32)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

void BM_CnnInference(benchmark::State& state) {
  Network net;
  BuildReference(net);
  const int n = static_cast<int>(state.range(0));
  const Tensor x = Input(n);
  for (auto _ : state) benchmark::DoNotOptimize(net.Forward(x).m.data());
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * net.ForwardMacs() * n * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_CnnInference)->Arg(1)->Arg(32)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

}  // namespace
}  // namespace mimic::nn
BENCHMARK_MAIN();
