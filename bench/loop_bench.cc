// The whole perceive -> act -> step loop, headless, as train_policy and evaluate run it
// (EpisodeLoop with the imitate task): sim_camera 64x64 frame -> imitation_cnn -> observation -> ddpg actor ->
// explorer -> bullet_arm step. One core (run with LP_NUM_THREADS=0 so llvmpipe renders on this
// thread). Target >= 500 Hz without learning. The components are the real plugins, loaded and
// built by the host's own code from a pipeline, as `mimic run` does.
#include <benchmark/benchmark.h>

#include "bench_world.h"

#include <filesystem>
#include <fstream>
#include <memory>

#include <mimic/demonstration.h>
#include "workflow/episode_loop.h"
#include "host/pipeline.h"
#include "host/registry.h"
#include "host/runner.h"
#include "host/validate.h"
#include "workflow/stages.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

using bench::World;

std::unique_ptr<World> MakeWorld(const std::string& cnn_params) {
  return bench::MakeWorld("loop_bench", "initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0]", cnn_params);
}

// `bf16`: the CNN with `inference: bf16` (Locate on AMX tiles or AVX512_BF16; skipped on a CPU
// with neither).
void RunLoop(benchmark::State& state, bool learn, bool explore, bool bf16 = false) {
  std::unique_ptr<World> w;
  try {
    w = MakeWorld(bf16 ? "grid: 5, inference: bf16" : "grid: 5");
  } catch (const Error& e) {
    if (!bf16) throw;
    state.SkipWithError(e.what());
    return;
  }
  LoopOptions options;
  options.learn = learn;
  LoopComponents names{"imitate", "arm", "camera", "cnn", "ddpg", explore ? "heuristic" : ""};
  EpisodeLoop loop(w->components, names, &w->demo, options);
  w->components.Get<Policy>("ddpg").Configure({loop.layout().ObservationSize(), 6, 1});
  int64_t total = 0, steps = 0;
  if (learn) loop.Run(7, total, 1000);  // fill the replay buffer past the warm-up first
  uint64_t seed = 1;
  for (auto _ : state) {
    const EpisodeResult r = loop.Run(seed++, total, 100000);
    steps += r.steps;
  }
  state.counters["Hz"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.SetItemsProcessed(steps);
}

void BM_LoopPerceiveActStep(benchmark::State& state) { RunLoop(state, false, false); }
void BM_LoopWithHeuristic(benchmark::State& state) { RunLoop(state, false, true); }
void BM_LoopWithHeuristicAndLearning(benchmark::State& state) { RunLoop(state, true, true); }
void BM_LoopPerceiveActStepBf16(benchmark::State& state) { RunLoop(state, false, false, true); }

BENCHMARK(BM_LoopPerceiveActStep)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(4)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_LoopWithHeuristic)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(4)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_LoopPerceiveActStepBf16)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(4)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_LoopWithHeuristicAndLearning)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace
}  // namespace mimic

BENCHMARK_MAIN();
