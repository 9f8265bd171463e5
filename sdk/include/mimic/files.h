// Writing files so that a crash or Ctrl-C never leaves a half-written one behind: for run
// folders, datasets, weights and checkpoints alike.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace mimic {

// Writes `content` to `path` through a temporary file in the same folder, fsync, then rename:
// readers see the old file or the new one, never a mix. Throws mimic::Error naming the path.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& content);

// Upper bounds on what ReadFile reads, per kind of file: a file larger than its kind's bound is
// refused before a byte is read (a pipeline or a summary is never a gigabyte; /dev/zero, which
// is not a regular file, is refused anyway).
inline constexpr uint64_t kMaxJsonBytes = 64ull << 20;       // summary, manifest, progress, cache
inline constexpr uint64_t kMaxPipelineBytes = 16ull << 20;   // a pipeline YAML (configs/ are a few KB)
inline constexpr uint64_t kMaxCsvBytes = 1ull << 30;         // labels.csv, frames.csv, metrics
inline constexpr uint64_t kMaxWeightsBytes = 8ull << 30;     // weights, checkpoints

// The whole of one regular file (a symlink is followed to what it names), at most `max_bytes`.
// Opening never blocks (a FIFO is refused, not waited on), and the read stops with an error as
// soon as a stop is requested (Ctrl-C). Throws mimic::Error naming the path and saying what it
// is when it is not a file: "does not exist", "is a directory", "is a FIFO (named pipe)", "is a
// character device", "is N bytes, more than the M a ... may have".
std::string ReadFile(const std::filesystem::path& path, uint64_t max_bytes = kMaxJsonBytes);

// Empty if `path` names a regular file (after symlinks) that can be opened for reading; else
// why not, as ReadFile would say it ("does not exist", "is a directory", ...).
std::string WhyNotAFile(const std::filesystem::path& path);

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

// An advisory lock (flock) on a folder, held until the object goes or the process ends: the
// kernel drops it when the process dies, even by SIGKILL, so a crash never leaves a stale lock.
// Two writers of one dataset at once (two `mimic record -o DIR`) would interleave their rows.
class FolderLock {
 public:
  FolderLock() = default;
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;
  // Locks `dir` (an existing folder) for this object: false when another process (or another
  // FolderLock) holds it; throws mimic::Error naming the folder when it cannot be opened.
  bool Lock(const std::filesystem::path& dir);
  void Unlock();
  bool locked() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

// Keeps a CSV file's header and the rows whose first field is an integer <= `last` (rewritten
// atomically): after resuming from a checkpoint, the rows of work done after it are dropped.
void TruncateCsvRows(const std::filesystem::path& path, long long last);

}  // namespace mimic
