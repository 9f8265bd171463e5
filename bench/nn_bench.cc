// mimic::nn on the reference architecture of the imitation CNN (3x64x64; conv5 16, pool,
// conv5 32, pool, conv3 64, FC 128, FC 25; about 50 MFLOP per image), one core:
// training images/s at batch 32 and single-image inference latency.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>
#include <random>

#include <immintrin.h>

#include <mimic/nn/bf16.h>
#include <mimic/nn/inference.h>
#include <mimic/nn/kernels.h>
#include <mimic/nn/network.h>
#include <mimic/nn/onnx.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/dnn.hpp>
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

// ---- The core's fp32 peak: what every GFLOP/s below is a fraction of -----------------------

// A register-only loop of independent FMAs (16 chains: more than latency x ports on every core
// here), on the widest vectors this CPU has; no memory traffic. 2 FLOP per lane per FMA.
__attribute__((target("avx512f"))) float FmaLoop512(int64_t iterations, float seed) {
  __m512 acc[16];
  for (int j = 0; j < 16; ++j) acc[j] = _mm512_set1_ps(seed + float(j));
  const __m512 mul = _mm512_set1_ps(0.999999f), add = _mm512_set1_ps(1e-6f);
  for (int64_t i = 0; i < iterations; ++i) {
    for (int j = 0; j < 16; ++j) acc[j] = _mm512_fmadd_ps(acc[j], mul, add);
  }
  for (int j = 1; j < 16; ++j) acc[0] = _mm512_add_ps(acc[0], acc[j]);
  return _mm512_reduce_add_ps(acc[0]);
}

__attribute__((target("avx2,fma"))) float FmaLoop256(int64_t iterations, float seed) {
  __m256 acc[12];
  for (int j = 0; j < 12; ++j) acc[j] = _mm256_set1_ps(seed + float(j));
  const __m256 mul = _mm256_set1_ps(0.999999f), add = _mm256_set1_ps(1e-6f);
  for (int64_t i = 0; i < iterations; ++i) {
    for (int j = 0; j < 12; ++j) acc[j] = _mm256_fmadd_ps(acc[j], mul, add);
  }
  for (int j = 1; j < 12; ++j) acc[0] = _mm256_add_ps(acc[0], acc[j]);
  alignas(32) float v[8];
  _mm256_store_ps(v, acc[0]);
  return v[0];
}

void BM_FmaPeak(benchmark::State& state) {
  const bool wide = __builtin_cpu_supports("avx512f");
  const int64_t iterations = 1 << 20;
  for (auto _ : state) {
    benchmark::DoNotOptimize(wide ? FmaLoop512(iterations, 1.0f) : FmaLoop256(iterations, 1.0f));
  }
  const double flop = double(iterations) * (wide ? 16 * 16 * 2 : 12 * 8 * 2);
  state.counters["GFLOP/s"] = benchmark::Counter(flop * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(std::string(wide ? "AVX-512" : "AVX2") + " FMA; mimic::nn kernels: " + KernelsDescription());
}
BENCHMARK(BM_FmaPeak)->Unit(benchmark::kMillisecond);

// One training step of the reference network per iteration; with `averaged`, also the moving
// average of the weights imitation_cnn keeps with `average:` (one pass over the 2.2 M weights).
void CnnTrainSteps(benchmark::State& state, bool averaged, Precision precision = Precision::kFp32) {
  Network net, average;
  BuildReference(net);
  try {
    net.SetPrecision(precision);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  if (averaged) {
    BuildReference(average);
    average.CopyFrom(net);
  }
  net.SetThreads(static_cast<int>(state.range(1)));
  if (averaged) average.SetThreads(net.threads());
  AdamOptions options;
  options.threads = net.threads();
  Adam adam(net.Parameters(), options);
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
    if (averaged) average.SoftUpdateFrom(net, 0.002f);
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["GFLOP/s"] = benchmark::Counter(3.0 * 2.0 * net.ForwardMacs() * n * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
void BM_CnnTrainStep(benchmark::State& state) { CnnTrainSteps(state, false); }
void BM_CnnTrainStepAveraged(benchmark::State& state) { CnnTrainSteps(state, true); }
// Mixed precision: the convolutions' operands in bf16 (AMX tiles or AVX512_BF16), sums in fp32.
void BM_CnnTrainStepBf16(benchmark::State& state) { CnnTrainSteps(state, false, Precision::kBf16); }
// Steady state: the first steps of a new network touch ~100 MB of fresh activations (page
// faults, ~30% of a 0.5 s measurement here), which training pays once.
// Args: batch, threads (every layer shares the batch, and Adam its pass over the weights). Batch
// 16 on one thread is a rank's share of the global batch of 32 under mpirun -np 2 (issue 22).
BENCHMARK(BM_CnnTrainStep)->Args({32, 1})->Args({16, 1})->Args({32, 2})->ArgNames({"batch", "threads"})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CnnTrainStepBf16)->Args({32, 1})->Args({32, 2})->ArgNames({"batch", "threads"})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CnnTrainStepAveraged)->Args({32, 1})->ArgNames({"batch", "threads"})->MinWarmUpTime(1)->MinTime(3)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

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
BENCHMARK(BM_CnnInference)->Arg(1)->Arg(32)->Unit(benchmark::kMillisecond);

// One image through mimic::nn::Inference (the planned chain imitation_cnn's Locate runs in fp32:
// activations in oneDNN's layouts, ReLU inside the convolutions, the first fully connected layer
// reading only its non-zero inputs' weights). Counter `zeros`: that layer's share of zero inputs
// here (uniform random images; the loop's camera frames give 0.49).
void BM_CnnInferencePlanned(benchmark::State& state) {
  Network net;
  BuildReference(net);
  Inference fast(net);
  if (!fast.planned()) {
    state.SkipWithError(("not planned on this path: " + KernelsDescription()).c_str());
    return;
  }
  const Tensor x = Input(1);
  for (auto _ : state) benchmark::DoNotOptimize(fast.Forward(x).m.data());
  Tensor a = x, b;  // the flat input of the first fully connected layer (after layer 8, Flatten)
  for (size_t i = 0; i < 9; ++i) {
    net.layer(i).Forward(a, b);
    std::swap(a, b);
  }
  state.counters["zeros"] = double((a.m.array() == 0.0f).count()) / double(a.m.size());
  state.SetItemsProcessed(state.iterations());
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * net.ForwardMacs() * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_CnnInferencePlanned)->Unit(benchmark::kMillisecond);

// The same network through mimic::nn::Bf16Inference (AVX512_BF16 dot products, fp32 sums):
// what imitation_cnn runs with `inference: bf16`. GFLOP/s counts the fp32-equivalent work.
void BM_CnnInferenceBf16(benchmark::State& state) {
  if (!Bf16Available()) {
    state.SkipWithError("this CPU has no AVX512_BF16");
    return;
  }
  Network net;
  BuildReference(net);
  Bf16Inference fast(net);
  const int n = static_cast<int>(state.range(0));
  const Tensor x = Input(n);
  for (auto _ : state) benchmark::DoNotOptimize(fast.Forward(x).m.data());
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * net.ForwardMacs() * n * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_CnnInferenceBf16)->Arg(1)->Unit(benchmark::kMillisecond);

// One image through mimic::nn::Inference in bf16: what imitation_cnn's Locate runs with
// `inference: bf16` (on AMX the planned chain with bf16 activations; elsewhere Bf16Inference).
// Counter `planned`: 1 when the chain ran.
void BM_CnnInferencePlannedBf16(benchmark::State& state) {
  if (!Bf16Available()) {
    state.SkipWithError("this CPU has no AVX512_BF16");
    return;
  }
  Network net;
  BuildReference(net);
  Inference fast(net, Precision::kBf16);
  const Tensor x = Input(1);
  for (auto _ : state) benchmark::DoNotOptimize(fast.Forward(x).m.data());
  state.counters["planned"] = fast.planned() ? 1 : 0;
  state.SetItemsProcessed(state.iterations());
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * net.ForwardMacs() * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_CnnInferencePlannedBf16)->Unit(benchmark::kMillisecond);


// A peer on the same machine with no extra install: the same network exported to ONNX and run by
// OpenCV DNN (what onnx_estimator does), one thread, one image.
void BM_OpenCvDnnInference(benchmark::State& state) {
  Network net;
  BuildReference(net);
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "mimic_bench_reference.onnx";
  ExportOnnx(net, path);
  cv::setNumThreads(static_cast<int>(state.range(0)));
  cv::dnn::Net dnn = cv::dnn::readNetFromONNX(path.string());
  std::filesystem::remove(path);
  dnn.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  const int size[] = {1, 3, 64, 64};
  cv::Mat blob(4, size, CV_32F);
  cv::randu(blob, 0.0f, 1.0f);
  for (auto _ : state) {
    dnn.setInput(blob);
    cv::Mat out = dnn.forward();
    benchmark::DoNotOptimize(out.data);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * net.ForwardMacs() * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_OpenCvDnnInference)->Arg(1)->ArgName("threads")->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

// ---- Per layer: where one training step's and one inference's time goes -------------------

struct LayerCase {
  const char* name;
  std::unique_ptr<Layer> (*make)();
  Shape in;
};

const LayerCase kLayers[] = {
    {"conv1_5x5_3to16", [] { return std::unique_ptr<Layer>(new Conv2d(3, 16, 5, 1, 2)); }, {3, 64, 64}},
    {"relu1", [] { return std::unique_ptr<Layer>(new ReLU()); }, {16, 64, 64}},
    {"pool1", [] { return std::unique_ptr<Layer>(new MaxPool2d(2)); }, {16, 64, 64}},
    {"conv2_5x5_16to32", [] { return std::unique_ptr<Layer>(new Conv2d(16, 32, 5, 1, 2)); }, {16, 32, 32}},
    {"relu2", [] { return std::unique_ptr<Layer>(new ReLU()); }, {32, 32, 32}},
    {"pool2", [] { return std::unique_ptr<Layer>(new MaxPool2d(2)); }, {32, 32, 32}},
    {"conv3_3x3_32to64", [] { return std::unique_ptr<Layer>(new Conv2d(32, 64, 3, 1, 1)); }, {32, 16, 16}},
    {"relu3", [] { return std::unique_ptr<Layer>(new ReLU()); }, {64, 16, 16}},
    {"flatten", [] { return std::unique_ptr<Layer>(new Flatten()); }, {64, 16, 16}},
    {"fc1_16384to128", [] { return std::unique_ptr<Layer>(new Linear(64 * 16 * 16, 128)); }, {16384, 1, 1}},
    {"fc2_128to25", [] { return std::unique_ptr<Layer>(new Linear(128, 25)); }, {128, 1, 1}},
};

// range(0): layer index, range(1): batch, range(2): 0 forward only, 1 forward + backward.
void BM_Layer(benchmark::State& state) {
  const LayerCase& c = kLayers[state.range(0)];
  const int n = static_cast<int>(state.range(1));
  const bool backward = state.range(2) != 0;
  std::unique_ptr<Layer> layer = c.make();
  std::mt19937_64 rng(1);
  layer->Initialize(rng);
  Tensor x, y, gy, gx;
  x.Resize(n, c.in);
  std::uniform_real_distribution<float> u(-1, 1);
  for (Eigen::Index i = 0; i < x.m.size(); ++i) x.m.data()[i] = u(rng);
  layer->Forward(x, y);
  gy.Resize(n, y.shape);
  for (Eigen::Index i = 0; i < gy.m.size(); ++i) gy.m.data()[i] = u(rng);
  for (auto _ : state) {
    layer->Forward(x, y);
    if (backward) layer->Backward(x, y, gy, state.range(0) == 0 ? nullptr : &gx);  // the first layer needs no input gradient
    benchmark::DoNotOptimize(y.m.data());
  }
  state.SetLabel(c.name);
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_Layer)
    ->ArgsProduct({benchmark::CreateDenseRange(0, 10, 1), {1, 32}, {0, 1}})
    ->ArgNames({"layer", "batch", "backward"})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mimic::nn
BENCHMARK_MAIN();
