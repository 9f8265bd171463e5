#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <mimic/error.h>
#include <mimic/files.h>
#include <unistd.h>
#include <mimic/image_io.h>
#include <opencv2/core.hpp>

namespace mimic {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path Temp(const std::string& name) {
  return fs::temp_directory_path() / ("mimic_png_" + std::to_string(::getpid()) + name);
}

TEST(ImageIo, BgrRoundTripIsExact) {
  cv::Mat image(17, 23, CV_8UC3);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(256));
  const fs::path p = Temp("rt.png");
  WritePng(p, image);
  const cv::Mat back = ReadPng(p);
  ASSERT_EQ(back.size(), image.size());
  ASSERT_EQ(back.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0);
  EXPECT_FALSE(fs::exists(p.string() + ".tmp" + std::to_string(::getpid())));
  fs::remove(p);
}

TEST(ImageIo, GreyIsReadAsBgr) {
  cv::Mat grey(8, 8, CV_8UC1, cv::Scalar(77));
  const fs::path p = Temp("grey.png");
  WritePng(p, grey);
  const cv::Mat back = ReadPng(p);
  EXPECT_EQ(back.type(), CV_8UC3);
  EXPECT_EQ(back.at<cv::Vec3b>(3, 3), cv::Vec3b(77, 77, 77));
  fs::remove(p);
}

TEST(ImageIo, ARoiWithAStrideIsWrittenCorrectly) {
  cv::Mat big(20, 20, CV_8UC3, cv::Scalar(1, 2, 3));
  big(cv::Rect(5, 5, 4, 4)).setTo(cv::Scalar(9, 8, 7));
  const fs::path p = Temp("roi.png");
  WritePng(p, big(cv::Rect(5, 5, 4, 4)));
  const cv::Mat back = ReadPng(p);
  EXPECT_EQ(back.cols, 4);
  EXPECT_EQ(back.at<cv::Vec3b>(2, 2), cv::Vec3b(9, 8, 7));
  fs::remove(p);
}

TEST(ImageIo, TruncatedAndMissingFilesNameThePath) {
  cv::Mat image(32, 32, CV_8UC3);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(256));
  const fs::path p = Temp("trunc.png");
  WritePng(p, image);
  fs::resize_file(p, fs::file_size(p) / 2);
  try {
    ReadPng(p);
    FAIL() << "a truncated PNG was read";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(p.string()));
  }
  fs::remove(p);
  EXPECT_THROW(ReadPng("/nonexistent/x.png"), Error);
  std::ofstream(p) << "not a png";
  EXPECT_THROW(ReadPng(p), Error);
  fs::remove(p);
}

TEST(ImageIo, UnsupportedTypeIsRefused) {
  cv::Mat f(4, 4, CV_32FC1, cv::Scalar(0.5));
  EXPECT_THROW(WritePng(Temp("f.png"), f), Error);
}

}  // namespace
}  // namespace mimic

namespace mimic {
namespace {

namespace fs = std::filesystem;

class FilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mimic_files_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

std::string Version(const fs::path& dir) { return ReadFile(dir / "v.txt"); }

void WriteVersion(FolderCommit& c, const std::string& v) {
  const fs::path next = c.Begin();
  WriteFileAtomic(next / "v.txt", v);
  WriteFileAtomic(next / "other.txt", v + v);
  c.Commit();
}

TEST_F(FilesTest, FolderCommitSwapsWholeFolders) {
  FolderCommit c(dir_ / "ckpt");
  EXPECT_FALSE(c.Recover());
  WriteVersion(c, "1");
  WriteVersion(c, "2");
  EXPECT_EQ(Version(dir_ / "ckpt"), "2");
  EXPECT_EQ(ReadFile(dir_ / "ckpt/other.txt"), "22");
  EXPECT_FALSE(fs::exists(dir_ / "ckpt.new"));
  EXPECT_FALSE(fs::exists(dir_ / "ckpt.old"));
}

TEST_F(FilesTest, FolderCommitRecoversFromACrashAtEachPoint) {
  FolderCommit c(dir_ / "ckpt");
  WriteVersion(c, "1");
  // Killed while writing the next one: the half-written folder is dropped, the last one kept.
  WriteFileAtomic(c.Begin() / "v.txt", "2-half");
  ASSERT_TRUE(c.Recover());
  EXPECT_EQ(Version(dir_ / "ckpt"), "1");
  EXPECT_FALSE(fs::exists(dir_ / "ckpt.new"));
  // Killed between the two renames (the old one moved aside, the new not yet in place): the
  // old one comes back.
  WriteFileAtomic(c.Begin() / "v.txt", "2");
  fs::rename(dir_ / "ckpt", dir_ / "ckpt.old");
  ASSERT_TRUE(c.Recover());
  EXPECT_EQ(Version(dir_ / "ckpt"), "1");
  // Killed after the new one is in place, before the old one is deleted.
  fs::create_directories(dir_ / "ckpt.old");
  ASSERT_TRUE(c.Recover());
  EXPECT_FALSE(fs::exists(dir_ / "ckpt.old"));
  EXPECT_EQ(Version(dir_ / "ckpt"), "1");
}

TEST_F(FilesTest, TruncateCsvRowsKeepsTheHeaderAndRowsUpToTheCheckpoint) {
  const fs::path csv = dir_ / "m.csv";
  WriteFileAtomic(csv, "epoch,loss\n1,0.5\n2,0.4\n3,0.3\n4,0.2\n5,0.1");  // the last line cut off mid-write
  TruncateCsvRows(csv, 3);
  EXPECT_EQ(ReadFile(csv), "epoch,loss\n1,0.5\n2,0.4\n3,0.3\n");
  TruncateCsvRows(csv, 0);
  EXPECT_EQ(ReadFile(csv), "epoch,loss\n");
  TruncateCsvRows(dir_ / "absent.csv", 3);  // nothing to do
  EXPECT_FALSE(fs::exists(dir_ / "absent.csv"));
}

}  // namespace
}  // namespace mimic
