// The job `mimic run` is one rank of: under `mpirun -np N` (OpenMPI, MPICH; Slurm's srun) with
// a host built with MIMIC_MPI, an MPI job whose Collective (mimic/collective.h) the host hands to
// every component and stage; otherwise none (mimic::SingleProcess()).
#pragma once

#include <memory>
#include <string>

#include <mimic/collective.h>

namespace mimic {

// The host's side of a job: the Collective, and how the job ends.
class Job : public Collective {
 public:
  // This rank's run has ended with `status` (an exit status of runner.h). 0 on every rank: the
  // job ends cleanly (MPI_Finalize). Anything else: the whole job is ended now (MPI_Abort), so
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
