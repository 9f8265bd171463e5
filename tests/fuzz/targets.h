// The bodies of the fuzz targets, shared by the libFuzzer programs (tests/fuzz/fuzz_*.cc) and by
// the regression tests that replay every crash ever found (tests/fuzz_regressions_test.cc,
// tests/data/fuzz/regressions/<target>/). Each feeds one input to a parser of what mimic reads
// from disk; a bad input must end in mimic::Error (caught here) and nothing else: any other
// exception escapes and fails the test, a crash or a sanitizer report fails the fuzzer.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include <mimic/dataset.h>
#include <mimic/error.h>

namespace mimic::fuzz {

inline void WriteBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// manifest.json, labels.csv and frames.csv from one input, split at the first two 0xFF bytes,
// into `dir` (which holds images/000000.png); then Dataset::Load.
inline void DatasetInput(const std::filesystem::path& dir, const std::string& all) {
  const size_t a = all.find('\xff');
  const size_t b = a == std::string::npos ? std::string::npos : all.find('\xff', a + 1);
  WriteBytes(dir / "manifest.json", all.substr(0, a));
  WriteBytes(dir / "labels.csv", a == std::string::npos ? "" : all.substr(a + 1, b == std::string::npos ? std::string::npos : b - a - 1));
  if (b == std::string::npos) {
    std::filesystem::remove(dir / "frames.csv");
  } else {
    WriteBytes(dir / "frames.csv", all.substr(b + 1));
  }
  try {
    const Dataset d = Dataset::Load(dir);
    (void)d.frames().size();
  } catch (const Error&) {
  }
}

}  // namespace mimic::fuzz
