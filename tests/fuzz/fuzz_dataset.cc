// Fuzzes the dataset loader: manifest.json, labels.csv and frames.csv from the input (split at
// the first two 0xFF bytes); every problem must be a mimic::Error naming the file, never a crash.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <mimic/image_io.h>
#include <opencv2/core.hpp>

#include "targets.h"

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
  mimic::fuzz::DatasetInput(dir, std::string(reinterpret_cast<const char*>(data), size));
  return 0;
}
