// Fuzzes the dataset loader: manifest.json, labels.csv and frames.csv from the input (split at
// the first two 0xFF bytes); every problem must be a mimic::Error naming the file, never a crash.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <mimic/dataset.h>
#include <mimic/error.h>
#include <mimic/image_io.h>
#include <opencv2/core.hpp>

namespace fs = std::filesystem;

namespace {
fs::path dir;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  dir = fs::temp_directory_path() / ("mimic_fuzz_dataset_" + std::to_string(::getpid()));
  fs::create_directories(dir / "images");
  mimic::WritePng(dir / "images/000000.png", cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(7)));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  const size_t a = all.find('\xff');
  const size_t b = a == std::string::npos ? std::string::npos : all.find('\xff', a + 1);
  const std::string manifest = all.substr(0, a);
  const std::string labels = a == std::string::npos ? "" : all.substr(a + 1, b == std::string::npos ? std::string::npos : b - a - 1);
  const std::string frames = b == std::string::npos ? "" : all.substr(b + 1);
  std::ofstream(dir / "manifest.json", std::ios::trunc) << manifest;
  std::ofstream(dir / "labels.csv", std::ios::trunc) << labels;
  if (b == std::string::npos) {
    fs::remove(dir / "frames.csv");
  } else {
    std::ofstream(dir / "frames.csv", std::ios::trunc) << frames;
  }
  try {
    const mimic::Dataset d = mimic::Dataset::Load(dir);
    (void)d.frames().size();
  } catch (const mimic::Error&) {
  }
  return 0;
}
