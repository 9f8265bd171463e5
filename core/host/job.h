// The job `mimic run` is one rank of: under `mpirun -np N` (OpenMPI, MPICH; Slurm's srun) with
// a host built with MIMIC_MPI, an MPI job whose Collective (mimic/collective.h) the host hands to
// every component and stage; otherwise none (mimic::SingleProcess()).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <mimic/collective.h>

namespace mimic {

// What a rank's collective calls cost since the last TakeStats(): how many, their time, and the
// part of it spent waiting for the other ranks (the rest moves and adds the numbers).
struct CollectiveStats {
  uint64_t calls = 0;
  double seconds = 0, waiting_seconds = 0;
};

// The host's side of a job: the Collective, and how the job ends.
class Job : public Collective {
 public:
  // This rank's CollectiveStats since the last call; starts them again.
  virtual CollectiveStats TakeStats() = 0;
  // This rank's run has ended with `status` (an exit status of runner.h). 0 on every rank: the
  // job ends cleanly (MPI_Finalize); the host passes 0 too when the ranks agreed on a stop
  // (RunOptions::agreed_end), and exits with its own status after. Anything else: the whole job is ended now (MPI_Abort), so
  // that no rank waits forever for one that has left.
  virtual void End(int status) = 0;
  // This rank failed with `message`: rank 0 hears it (its waits end with an error naming this
  // rank and the message, which lands in summary.json), then the job is ended.
  virtual void ReportFailure(const std::string& message) = 0;
};

// Joins the MPI job when mimic was started by mpirun (its environment says so) and built with
// MIMIC_MPI; null otherwise (with a warning if mpirun started it but MPI is not built in).
// Throws mimic::Error when MPI cannot start.
std::unique_ptr<Job> JoinJob();

// Whether this host was built with MPI (MIMIC_MPI).
bool MpiBuiltIn();

}  // namespace mimic
