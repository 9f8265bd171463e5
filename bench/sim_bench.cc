// The simulated world's costs, one core: control steps of the default arm (1/30 s, 8 substeps
// at 240 Hz; target >= 5,000 steps/s) and rendering (target <= 0.5 ms per 64x64 frame).
#include <benchmark/benchmark.h>

#include <random>

#include "bullet_arm.h"
#include "human_demo.h"
#include "sim_camera.h"

namespace mimic::sim {
namespace {

const std::string kArm = std::string(MIMIC_SOURCE_DIR) + "/configs/urdf/mimic_arm.urdf";

Component* g_arm = nullptr;

ComponentContext Context(Params p) {
  return ComponentContext("bench", "bench", std::move(p), 1, MIMIC_SOURCE_DIR,
                          [](const std::string&) { return g_arm; });
}

std::unique_ptr<BulletArm> Arm() {
  Params p = BulletArm::Schema().Defaults();
  p.Set("urdf", kArm);
  p.Set("initial", std::vector<double>{0, 0.5, 1.2, 0, 0.9, 0});
  return std::make_unique<BulletArm>(Context(p));
}

void BM_ArmControlStep(benchmark::State& state) {
  auto arm = Arm();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::vector<double> command(6);
  int64_t steps = 0;
  for (auto _ : state) {
    if (steps % 150 == 0) {  // a new 5 s episode now and then, as training does
      state.PauseTiming();
      arm->Reset(steps);
      for (double& c : command) c = u(rng);
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(arm->Apply(command));
    ++steps;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ArmControlStep)->Unit(benchmark::kMicrosecond)->Repetitions(5)->ReportAggregatesOnly(true);

void BM_ArmReset(benchmark::State& state) {
  auto arm = Arm();
  uint64_t seed = 0;
  for (auto _ : state) arm->Reset(seed++);
}
BENCHMARK(BM_ArmReset)->Unit(benchmark::kMicrosecond)->Repetitions(5)->ReportAggregatesOnly(true);

void BM_SimCameraRender(benchmark::State& state) {
  auto arm = Arm();
  g_arm = arm.get();
  Params p = SimCamera::Schema().Defaults();
  p.Set("scene", std::string("arm"));
  p.Set("width", int64_t{state.range(0)});
  p.Set("height", int64_t{state.range(1)});
  p.Set("msaa", int64_t{state.range(2)});
  SimCamera camera(Context(p));
  Frame frame;
  for (auto _ : state) benchmark::DoNotOptimize(camera.Grab(frame));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SimCameraRender)
    ->ArgNames({"w", "h", "msaa"})
    ->Args({64, 64, 0})
    ->Args({64, 64, 4})
    ->Args({320, 240, 4})
    ->Args({640, 480, 4})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

}  // namespace
}  // namespace mimic::sim
BENCHMARK_MAIN();
