// Datasets: written and read back, every bad row named by file:line and field; augmentation.
#include <functional>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <mimic/dataset.h>
#include <mimic/error.h>
#include <mimic/files.h>
#include <nlohmann/json.hpp>

#include "workflow/augment.h"

namespace mimic {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mimic_ds_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void Write(int n) {
    DatasetWriter w(dir_, 5, "test");
    for (int i = 0; i < n; ++i) {
      cv::Mat img(8, 8, CV_8UC3, cv::Scalar(i, 2 * i, 3 * i));
      w.Add(img, Label{i % 2 ? LabelKind::kRobot : LabelKind::kHand, {0.1 + 0.2 * (i % 5), 0.5}, true}, "cam");
    }
  }
  void ReplaceLine(int line, const std::string& text) {
    std::ifstream in(dir_ / "labels.csv");
    std::vector<std::string> lines;
    std::string l;
    while (std::getline(in, l)) lines.push_back(l);
    lines.at(line - 1) = text;
    std::ofstream out(dir_ / "labels.csv");
    for (const auto& x : lines) out << x << "\n";
  }
  std::string LoadError() {
    try {
      Dataset::Load(dir_);
    } catch (const Error& e) {
      return e.what();
    }
    return "(loaded)";
  }
  fs::path dir_;
};

TEST_F(DatasetTest, WrittenFramesReadBack) {
  Write(6);
  const Dataset d = Dataset::Load(dir_);
  ASSERT_EQ(d.size(), 6u);
  EXPECT_EQ(d.grid(), 5);
  EXPECT_EQ(d.items()[3].kind, LabelKind::kRobot);
  EXPECT_EQ(d.items()[3].cell, CellOf(0.7, 0.5, 5));
  EXPECT_NEAR(d.items()[3].point.u, 0.7, 1e-6);
  EXPECT_EQ(d.Image(2).at<cv::Vec3b>(0, 0), cv::Vec3b(2, 4, 6));
}

TEST_F(DatasetTest, ASecondWriterContinuesTheDataset) {
  Write(3);
  Write(2);
  const Dataset d = Dataset::Load(dir_);
  ASSERT_EQ(d.size(), 5u);
  EXPECT_EQ(d.items()[4].file, "images/000004.png");
}

TEST_F(DatasetTest, AnotherGridIsRefused) {
  Write(1);
  EXPECT_THROW(DatasetWriter(dir_, 4, "test"), Error);
}

TEST_F(DatasetTest, BadRowsNameFileLineAndField) {
  Write(3);
  const std::string csv = (dir_ / "labels.csv").string();
  ReplaceLine(3, "images/000001.png,0.3,x,7,robot,cam");
  EXPECT_THAT(LoadError(), HasSubstr(csv + ":3: field 'v' is not a number: 'x'"));
  ReplaceLine(3, "images/000001.png,1.3,0.5,7,robot,cam");
  EXPECT_THAT(LoadError(), HasSubstr(csv + ":3: field 'u' must be in [0, 1], got 1.3"));
  ReplaceLine(3, "images/000001.png,0.3,0.5,8,robot,cam");
  EXPECT_THAT(LoadError(), HasSubstr(csv + ":3: field 'cell' is 8, but u, v lie in cell 11"));
  ReplaceLine(3, "images/000001.png,0.3,0.5,11,elbow,cam");
  EXPECT_THAT(LoadError(), HasSubstr(csv + ":3: field 'kind' must be hand or robot, got 'elbow'"));
  ReplaceLine(3, "images/nope.png,0.3,0.5,11,robot,cam");
  EXPECT_THAT(LoadError(), HasSubstr(csv + ":3: field 'file': "));
  ReplaceLine(3, "images/000001.png,0.3,0.5,11");
  EXPECT_THAT(LoadError(), HasSubstr(csv + ":3: expected 6 fields"));
  ReplaceLine(1, "file,u,v");
  EXPECT_THAT(LoadError(), HasSubstr(csv + ":1: the header must be"));
}

TEST_F(DatasetTest, BadManifestIsNamed) {
  Write(1);
  std::ofstream(dir_ / "manifest.json") << "{\"format\": \"mimic-dataset\", \"grid\": 0}";
  EXPECT_THAT(LoadError(), HasSubstr("manifest.json: field 'grid' must be an integer from 1 to 64"));
  std::ofstream(dir_ / "manifest.json") << "{oops";
  EXPECT_THAT(LoadError(), HasSubstr("manifest.json: not valid JSON"));
  // Found by fuzz_dataset: valid JSON of the wrong shape was nlohmann's type_error, not a
  // mimic::Error naming the file.
  std::ofstream(dir_ / "manifest.json") << "0";
  EXPECT_THAT(LoadError(), HasSubstr("manifest.json: must be a JSON object"));
  std::ofstream(dir_ / "manifest.json") << "{\"format\": 1, \"grid\": 5}";
  EXPECT_THAT(LoadError(), HasSubstr("manifest.json: field 'format' must be \"mimic-dataset\""));
}

// Issue 20: the manifest's own fields were not checked (a count of -1, frames: 5 for 300 rows, a
// key given twice, a height the images do not have).
TEST_F(DatasetTest, TheManifestsFieldsAreCheckedAgainstTheRows) {
  Write(6);
  const fs::path manifest = dir_ / "manifest.json";
  nlohmann::json good = nlohmann::json::parse(ReadFile(manifest));
  EXPECT_FALSE(good.contains("in_progress")) << "a writer that finished says so";
  EXPECT_EQ(good["count"], 6);
  EXPECT_EQ(good["frames"], 6);
  const auto with = [&](const std::string& key, const nlohmann::json& value) {
    nlohmann::json j = good;
    j[key] = value;
    std::ofstream(manifest) << j.dump(2);
    return LoadError();
  };
  const std::string m = manifest.string() + ": ";
  EXPECT_THAT(with("count", -1), HasSubstr(m + "field 'count' must be an integer from 0 to "));
  EXPECT_THAT(with("count", -1), HasSubstr(", got -1"));
  EXPECT_THAT(with("count", "6"), HasSubstr(m + "field 'count' must be an integer"));
  EXPECT_THAT(with("frames", 5), HasSubstr(m + "field 'frames' is 5, but frames.csv lists images: 6; set it to 6"));
  EXPECT_THAT(with("count", 300), HasSubstr(m + "field 'count' is 300, but labels.csv has labels: 6"));
  EXPECT_THAT(with("height", 64), HasSubstr(m + "fields 'width' and 'height' are 8x64, but "));
  EXPECT_THAT(with("height", 64), HasSubstr("000000.png is 8x8"));
  EXPECT_THAT(with("version", 2), HasSubstr(m + "field 'version' is 2; this mimic reads version 1 datasets"));
  EXPECT_THAT(with("made_by", 3), HasSubstr(m + "field 'made_by' must be a string, got 3"));
  EXPECT_THAT(with("in_progress", "yes"), HasSubstr(m + "field 'in_progress' must be true or false"));
  std::ofstream(manifest) << R"({"format": "mimic-dataset", "grid": 5, "count": 6, "count": 7})";
  EXPECT_THAT(LoadError(), HasSubstr(m + "field 'count' is given twice; keep one"));
  // A writer that has it open (or was stopped by a crash) may be behind its rows: still read.
  EXPECT_EQ(with("in_progress", true), "(loaded)");
  nlohmann::json behind = good;
  behind["in_progress"] = true;
  behind["frames"] = 2;
  behind["count"] = 0;
  std::ofstream(manifest) << behind.dump();
  EXPECT_EQ(LoadError(), "(loaded)");
  behind["frames"] = 9;  // but never ahead
  std::ofstream(manifest) << behind.dump();
  EXPECT_THAT(LoadError(), HasSubstr("field 'frames' is 9, but frames.csv lists images: 6"));
  std::ofstream(manifest) << good.dump();
  EXPECT_EQ(LoadError(), "(loaded)");
}

TEST_F(DatasetTest, AWriterHoldsItsFolderAndAnotherIsRefused) {
  Write(2);
  {
    DatasetWriter first(dir_, 5, "test");
    EXPECT_TRUE(nlohmann::json::parse(ReadFile(dir_ / "manifest.json")).value("in_progress", false));
    try {
      DatasetWriter second(dir_, 5, "test");
      ADD_FAILURE() << "a second writer of the same folder was allowed";
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr(dir_.string() + ": another mimic is writing into this dataset right now"));
    }
  }
  DatasetWriter again(dir_, 5, "test");  // once the first is gone
  EXPECT_EQ(again.frames(), 2u);
}

TEST_F(DatasetTest, ALabellerAndAWriterNeverHoldOneFolderAtOnce) {
  Write(2);
  const auto refused = [&](const std::function<void()>& open) {
    try {
      open();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(allowed)");
  };
  {
    DatasetWriter writer(dir_, 5, "test");  // a recording still running
    EXPECT_THAT(
        refused([&] { LabelBook book(dir_); }),
        HasSubstr(dir_.string() + ": another mimic is writing into this dataset right now"));
  }
  {
    LabelBook book(dir_);  // a labeller at work
    EXPECT_THAT(
        refused([&] { DatasetWriter writer(dir_, 5, "test"); }),
        HasSubstr(dir_.string() + ": another mimic is writing into this dataset right now"));
    EXPECT_THAT(refused([&] { LabelBook second(dir_); }), HasSubstr("another mimic is writing"));
    EXPECT_EQ(book.dataset().frames().size(), 2u);
  }
  LabelBook after(dir_);  // once the others are gone
  EXPECT_EQ(after.dataset().frames().size(), 2u);
  // A folder that is not there still gets Dataset::Load's own message.
  EXPECT_THAT(refused([&] { LabelBook none(dir_ / "absent"); }), HasSubstr("absent"));
}

TEST(Augment, NeverMovesAnythingAndRepeatsWithTheSeed) {
  cv::Mat img(16, 16, CV_8UC3, cv::Scalar(40, 40, 40));
  img.at<cv::Vec3b>(5, 9) = cv::Vec3b(200, 200, 200);
  AugmentOptions o;
  o.probability = 1.0;
  o.salt_pepper = 0.0;  // noise pixels would be other bright spots
  for (uint64_t seed = 0; seed < 20; ++seed) {
    std::mt19937_64 a(seed), b(seed);
    const cv::Mat x = Augment(img, o, a), y = Augment(img, o, b);
    EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0.0);
    cv::Point at;
    cv::Mat grey;
    cv::extractChannel(x, grey, 0);
    cv::minMaxLoc(grey, nullptr, nullptr, nullptr, &at);
    EXPECT_EQ(at, cv::Point(9, 5)) << "seed " << seed;
  }
}

TEST(Augment, SaltAndPepperTouchesAboutTheAskedShare) {
  cv::Mat img(100, 100, CV_8UC3, cv::Scalar(128, 128, 128));
  AugmentOptions o;
  o.probability = 1.0;
  o.brightness = 0;
  o.contrast_min = 1.0;
  o.salt_pepper = 0.1;
  std::mt19937_64 rng(3);
  const cv::Mat x = Augment(img, o, rng);
  int changed = 0;
  for (int y = 0; y < 100; ++y)
    for (int xx = 0; xx < 100; ++xx) changed += x.at<cv::Vec3b>(y, xx)[0] != 128;
  EXPECT_GT(changed, 0);
  EXPECT_LE(changed, 1000);
}

}  // namespace
}  // namespace mimic
