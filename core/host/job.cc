#include "job.h"

#include <algorithm>
#include <utility>
#include <optional>
#include <cstdio>
#include <cerrno>
#include <atomic>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include <sched.h>
#include <unistd.h>

#include <mimic/error.h>
#include <mimic/stop.h>
#include <spdlog/spdlog.h>

#ifdef MIMIC_MPI
#include <mpi.h>
#endif

namespace mimic {

namespace {

// The environment mpirun (OpenMPI: OMPI_*, PMIx: PMIX_*; MPICH's hydra, Slurm: PMI_*) gives
// the processes it starts: how many ranks the job has, 0 when not started by one.
int LauncherSize() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "SLURM_NTASKS"}) {
    if (const char* v = std::getenv(name)) return std::atoi(v);
  }
  // PMIx-only launchers name the rank, not the size.
  return std::getenv("PMIX_RANK") ? 1 : 0;
}

}  // namespace

#ifdef MIMIC_MPI

bool MpiBuiltIn() { return true; }

namespace {

constexpr int kFailureTag = 7301;
constexpr int kRingTag = 7302;
// Float sums of at least this many numbers (the CNN's gradients) go round the ring
// (RingReduceScatter, then RingAllGather, below); smaller ones (the stages' figures) through
// MPI_Iallreduce, whose latency is lower when the ring has many hops (2 (N - 1) messages in turn
// against its log N rounds). With two ranks the ring is one exchange of halves each way, which
// no algorithm undercuts: it takes sums from kRingMinTwoRanks on (a DDPG network's 17,000
// gradients: 0.03 ms against 0.06 ms polled, bench/mpi_allreduce.c with the size as argument;
// docs/RESULTS.md, issue 22, session 13). Two numbers have one sum whichever rank adds them, so
// the bits are the same either way.
constexpr size_t kRingMin = size_t(1) << 16;
constexpr size_t kRingMinTwoRanks = size_t(1) << 10;
// How long a wait polls without sleeping (Wait), unless the machine has more ranks than cores.
constexpr double kSpinSeconds = 0.002;

// Float sums of at least this many numbers go through shared memory when every rank is on this
// machine (Shm*, below): the CNN's 2.1 M gradients. Smaller ones stay on the ring: each shared-
// memory call waits for MPI_Ibarrier, and DDPG's 20,000 sums of 70,000 numbers were 1-3% slower
// that way (docs/RESULTS.md, issue 22, session 12). MIMIC_MPI_SHARED_MEMORY=N sets it (0: never).
constexpr size_t kShmMin = size_t(1) << 20;
// Float sums smaller than that, when every rank is on this machine, go through a second shared
// window without MPI between the ranks at all (Flat*, below): each rank writes its numbers into
// its slot and raises its flag; once every flag is up, each rank adds every slot itself, in the
// ring's order. One wait a sum instead of the ring's two messages each way: a 17,153-number sum
// (a DDPG network of 128-128; two an update) takes 0.013 ms against the ring's 0.023 ms, 1,024
// numbers 0.0017 against 0.0037 ms (bench/collective_bench.cc, two ranks; docs/RESULTS.md, issue
// 22, session 14). Each rank reads the other ranks' whole buffers, so only sums where that is at
// most this many numbers.
constexpr size_t kFlatMaxReads = size_t(1) << 18;
size_t SharedMemoryMin() {
  const char* v = std::getenv("MIMIC_MPI_SHARED_MEMORY");
  if (v == nullptr || *v == '\0') return kShmMin;
  char* end = nullptr;
  const unsigned long long n = std::strtoull(v, &end, 10);
  if (*end != '\0') {
    throw Error("MIMIC_MPI_SHARED_MEMORY is '" + std::string(v) + "': the smallest sum (numbers) to send through shared "
                "memory, or 0 for never");
  }
  return n == 0 ? 0 : size_t(n);
}

class MpiJob final : public Job {
 public:
  MpiJob() {
    int provided = 0;
    if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
      throw Error("MPI_Init failed: this process was started by mpirun but cannot join its job");
    }
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    MPI_Comm local;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &local);
    MPI_Comm_size(local, &local_size_);
    {
      // The ranks on this machine and their processes: a wait for a rank that died ends at once
      // (DeadPeer), while there is still time to say so before mpirun's SIGKILL.
      const int mine[2] = {rank_, int(::getpid())};
      std::vector<int> all(2 * size_t(local_size_));
      MPI_Allgather(mine, 2, MPI_INT, all.data(), 2, MPI_INT, local);
      for (int i = 0; i < local_size_; ++i) {
        const int rank = all[2 * size_t(i)], pid = all[2 * size_t(i) + 1];
        char state = 0;
        unsigned long long started = 0;
        // Watched only where this rank sees it (not in a PID namespace of its own), by its start
        // time too (a pid used again by another process is not the rank).
        if (rank != rank_ && ProcessStat(pid, &state, &started) == 1) local_peers_.push_back({rank, pid, started});
      }
    }
    // Every rank on this machine: the large sums' two halves through MPI-3 shared memory (Shm*,
    // below) instead of the ring's messages; across machines the ring.
    shm_min_ = SharedMemoryMin();
    if (size_ > 1 && local_size_ == size_ && shm_min_ > 0) {
      node_ = local;
      MPI_Comm_set_errhandler(node_, MPI_ERRORS_RETURN);
    } else {
      MPI_Comm_free(&local);
    }
    // More ranks than cores here (mpirun --oversubscribe): a spinning rank would hold the core
    // of one that has work to do.
    if (local_size_ > int(std::max(1u, std::thread::hardware_concurrency()))) spin_seconds_ = 0;
    MPI_Comm_dup(MPI_COMM_WORLD, &ring_);  // the ring's messages apart from everything else
    MPI_Comm_set_errhandler(ring_, MPI_ERRORS_RETURN);
    if (rank_ == 0) MPI_Irecv(failure_, sizeof failure_ - 1, MPI_CHAR, MPI_ANY_SOURCE, kFailureTag, MPI_COMM_WORLD, &failure_request_);
  }
  ~MpiJob() override {
    if (!ended_) End(0);
  }

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  int local_size() const override { return local_size_; }

  void AllreduceSum(float* data, size_t n) const override {
    const Timed timed(*this);
    if (n >= kRingMin && ShmTakes(n)) {  // (and at least shm_min_)
      ShmReduceScatter(data, n);
      ShmAllGather(data, n);
      return;
    }
    if (FlatTakes(n)) {
      FlatSum(data, n);
      return;
    }
    if (n >= (size_ == 2 ? kRingMinTwoRanks : kRingMin) && RingTakes(n)) {
      RingReduceScatter(data, n);
      RingAllGather(data, n);
      return;
    }
    Chunks(n, "a sum of " + std::to_string(n) + " numbers (gradients)", [&](size_t at, int count, MPI_Request* r) {
      return MPI_Iallreduce(MPI_IN_PLACE, data + at, count, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD, r);
    });
  }
  void AllreduceSum(double* data, size_t n) const override {
    const Timed timed(*this);
    Chunks(n, "a sum of " + std::to_string(n) + " numbers", [&](size_t at, int count, MPI_Request* r) {
      return MPI_Iallreduce(MPI_IN_PLACE, data + at, count, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD, r);
    });
  }
  void AllreduceMax(double* data, size_t n) const override {
    const Timed timed(*this);
    Chunks(n, "a maximum of " + std::to_string(n) + " numbers", [&](size_t at, int count, MPI_Request* r) {
      return MPI_Iallreduce(MPI_IN_PLACE, data + at, count, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD, r);
    });
  }
  void Broadcast(void* data, size_t bytes, int root) const override {
    const Timed timed(*this);
    auto* p = static_cast<char*>(data);
    Chunks(bytes, "a broadcast of " + std::to_string(bytes) + " bytes from rank " + std::to_string(root),
           [&](size_t at, int count, MPI_Request* r) { return MPI_Ibcast(p + at, count, MPI_BYTE, root, MPI_COMM_WORLD, r); });
  }
  void ReduceScatterSum(float* data, size_t n) const override {
    const Timed timed(*this);
    if (ShmTakes(n)) ShmReduceScatter(data, n);
    else if (FlatTakes(n)) FlatSum(data, n, rank_);
    else if (RingTakes(n)) RingReduceScatter(data, n);
    else AllreduceSum(data, n);
  }
  void AllGather(float* data, size_t n) const override {
    const Timed timed(*this);
    if (ShmTakes(n)) ShmAllGather(data, n);
    else if (FlatTakes(n)) FlatAllGather(data, n);
    else if (RingTakes(n)) RingAllGather(data, n);
    else Collective::AllGather(data, n);
  }
  void Barrier() const override {
    const Timed timed(*this);
    MPI_Request r;
    Check(MPI_Ibarrier(MPI_COMM_WORLD, &r), "MPI_Ibarrier");
    Wait(&r, 1, "a barrier");
  }

  CollectiveStats TakeStats() override {
    const CollectiveStats out = stats_;
    stats_ = {};
    return out;
  }

  void End(int status) override {
    if (ended_) return;
    ended_ = true;
    if (status == 0) {
      if (rank_ == 0) {
        MPI_Cancel(&failure_request_);
        MPI_Request_free(&failure_request_);
      }
      FreeWindow();
      FreeFlatWindow();
      if (node_ != MPI_COMM_NULL) MPI_Comm_free(&node_);
      MPI_Comm_free(&ring_);
      MPI_Finalize();
      return;
    }
    spdlog::default_logger()->flush();
    MPI_Abort(MPI_COMM_WORLD, status);
  }

  void ReportFailure(const std::string& message) override {
    if (rank_ == 0 || size_ == 1) return;
    const std::string text = message.substr(0, sizeof failure_ - 1);
    MPI_Request request;
    MPI_Isend(text.data(), int(text.size()), MPI_CHAR, 0, kFailureTag, MPI_COMM_WORLD, &request);
    // Rank 0 takes it at its next wait (its next step); it then ends the job itself.
    const auto deadline = std::time(nullptr) + 10;
    int done = 0;
    while (!done && std::time(nullptr) < deadline) {
      MPI_Test(&request, &done, MPI_STATUS_IGNORE);
      if (!done) Nap();
    }
  }

 private:
  // Sleeps `microseconds`: between two polls of a wait that is taking long.
  static void Nap(long microseconds = 50) {
    const timespec t{0, microseconds * 1000};
    nanosleep(&t, nullptr);
  }

  // The ring allreduce (Patarasuk and Yuan 2009; what OpenMPI's tuned MPI_Allreduce and NCCL do
  // for large buffers) on non-blocking point-to-point messages, each waited for (Wait): a
  // reduce-scatter (N - 1 steps: each rank passes a 1/N chunk to its right and adds the one from
  // its left; rank r ends with chunk r, Collective::Shard, summed) and an all-gather (N - 1 steps
  // passing the summed chunks on). Each rank sends and receives 2 (N - 1) / N of the buffer.
  // MPI_Iallreduce (libnbc's schedule) took 2.9 ms for the CNN's 2.13 M gradients between two
  // ranks here, this 1.2 ms (blocking MPI_Allreduce: 1.3 ms; docs/RESULTS.md, issue 22); blocking
  // calls cannot be left when a rank dies. The sums are added in a fixed order (chunk c: rank
  // c + 1's, then c + 2's, ...) and the all-gather copies the results: the same bits on every
  // rank, and for the same N the same bits every run. The halves apart are ZeRO's (collective.h).
  bool RingTakes(size_t n) const { return size_ > 1 && n / size_t(size_) < size_t(INT_MAX) / 2; }
  void RingReduceScatter(float* data, size_t n) const {
    const size_t chunk = (n + size_t(size_) - 1) / size_t(size_);
    ring_buffer_.resize(chunk);
    const std::string what = "a sum of " + std::to_string(n) + " numbers (gradients)";
    MPI_Request r[2];
    for (int s = 0; s < size_ - 1; ++s) {  // rank r ends with chunk r summed
      const int send = RingChunk(rank_ - s - 1), take = RingChunk(rank_ - s - 2);
      const auto [send_lo, send_hi] = Shard(n, send, size_);
      const auto [take_lo, take_hi] = Shard(n, take, size_);
      Check(MPI_Irecv(ring_buffer_.data(), int(take_hi - take_lo), MPI_FLOAT, RingLeft(), kRingTag, ring_, &r[0]), "MPI_Irecv");
      Check(MPI_Isend(data + send_lo, int(send_hi - send_lo), MPI_FLOAT, RingRight(), kRingTag, ring_, &r[1]), "MPI_Isend");
      Wait(r, 2, what);
      float* __restrict d = data + take_lo;
      const float* __restrict t = ring_buffer_.data();
      for (size_t i = 0, m = take_hi - take_lo; i < m; ++i) d[i] += t[i];
    }
  }
  void RingAllGather(float* data, size_t n) const {
    const std::string what = "an exchange of " + std::to_string(n) + " numbers (weights or gradients)";
    MPI_Request r[2];
    for (int s = 0; s < size_ - 1; ++s) {  // rank r starts with chunk r
      const auto [send_lo, send_hi] = Shard(n, RingChunk(rank_ - s), size_);
      const auto [take_lo, take_hi] = Shard(n, RingChunk(rank_ - s - 1), size_);
      Check(MPI_Irecv(data + take_lo, int(take_hi - take_lo), MPI_FLOAT, RingLeft(), kRingTag, ring_, &r[0]), "MPI_Irecv");
      Check(MPI_Isend(data + send_lo, int(send_hi - send_lo), MPI_FLOAT, RingRight(), kRingTag, ring_, &r[1]), "MPI_Isend");
      Wait(r, 2, what);
    }
  }

  // The two halves of a large sum through MPI-3 shared memory, when every rank of the job is on
  // this machine (OpenMPI's vader/sm moves a large message with a kernel single copy,
  // process_vm_readv, which pins the pages of the other process on every call: the ring's two
  // copies of the CNN's gradients and weights cost a rank 2.7 ms of a ~33 ms step in perf, a
  // third of it pinning; docs/RESULTS.md, issue 22, session 12). One window (MPI_Win_allocate_
  // shared) holds a slot of the buffer's size for every rank, twice (consecutive calls alternate:
  // a rank writes a slot only after every rank has passed the barrier that followed the last
  // reads of it). Reduce-scatter: each rank writes the others' shards of its data into its slot,
  // a barrier, then each adds the other ranks' copies of its shard straight from their slots.
  // All-gather: each rank writes its shard into its slot, a barrier, then copies the others'.
  // The additions are the ring's, in the ring's order (chunk c: rank c + 1's, then c + 2's, ...,
  // then rank c's own), and the all-gather copies: the same bits as the ring, on every rank.
  bool ShmTakes(size_t n) const { return node_ != MPI_COMM_NULL && n > 0 && n >= shm_min_; }
  // The slot of `rank` in the half of the window this call uses.
  float* ShmSlot(int rank) const { return shm_base_[size_t(rank)] + (shm_calls_ % 2) * shm_capacity_; }
  void ShmReserve(size_t n) const {
    if (n <= shm_capacity_) return;
    // Collective: every rank makes the same calls with the same sizes (collective.h), so every
    // rank grows the window at the same call. Blocking, once per size (the first step).
    FreeWindow();
    shm_base_.clear();
    for (char* p : AllocateShared(MPI_Aint(2 * n * sizeof(float)), false, window_)) shm_base_.push_back(reinterpret_cast<float*>(p));
    if (!shm_logged_ && rank_ == 0) {
      spdlog::info("MPI: the {} ranks are on this machine: sums of {} numbers or more go through shared memory "
                   "(MIMIC_MPI_SHARED_MEMORY=N sets the size, 0: round the ring)", size_, shm_min_);
    }
    shm_capacity_ = n;
    shm_logged_ = true;
  }
  // A shared window of `bytes` bytes on every rank of this machine (collective), open for loads and
  // stores (a passive epoch on all of it): each rank's part, in rank order. `own_pages`: each part
  // on pages of its own (alloc_shared_noncontig).
  std::vector<char*> AllocateShared(MPI_Aint bytes, bool own_pages, MPI_Win& window) const {
    MPI_Info info = MPI_INFO_NULL;
    if (own_pages) {
      MPI_Info_create(&info);
      MPI_Info_set(info, "alloc_shared_noncontig", "true");
    }
    void* base = nullptr;
    const int rc = MPI_Win_allocate_shared(bytes, 1, info, node_, &base, &window);
    if (own_pages) MPI_Info_free(&info);
    Check(rc, "MPI_Win_allocate_shared");
    std::vector<char*> parts(size_t(size_), nullptr);
    for (int r = 0; r < size_; ++r) {
      MPI_Aint size = 0;
      int unit = 0;
      void* p = nullptr;
      Check(MPI_Win_shared_query(window, r, &size, &unit, &p), "MPI_Win_shared_query");
      parts[size_t(r)] = static_cast<char*>(p);
    }
    Check(MPI_Win_lock_all(MPI_MODE_NOCHECK, window), "MPI_Win_lock_all");
    return parts;
  }
  // Every rank's writes to its slot seen by every rank (the unified memory model's
  // sync - barrier - sync).
  void ShmBarrier(const std::string& what) const {
    MPI_Win_sync(window_);
    MPI_Request r;
    Check(MPI_Ibarrier(node_, &r), "MPI_Ibarrier");
    Wait(&r, 1, what);
    MPI_Win_sync(window_);
  }
  void ShmReduceScatter(float* data, size_t n) const {
    ShmReserve(n);
    float* mine = ShmSlot(rank_);
    for (int p = 0; p < size_; ++p) {
      if (p == rank_) continue;
      const auto [lo, hi] = Shard(n, p, size_);
      std::memcpy(mine + lo, data + lo, (hi - lo) * sizeof(float));
    }
    ShmBarrier("a sum of " + std::to_string(n) + " numbers (gradients)");
    const auto [lo, hi] = Shard(n, rank_, size_);
    if (size_ == 2) {
      float* __restrict d = data + lo;
      const float* __restrict t = ShmSlot(1 - rank_) + lo;
      for (size_t i = 0, m = hi - lo; i < m; ++i) d[i] += t[i];
    } else {
      constexpr size_t kBlock = 2048;  // the partial sums of a block stay in L1
      float acc[kBlock];
      for (size_t b = lo; b < hi; b += kBlock) {
        const size_t m = std::min(kBlock, hi - b);
        const float* first = ShmSlot((rank_ + 1) % size_) + b;
        std::copy(first, first + m, acc);
        for (int k = 2; k < size_; ++k) {
          const float* __restrict t = ShmSlot((rank_ + k) % size_) + b;
          for (size_t i = 0; i < m; ++i) acc[i] += t[i];
        }
        float* __restrict d = data + b;
        for (size_t i = 0; i < m; ++i) d[i] += acc[i];
      }
    }
    ++shm_calls_;
  }
  void ShmAllGather(float* data, size_t n) const {
    ShmReserve(n);
    const auto [lo, hi] = Shard(n, rank_, size_);
    std::memcpy(ShmSlot(rank_) + lo, data + lo, (hi - lo) * sizeof(float));
    ShmBarrier("an exchange of " + std::to_string(n) + " numbers (weights or gradients)");
    for (int p = 0; p < size_; ++p) {
      if (p == rank_) continue;
      const auto [plo, phi] = Shard(n, p, size_);
      std::memcpy(data + plo, ShmSlot(p) + plo, (phi - plo) * sizeof(float));
    }
    ++shm_calls_;
  }
  void FreeWindow() const {
    if (window_ == MPI_WIN_NULL) return;
    MPI_Win_unlock_all(window_);
    MPI_Win_free(&window_);
    shm_capacity_ = 0;
  }

  // Float sums below the shared-memory path's size, every rank on this machine (kFlatMaxReads):
  // a second window holds for every rank a flag (the number of its last call whose numbers are in
  // its slot; a cache line of its own) and two slots (consecutive calls alternate: a rank writes
  // a slot again two calls later, after it has seen every flag of the call between, which each
  // rank raises only after reading the slots of the call before). Each rank copies its numbers in
  // and raises its flag; once every flag is up, each adds every chunk itself, in the ring's order
  // (chunk c: rank c + 1's, then c + 2's, ..., then rank c's own): the same bits as the ring, on
  // every rank, with one wait instead of the ring's 2 (N - 1) messages. Three ranks or more take
  // it only where the ring would (from kRingMin numbers): below, MPI_Iallreduce adds in OpenMPI's
  // order, which ranks on several machines keep; with two, a + b has one value whoever adds it.
  bool FlatTakes(size_t n) const {
    return node_ != MPI_COMM_NULL && n > 0 && n < shm_min_ && size_t(size_ - 1) * n <= kFlatMaxReads &&
           (size_ == 2 || n >= kRingMin);
  }
  std::atomic<uint64_t>& FlatFlag(int rank) const { return *reinterpret_cast<std::atomic<uint64_t>*>(flat_base_[size_t(rank)]); }
  const float* FlatSlot(int rank, uint64_t call) const {
    return reinterpret_cast<const float*>(flat_base_[size_t(rank)] + kFlatHeader) + (call % 2) * flat_capacity_;
  }
  void FlatReserve(size_t n) const {
    if (n <= flat_capacity_) return;
    // Every rank makes the same calls with the same sizes (collective.h): every rank grows the
    // window at the same call, to the same power of two. Blocking, once per size.
    FreeFlatWindow();
    size_t capacity = 1024;
    while (capacity < n) capacity *= 2;
    // Each rank's part on pages of its own.
    flat_base_ = AllocateShared(MPI_Aint(kFlatHeader + 2 * capacity * sizeof(float)), true, flat_window_);
    new (flat_base_[size_t(rank_)]) std::atomic<uint64_t>(0);
    flat_calls_ = 0;
    flat_capacity_ = capacity;
    if (!flat_logged_ && rank_ == 0) {
      spdlog::info("MPI: the {} ranks are on this machine: smaller sums ({} numbers here) go through shared memory "
                   "with no message between the ranks (MIMIC_MPI_SHARED_MEMORY=0: through MPI's messages)", size_, n);
    }
    flat_logged_ = true;
    // No rank raises a flag before every rank has set its own to 0.
    MPI_Win_sync(flat_window_);
    MPI_Request r;
    Check(MPI_Ibarrier(node_, &r), "MPI_Ibarrier");
    Wait(&r, 1, "setting up a shared-memory sum");
    MPI_Win_sync(flat_window_);
  }
  // Copies [lo, hi) of `data` into this rank's slot of a new call, raises its flag and waits
  // for every rank's: the call's number.
  uint64_t FlatPublish(const float* data, size_t n, size_t lo, size_t hi, const char* what) const {
    FlatReserve(n);
    const uint64_t call = ++flat_calls_;
    std::memcpy(const_cast<float*>(FlatSlot(rank_, call)) + lo, data + lo, (hi - lo) * sizeof(float));
    FlatFlag(rank_).store(call, std::memory_order_release);
    Poll([&] {
      for (int p = 0; p < size_; ++p) {
        if (FlatFlag(p).load(std::memory_order_acquire) < call) return false;
      }
      return true;
    }, [&] { return std::string(what) + " of " + std::to_string(n) + " numbers"; });
    return call;
  }
  // The sum of every chunk, or of chunk `only` alone (a reduce-scatter: the rest is left as it was).
  void FlatSum(float* data, size_t n, int only = -1) const {
    const uint64_t call = FlatPublish(data, n, 0, n, "a sum");
    for (int c = 0; c < size_; ++c) {
      if (only >= 0 && c != only) continue;
      const auto [lo, hi] = Shard(n, c, size_);
      const float* own = FlatSlot(c, call) + lo;
      float* __restrict d = data + lo;
      if (size_ == 2) {
        const float* __restrict t = FlatSlot(1 - c, call) + lo;
        for (size_t i = 0, m = hi - lo; i < m; ++i) d[i] = own[i] + t[i];
        continue;
      }
      constexpr size_t kBlock = 2048;  // the partial sums of a block stay in L1
      float acc[kBlock];
      for (size_t b = 0; b < hi - lo; b += kBlock) {
        const size_t m = std::min(kBlock, hi - lo - b);
        const float* first = FlatSlot((c + 1) % size_, call) + lo + b;
        std::copy(first, first + m, acc);
        for (int k = 2; k < size_; ++k) {
          const float* __restrict t = FlatSlot((c + k) % size_, call) + lo + b;
          for (size_t i = 0; i < m; ++i) acc[i] += t[i];
        }
        for (size_t i = 0; i < m; ++i) d[b + i] = own[b + i] + acc[i];
      }
    }
  }
  void FlatAllGather(float* data, size_t n) const {
    const auto [lo, hi] = Shard(n, rank_, size_);
    const uint64_t call = FlatPublish(data, n, lo, hi, "an exchange (weights or gradients)");
    for (int p = 0; p < size_; ++p) {
      if (p == rank_) continue;
      const auto [plo, phi] = Shard(n, p, size_);
      std::memcpy(data + plo, FlatSlot(p, call) + plo, (phi - plo) * sizeof(float));
    }
  }
  void FreeFlatWindow() const {
    if (flat_window_ == MPI_WIN_NULL) return;
    MPI_Win_unlock_all(flat_window_);
    MPI_Win_free(&flat_window_);
    flat_capacity_ = 0;
  }

  int RingChunk(int c) const { return ((c % size_) + size_) % size_; }
  int RingLeft() const { return (rank_ + size_ - 1) % size_; }
  int RingRight() const { return (rank_ + 1) % size_; }

  // A non-blocking operation on large buffers in pieces an int counts, each waited for (Wait).
  template <class F>
  void Chunks(size_t n, const std::string& what, F&& op) const {
    constexpr size_t kMax = size_t(1) << 30;
    for (size_t at = 0; at < n || (n == 0 && at == 0); at += kMax) {
      MPI_Request r;
      Check(op(at, int(std::min(kMax, n - at)), &r), "an MPI collective");
      Wait(&r, 1, what);
      if (n == 0) break;
    }
  }

  void Check(int rc, const char* call) const {
    if (rc == MPI_SUCCESS) return;
    char text[MPI_MAX_ERROR_STRING];
    int length = 0;
    MPI_Error_string(rc, text, &length);
    throw Error(std::string(call) + " failed on rank " + std::to_string(rank_) + ": " + std::string(text, size_t(length)));
  }

  // Waits for a non-blocking operation, polling: meanwhile a stop request (Ctrl-C, or mpirun
  // ending the job because a rank died) or another rank's failure ends the wait with an error
  // instead of a process stuck in MPI for ever (no call here blocks). Spins, then naps
  // (a rank waiting for rank 0's collect stage costs no CPU).
  void Wait(MPI_Request* requests, int count, const std::string& what) const {
    Poll([&] {
      int done = 0;
      MPI_Testall(count, requests, &done, MPI_STATUSES_IGNORE);
      return done != 0;
    }, [&] { return what; });
  }
  // Polls `done` until it is true (the loop of Wait, above); `what` names the wait in its error.
  template <class Done, class What>
  void Poll(Done&& done, What&& what) const {
    if (done()) return;
    const double start = MPI_Wtime();
    double stop_seen = -1;
    long polls = 0;
    struct Waited {  // the time spent here, however the wait ends
      const MpiJob& job;
      double start;
      ~Waited() { job.stats_.waiting_seconds += MPI_Wtime() - start; }
    } waited_here{*this, start};
    double peers_checked = start;
    while (!done()) {
      if (rank_ == 0) TakeFailure();
      // A rank on this machine that died will never come, patient or not: mpirun is about to end
      // this one (SIGTERM, then SIGKILL about a second later). Say so now, while there is time to
      // write the run's summary.
      if (const double now = MPI_Wtime(); now - peers_checked > 0.02) {
        peers_checked = now;
        if (const auto dead = DeadPeer()) {
          throw Error("the MPI job is ending: rank " + std::to_string(dead->first) + " (pid " + std::to_string(dead->second) +
                      ") on this machine died while rank " + std::to_string(rank_) + " of " + std::to_string(size_) +
                      " waited for it (" + std::string(what()) + "); what the last checkpoint holds is kept: continue "
                      "with mpirun -np N mimic run --resume RUN_FOLDER (any N)");
        }
      }
      // A stop request reaches the ranks at about the same time (mpirun passes Ctrl-C on to
      // all), and the stages agree on it at their next step: give the others 0.3 s to arrive.
      // mpirun's SIGKILL follows its SIGTERM after about 1 s.
      if (StopRequested() && stop_seen < 0 && !PatientWaits::Active()) stop_seen = MPI_Wtime();
      if (stop_seen >= 0 && MPI_Wtime() - stop_seen > 0.3) {
        throw Error("the MPI job is ending while rank " + std::to_string(rank_) + " of " + std::to_string(size_) +
                    " waited for the others (" + std::string(what()) + "): stopped (Ctrl-C), or another rank stopped or died "
                    "(mpirun's message names it); what the last checkpoint holds is kept: continue with "
                    "mpirun -np N mimic run --resume RUN_FOLDER (any N)");
      }
      // Poll for 2 ms (the ranks of a data-parallel step arrive up to a millisecond or two apart:
      // napping after 200 polls, as before, made rank 0 wait 1.0 s over the CNN's three epochs
      // on two ranks, polling 0.7 s), yielding the core after 200 polls to any process that
      // shares it (the other rank, when the machine is busy: spinning on made the suite's MPI
      // tests 5x slower beside another process's real-time job); with more ranks than cores not
      // at all. Then sleep between polls, longer the longer the wait (from 50 us to 1 ms: a rank
      // asleep for rank 0's collect stage must cost nothing).
      const double waited = MPI_Wtime() - start;
      if (waited <= spin_seconds_ && ++polls > 200) sched_yield();  // a rank sharing this core goes first
      if (waited > spin_seconds_) Nap(std::min(1000L, 50L << std::min(5L, long((waited - spin_seconds_) / 0.001))));
    }
  }

  // A rank on this machine whose process is gone, a zombie, or another process by now: its rank and pid.
  std::optional<std::pair<int, int>> DeadPeer() const {
    for (const Peer& p : local_peers_) {
      char state = 0;
      unsigned long long started = 0;
      const int read = ProcessStat(p.pid, &state, &started);
      if (read == 0 || (read == 1 && (state == 'Z' || state == 'X' || started != p.started))) return std::pair{p.rank, p.pid};
    }
    return std::nullopt;
  }
  // /proc/<pid>/stat's state and start time: 1 read, 0 no such process, -1 cannot tell.
  static int ProcessStat(int pid, char* state, unsigned long long* started) {
    char path[64];
    std::snprintf(path, sizeof path, "/proc/%d/stat", pid);
    FILE* f = std::fopen(path, "r");
    if (f == nullptr) return errno == ENOENT ? 0 : -1;
    char text[1024];
    const size_t n = std::fread(text, 1, sizeof text - 1, f);
    std::fclose(f);
    text[n] = '\0';
    const char* p = std::strrchr(text, ')');  // "pid (name) S ppid ...": the fields after the name
    if (p == nullptr || p[1] != ' ') return -1;
    *state = p[2];
    // starttime is field 22; the state is field 3.
    const char* q = p + 2;
    for (int field = 3; field < 22 && q != nullptr; ++field) {
      q = std::strchr(q, ' ');
      if (q != nullptr) ++q;
    }
    if (q == nullptr) return -1;
    *started = std::strtoull(q, nullptr, 10);
    return 1;
  }

  void TakeFailure() const {
    int arrived = 0;
    MPI_Status status;
    MPI_Test(&failure_request_, &arrived, &status);
    if (!arrived) return;
    int length = 0;
    MPI_Get_count(&status, MPI_CHAR, &length);
    throw Error("rank " + std::to_string(status.MPI_SOURCE) + " of " + std::to_string(size_) +
                " failed: " + std::string(failure_, size_t(std::max(0, length))) + " (its log: log.rank" +
                std::to_string(status.MPI_SOURCE) + ".txt)");
  }

  // The time of one collective call, in stats_ (a call made inside another counts once).
  struct Timed {
    explicit Timed(const MpiJob& job) : job(job), outer(job.depth_++ == 0), start(outer ? MPI_Wtime() : 0) {}
    ~Timed() {
      if (--job.depth_ != 0) return;
      ++job.stats_.calls;
      job.stats_.seconds += MPI_Wtime() - start;
    }
    const MpiJob& job;
    bool outer;
    double start;
  };
  static constexpr size_t kFlatHeader = 64;  // a rank's flag, alone on its cache line
  static_assert(std::atomic<uint64_t>::is_always_lock_free, "the flags are shared between processes");

  int rank_ = 0, size_ = 1, local_size_ = 1;
  struct Peer {
    int rank, pid;
    unsigned long long started;  // /proc/<pid>/stat's start time
  };
  std::vector<Peer> local_peers_;  // the other ranks on this machine that this rank can see
  bool ended_ = false;
  mutable CollectiveStats stats_;
  mutable int depth_ = 0;
  mutable char failure_[2048] = {};
  mutable MPI_Request failure_request_ = MPI_REQUEST_NULL;
  MPI_Comm ring_ = MPI_COMM_NULL;
  MPI_Comm node_ = MPI_COMM_NULL;  // every rank, when all are on this machine (else none)
  size_t shm_min_ = kShmMin;
  mutable MPI_Win window_ = MPI_WIN_NULL;
  mutable std::vector<float*> shm_base_;  // each rank's slots in the window
  mutable size_t shm_capacity_ = 0;       // floats a slot holds
  mutable uint64_t shm_calls_ = 0;
  mutable bool shm_logged_ = false;
  mutable MPI_Win flat_window_ = MPI_WIN_NULL;
  mutable std::vector<char*> flat_base_;  // each rank's flag and slots in the flat window
  mutable size_t flat_capacity_ = 0;      // floats a slot holds
  mutable uint64_t flat_calls_ = 0;
  mutable bool flat_logged_ = false;
  double spin_seconds_ = kSpinSeconds;
  mutable std::vector<float> ring_buffer_;  // the chunk coming from the left
};

}  // namespace

std::unique_ptr<Job> JoinJob() {
  if (LauncherSize() == 0) return nullptr;
  return std::make_unique<MpiJob>();
}

#else

bool MpiBuiltIn() { return false; }

std::unique_ptr<Job> JoinJob() {
  if (LauncherSize() > 1) {
    spdlog::warn("started by mpirun with {} ranks, but this mimic was built without MPI (MIMIC_MPI is OFF: install "
                 "libopenmpi-dev and build again): every process runs the whole pipeline on its own",
                 LauncherSize());
  }
  return nullptr;
}

#endif

}  // namespace mimic
