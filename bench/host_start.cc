// Host start: from exec of `mimic` to every component of a 6-component pipeline loaded,
// validated and built (`mimic check --build`), as a user pays it. Each iteration is a new
// process, so the dynamic loader's work is measured, not cached. Target: median <= 20 ms.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>
#include <vector>

extern char** environ;

namespace {

void RunMimic(benchmark::State& state, std::vector<std::string> args) {
  args.insert(args.begin(), MIMIC_EXE);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  for (auto _ : state) {
    pid_t pid;
    if (posix_spawn(&pid, MIMIC_EXE, &actions, nullptr, argv.data(), environ) != 0) {
      state.SkipWithError("cannot start mimic");
      break;
    }
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      state.SkipWithError("mimic failed");
      break;
    }
  }
  posix_spawn_file_actions_destroy(&actions);
}

// The floor: process start and --version (no plugin loaded).
void BM_HostVersion(benchmark::State& state) { RunMimic(state, {"--version"}); }

void BM_HostCheckBuildSixComponents(benchmark::State& state) {
  RunMimic(state, {"--plugin-path", MIMIC_TEST_GOOD_DIR, "check", "--build",
                   std::string(MIMIC_BENCH_DIR) + "/host_start.yaml"});
}

}  // namespace

BENCHMARK(BM_HostVersion)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(20)
    ->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_HostCheckBuildSixComponents)->Unit(benchmark::kMillisecond)->UseRealTime()
    ->Iterations(20)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK_MAIN();
