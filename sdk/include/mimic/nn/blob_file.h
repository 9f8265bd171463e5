// The file format of weights and checkpoints: named float arrays with a versioned header, a
// description that must match, and a checksum.
//
//   "MIMICNN\0"  u32 version  str kind  str description  u32 count
//   count x (str name  u32 rows  u32 cols  f32[rows*cols])         u64 FNV-1a of all before
//
// str is u32 length + bytes; little-endian. Written atomically (temporary file, fsync, rename):
// a crash leaves the old file or the new one.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "mimic/nn/tensor.h"

namespace mimic::nn {

inline constexpr uint32_t kBlobFormatVersion = 1;

struct BlobFile {
  std::string kind;         // "weights", "checkpoint", ...
  std::string description;  // e.g. Network::Describe()
  std::vector<std::pair<std::string, Matrix>> blobs;

  const Matrix* Find(const std::string& name) const;
};

void SaveBlobFile(const std::filesystem::path& path, const std::string& kind,
                  const std::string& description,
                  const std::vector<std::pair<std::string, const Matrix*>>& blobs);

// Throws mimic::Error naming the file on a missing, truncated, corrupt or unknown-version file.
BlobFile LoadBlobFile(const std::filesystem::path& path);

}  // namespace mimic::nn
