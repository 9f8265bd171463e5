// RunFolder: everything one run writes, in one folder that survives any crash or Ctrl-C.
//
//   runs/<pipeline>-<YYYYmmdd-HHMMSS>/
//     pipeline.yaml    the file as given          resolved.yaml  every parameter, defaults included
//     log.txt          the run's log              summary.json   status, stages, metrics (atomic)
//     01_<stage>/ ...  each stage's outputs
//   runs/latest -> the newest run folder
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <mimic/error.h>
#include <nlohmann/json.hpp>

#include "stage.h"

namespace mimic {

// A run folder that cannot be used for this run: another run holds it, or it holds another
// run and this is not a resume. Nothing was written; `mimic run` exits with status 2.
struct RunFolderRefused : Error {
  using Error::Error;
};

class RunFolder {
 public:
  // Creates a fresh folder under `root` named after `pipeline_name` and the local time (with a
  // suffix if that exists), or uses `exact` when it is not empty (created if missing). The folder
  // is locked (flock) for the object's lifetime: a second run into it, at the same time, is
  // refused (RunFolderRefused). Unless `resume`, an `exact` folder that holds a run already
  // (summary.json or pipeline.yaml) is refused as well; an `exact` folder that holds no run but
  // other files (the user's, or `/`) is always refused. `root`/latest is pointed at a new run
  // when it is mimic's link or absent.
  RunFolder(const std::filesystem::path& root, const std::string& pipeline_name,
            const std::filesystem::path& exact = {}, bool resume = false);
  ~RunFolder();
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  // Creates and returns the folder of the index-th stage (0-based): "01_<name>".
  std::filesystem::path StageDir(size_t index, const std::string& name) const;

  // Reads summary.json of an existing run folder (for --resume); throws mimic::Error.
  void LoadSummary();
  // summary.json, rewritten atomically after every change so it always tells what finished.
  nlohmann::json& summary() { return summary_; }
  void WriteSummary() const;
  // Why `root`/latest was not updated ("" if it was, or with `exact`).
  const std::string& latest_problem() const { return latest_problem_; }

 private:
  void Lock();
  std::filesystem::path dir_;
  nlohmann::json summary_;
  int lock_fd_ = -1;
  std::string latest_problem_;
};

// Local time as "2026-12-12T20:34:12".
std::string LocalTimestamp();

}  // namespace mimic
