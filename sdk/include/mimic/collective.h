// Collective: what the processes of one job (`mpirun -np N mimic run PIPELINE`) share, for a
// component or a stage that trains data-parallel: each rank learns on its own shard (of a batch,
// of the experience), the gradients are summed over the ranks every step (in one flat buffer, or
// where they are: AllreduceSumEach), and every rank takes the same optimiser step; or each rank
// steps its shard of the weights and the shards are shared (ReduceScatterSum, AllGather: ZeRO).
//
//   const Collective& c = ctx.collective();   // ComponentContext, or StageContext::collective
//   grads.push_back(float(n));                // what this rank's gradient is worth
//   c.AllreduceSum(grads.data(), grads.size());
//
// The SDK knows no MPI: outside mpirun (and in tests) every component gets SingleProcess(), one
// rank of one, whose calls do nothing. The `mimic` host built with MIMIC_MPI hands out an MPI
// implementation when it was started by mpirun. Every call is collective: every rank must make
// the same calls, in the same order, with the same sizes, or the job waits forever (it does not:
// a rank that stops or dies ends the job, see docs/user-guide.md "Several processes (MPI)").
// Calls throw mimic::Error when the job ends under them (a rank failed, or Ctrl-C).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace mimic {

class Collective {
 public:
  virtual ~Collective();

  virtual int rank() const = 0;  // 0 .. size() - 1; rank 0 owns the run folder
  virtual int size() const = 0;  // ranks in the job
  // Ranks of the job on this machine (threads per rank: this machine's cores over it).
  virtual int local_size() const = 0;

  // Element-wise sum over the ranks, in place; every rank ends with the same values (with
  // OpenMPI's algorithms the same bits on every rank, which MPI does not promise: the trainers
  // compare their weights every 100 steps). The same seed and number of ranks give the same sums.
  virtual void AllreduceSum(float* data, size_t n) const = 0;
  virtual void AllreduceSum(double* data, size_t n) const = 0;
  // Element-wise maximum (minimum: of the negated values) over the ranks, in place.
  virtual void AllreduceMax(double* data, size_t n) const = 0;
  // `bytes` bytes from rank `root` to every rank, in place.
  virtual void Broadcast(void* data, size_t bytes, int root = 0) const = 0;
  virtual void Barrier() const = 0;

  // The two halves of an allreduce, for an optimiser sharded over the ranks (ZeRO stage 1,
  // Rajbhandari et al. 2020): the sum, then each rank steps its shard, then the shards are shared.
  // The shard of n numbers rank `rank` of `size` owns: [first, second), the size()-th parts in
  // rank order (the last ones shorter or empty).
  static std::pair<size_t, size_t> Shard(size_t n, int rank, int size);
  // Element-wise sum over the ranks of which this rank keeps its own shard (Shard(n, rank(),
  // size())); the rest of `data` is left undefined. The default sums the whole buffer (AllreduceSum);
  // the MPI job's: the first half of its ring (half the bytes), or the same through shared memory.
  virtual void ReduceScatterSum(float* data, size_t n) const;
  // Each rank's shard of `data` to every rank, in place: every rank ends with the same buffer.
  // The default broadcasts each shard from its rank; the MPI job's: the ring's second half (or shm).
  virtual void AllGather(float* data, size_t n) const;

  // Helpers on top of the above.
  // The sum over the ranks divided by size().
  void AllreduceAverage(float* data, size_t n) const;
  // AllreduceSum of each of `pieces` (a network's gradients, where they are), in place: each
  // piece of at least `pack_below` numbers by its own call, the smaller ones packed into one
  // buffer and summed by one call (the CNN: its 2.1 M fully connected weights in place, its
  // other 11 parameters in one buffer of 30,000). No copy of the large ones.
  void AllreduceSumEach(const std::vector<std::pair<float*, size_t>>& pieces, size_t pack_below = size_t(1) << 16) const;
  // `text` from rank `root` to every rank (its size first).
  void Broadcast(std::string& text, int root = 0) const;
  // True on every rank when `value` is the same on every rank (e.g. a hash of the weights).
  bool SameOnEveryRank(uint64_t value) const;
};

// While one lives (in any thread of this process), the job's waits for the other ranks do not
// give up on a stop request. Without it a wait that sees a stop gives the others 0.3 s, then
// ends the job (a rank that stopped must not wait for ever for ranks that will not come). For
// calls every live rank reaches however long it takes: the ranks' agreement on a stop (a rank
// the stop reached first waits there for the others to finish their step), a rank other than 0
// waiting for rank 0 between stages. If a rank dies, mpirun ends every rank.
class PatientWaits {
 public:
  PatientWaits();
  ~PatientWaits();
  PatientWaits(const PatientWaits&) = delete;
  PatientWaits& operator=(const PatientWaits&) = delete;
  // True while a PatientWaits lives.
  static bool Active();
};

// The job of one process: rank 0 of 1; the calls leave the data as it is.
const Collective& SingleProcess();

// A 64-bit FNV-1a hash of `bytes` bytes (to compare weights across ranks), continuing `seed`.
uint64_t HashBytes(const void* data, size_t bytes, uint64_t seed = 1469598103934665603ull);

}  // namespace mimic
