// Sharing mimic::nn's memory-bound passes (ReLU, pooling, layout conversions, Adam) among a
// layer's threads (private to libmimic_nn). Each pass is elementwise or per channel, so the
// split changes no result: the same bits for any thread count.
#pragma once

#include <algorithm>
#include <cstdint>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mimic::nn::parallel {

// Below this many elements per thread a pass stays on the calling thread: waking a second one
// and its closing barrier cost more (one image's layers, DDPG's small networks).
constexpr int64_t kMinPerThread = int64_t(1) << 16;

// Threads for a pass over n elements: at most `threads`, each with >= kMinPerThread elements.
inline int ThreadsFor(int threads, int64_t n) {
  return int(std::max<int64_t>(1, std::min<int64_t>(threads, n / kMinPerThread)));
}

// fn(begin, end) over [0, n) in ThreadsFor(threads, n) contiguous parts, their bounds multiples
// of 16 (whole cache lines of floats).
template <class Fn>
void ForRange(int threads, int64_t n, Fn&& fn) {
  const int t = ThreadsFor(threads, n);
  if (t <= 1) {
    fn(int64_t(0), n);
    return;
  }
#pragma omp parallel num_threads(t)
  {
#ifdef _OPENMP
    const int i = omp_get_thread_num(), parts = omp_get_num_threads();
#else
    const int i = 0, parts = 1;
#endif
    auto bound = [&](int k) { return k == parts ? n : std::min(n, (n * k / parts) / 16 * 16); };
    const int64_t begin = bound(i), end = bound(i + 1);
    if (begin < end) fn(begin, end);
  }
}

// fn(k) for k in [0, count) (channels, samples), shared among up to `threads` threads when the
// whole pass touches `elements` elements (ThreadsFor).
template <class Fn>
void ForEach(int threads, int count, int64_t elements, Fn&& fn) {
  const int t = std::min(count, ThreadsFor(threads, elements));
  if (t <= 1) {
    for (int k = 0; k < count; ++k) fn(k);
    return;
  }
#pragma omp parallel for num_threads(t) schedule(static)
  for (int k = 0; k < count; ++k) fn(k);
}

}  // namespace mimic::nn::parallel
