// Every input a fuzzer ever crashed (or that a review found by reading the fuzz targets) is kept
// in tests/data/fuzz/regressions/<target>/ and replayed here through the fuzz target's own body:
// it must end in a mimic::Error or load, and never throw anything else.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>

#include <mimic/files.h>
#include <mimic/image_io.h>
#include <opencv2/core.hpp>

#include "fuzz/targets.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

TEST(FuzzRegressions, DatasetInputsEndInAClearErrorOrLoad) {
  const fs::path dir = fs::temp_directory_path() / ("mimic_fuzz_regress_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "images");
  WritePng(dir / "images/000000.png", cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(7)));
  int n = 0;
  for (const auto& e : fs::directory_iterator(fs::path(MIMIC_SOURCE_DIR) / "tests/data/fuzz/regressions/dataset")) {
    EXPECT_NO_THROW(fuzz::DatasetInput(dir, ReadFile(e.path()))) << e.path();
    ++n;
  }
  EXPECT_GE(n, 5);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mimic
