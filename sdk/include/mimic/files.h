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

}  // namespace mimic
