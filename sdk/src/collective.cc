// The Collective helpers and the single-process job (collective.h).
#include "mimic/collective.h"

#include <algorithm>
#include <atomic>
#include <vector>

namespace mimic {

namespace {
std::atomic<int> g_patient{0};  // PatientWaits alive
}  // namespace

PatientWaits::PatientWaits() { ++g_patient; }
PatientWaits::~PatientWaits() { --g_patient; }
bool PatientWaits::Active() { return g_patient.load() > 0; }

Collective::~Collective() = default;

void Collective::AllreduceAverage(float* data, size_t n) const {
  AllreduceSum(data, n);
  if (size() == 1) return;
  const float inv = 1.0f / float(size());
  for (size_t i = 0; i < n; ++i) data[i] *= inv;
}

void Collective::AllreduceSumEach(const std::vector<std::pair<float*, size_t>>& pieces, size_t pack_below) const {
  if (size() == 1) return;
  std::vector<float> packed;
  for (const auto& [data, n] : pieces) {
    if (n < pack_below) packed.insert(packed.end(), data, data + n);
  }
  if (!packed.empty()) AllreduceSum(packed.data(), packed.size());
  size_t at = 0;
  for (const auto& [data, n] : pieces) {
    if (n >= pack_below) {
      AllreduceSum(data, n);
    } else {
      std::copy(packed.begin() + long(at), packed.begin() + long(at + n), data);
      at += n;
    }
  }
}

std::pair<size_t, size_t> Collective::Shard(size_t n, int rank, int size) {
  const size_t chunk = (n + size_t(size) - 1) / size_t(size);
  return {std::min(n, size_t(rank) * chunk), std::min(n, size_t(rank + 1) * chunk)};
}

void Collective::ReduceScatterSum(float* data, size_t n) const { AllreduceSum(data, n); }

void Collective::AllGather(float* data, size_t n) const {
  if (size() == 1) return;
  for (int r = 0; r < size(); ++r) {
    const auto [lo, hi] = Shard(n, r, size());
    if (hi > lo) Broadcast(data + lo, (hi - lo) * sizeof(float), r);
  }
}

void Collective::Broadcast(std::string& text, int root) const {
  if (size() == 1) return;
  uint64_t n = text.size();
  Broadcast(&n, sizeof n, root);
  text.resize(size_t(n));
  if (n > 0) Broadcast(text.data(), size_t(n), root);
}

bool Collective::SameOnEveryRank(uint64_t value) const {
  if (size() == 1) return true;
  uint64_t first = value;
  Broadcast(&first, sizeof first, 0);
  double differs = first != value ? 1.0 : 0.0;
  AllreduceMax(&differs, 1);
  return differs == 0.0;
}

uint64_t HashBytes(const void* data, size_t bytes, uint64_t seed) {
  const auto* p = static_cast<const unsigned char*>(data);
  uint64_t h = seed;
  for (size_t i = 0; i < bytes; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

namespace {
class SingleProcessCollective final : public Collective {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  int local_size() const override { return 1; }
  void AllreduceSum(float*, size_t) const override {}
  void AllreduceSum(double*, size_t) const override {}
  void AllreduceMax(double*, size_t) const override {}
  void Broadcast(void*, size_t, int) const override {}
  void Barrier() const override {}
};
}  // namespace

const Collective& SingleProcess() {
  static const SingleProcessCollective single;
  return single;
}

}  // namespace mimic
