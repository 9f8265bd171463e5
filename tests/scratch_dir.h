// A test fixture with a scratch folder of its own (named after the test and the process), removed
// afterwards, and small helpers to write and read files in it.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace mimic::test {

inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

class ScratchDirTest : public ::testing::Test {
 protected:
  explicit ScratchDirTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    d_ = std::filesystem::temp_directory_path() /
         (prefix_ + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
          std::to_string(::getpid()));
    std::filesystem::remove_all(d_);
    std::filesystem::create_directories(d_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(d_, ec);
  }
  // Writes `text` to `name` in the scratch folder; its path.
  std::string Write(const std::string& name, const std::string& text) {
    std::ofstream(d_ / name, std::ios::binary) << text;
    return (d_ / name).string();
  }
  std::filesystem::path d_;

 private:
  std::string prefix_;
};

}  // namespace mimic::test
