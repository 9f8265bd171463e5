// Writing files so that a crash or Ctrl-C never leaves a half-written one behind: for run
// folders, datasets, weights and checkpoints alike.
#pragma once

#include <filesystem>
#include <string>

namespace mimic {

// Writes `content` to `path` through a temporary file in the same folder, fsync, then rename:
// readers see the old file or the new one, never a mix. Throws mimic::Error naming the path.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& content);

// The whole file; throws mimic::Error naming the path if it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

// A folder written as one piece (a checkpoint of several files): write into Begin()'s folder,
// then Commit() swaps it in for `dir`. A crash at any moment leaves either the old folder or the
// new one, whole; Recover() (call it before reading `dir`) finishes or undoes an interrupted swap.
//
//   FolderCommit ckpt(out / "checkpoint");
//   const auto tmp = ckpt.Begin();       // out/checkpoint.new, empty
//   policy.Save(tmp / "policy");  WriteFileAtomic(tmp / "progress.json", ...);
//   ckpt.Commit();                       // out/checkpoint is the new one
class FolderCommit {
 public:
  explicit FolderCommit(std::filesystem::path dir);
  std::filesystem::path Begin();
  void Commit();
  // True if `dir` exists afterwards.
  bool Recover();
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_, next_, old_;
};

// Keeps a CSV file's header and the rows whose first field is an integer <= `last` (rewritten
// atomically): after resuming from a checkpoint, the rows of work done after it are dropped.
void TruncateCsvRows(const std::filesystem::path& path, long long last);

}  // namespace mimic
