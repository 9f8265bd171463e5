// What one sum over the ranks costs through the host's MPI job (core/host/job.cc), the call
// every data-parallel step makes (issue 22, docs/RESULTS.md): Collective::AllreduceSum of N
// floats, each size timed in 7 rounds of calls, a round's time the slowest rank's, the median
// round's time a call printed by rank 0. The sizes are the arguments (default: 1,024 numbers, a
// DDPG network of 128-128 (17,153), of 256-256 (68,000), 262,144, and the CNN's 2,130,000).
//   chrt -f 1 mpirun -np 2 --allow-run-as-root build/bin/bench_collective [N ...]
//   MIMIC_MPI_SHARED_MEMORY=0 chrt -f 1 mpirun -np 2 ... # the same sums through MPI's messages
// Not a Google Benchmark: every rank must make the same calls, which its adaptive iteration
// counts do not promise.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "host/job.h"

int main(int argc, char** argv) {
  std::vector<size_t> sizes;
  for (int i = 1; i < argc; ++i) sizes.push_back(size_t(std::strtoull(argv[i], nullptr, 10)));
  if (sizes.empty()) sizes = {1024, 17153, 68000, 262144, 2130000};
  const std::unique_ptr<mimic::Job> job = mimic::JoinJob();
  if (!job) {
    std::fprintf(stderr, "bench_collective: run it under mpirun -np N (and a host built with MIMIC_MPI)\n");
    return 2;
  }
  if (job->rank() == 0) std::printf("%d ranks (%d on this machine)\n%12s %12s %12s\n", job->size(), job->local_size(), "numbers", "us a call", "GB/s");
  for (const size_t n : sizes) {
    std::vector<float> data(n);
    const int calls = int(std::clamp<size_t>(size_t(2e8 / double(n + 4096)), 10, 20000));
    std::vector<double> rounds;
    for (int round = -1; round < 7; ++round) {  // round -1: warm-up (the windows grow)
      for (size_t i = 0; i < n; ++i) data[i] = float((i + size_t(job->rank())) % 7);
      job->Barrier();
      const auto start = std::chrono::steady_clock::now();
      for (int c = 0; c < calls; ++c) job->AllreduceSum(data.data(), n);
      double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      job->AllreduceMax(&seconds, 1);
      if (round >= 0) rounds.push_back(seconds / calls);
    }
    std::sort(rounds.begin(), rounds.end());
    const double t = rounds[rounds.size() / 2];
    if (job->rank() == 0) std::printf("%12zu %12.2f %12.2f\n", n, t * 1e6, double(n) * sizeof(float) / t * 1e-9);
  }
  job->End(0);
  return 0;
}
