// The real-world path (issue #6): opencv_camera on generated video files, image_folder, recording,
// and labelling (automatic, and by scripted clicks through the same code a window drives).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include <mimic/camera.h>
#include <mimic/dataset.h>
#include <mimic/files.h>
#include <mimic/image_io.h>
#include <mimic/position_estimator.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "workflow/labeling.h"
#include "workflow/recording.h"
#include "run_yaml.h"

namespace mimic {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class RealWorldTest : public test::ComponentsTest {
 protected:
  RealWorldTest() : ComponentsTest("mimic_real", MIMIC_BUILTIN_PLUGIN_DIR) {}

  // A video of `frames` frames whose grey level encodes the frame number (4 * i + 10).
  fs::path MakeVideo(int frames, double fps, cv::Size size = {96, 72}) {
    const fs::path path = dir_ / "clip.avi";
    cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, size);
    EXPECT_TRUE(writer.isOpened());
    for (int i = 0; i < frames; ++i) writer.write(cv::Mat(size, CV_8UC3, cv::Scalar::all(4 * i + 10)));
    return path;
  }
  // Records `frames` frames of the component "cam" (Reset with `seed`) into dir_/rec.
  RecordOptions RecordCam(int64_t frames, uint64_t seed) {
    RecordOptions o;
    o.out = dir_ / "rec";
    o.frames = frames;
    o.source = "cam";
    Get<Camera>("cam").Reset(seed);
    Record(Get<Camera>("cam"), "cam", o);
    return o;
  }
  static int FrameNumber(const cv::Mat& image) { return static_cast<int>(std::lround((cv::mean(image)[0] - 10) / 4)); }
};

TEST_F(RealWorldTest, VideoFileGivesEveryFrameInOrderWithStampsThenEnds) {
  const fs::path video = MakeVideo(45, 15.0);
  Build("  cam: {interface: camera, plugin: opencv_camera, params: {source: " + video.string() + "}}\n");
  Camera& cam = Get<Camera>("cam");
  EXPECT_EQ(cam.Info().width, 96);
  EXPECT_EQ(cam.Info().height, 72);
  EXPECT_DOUBLE_EQ(cam.Info().fps, 15.0);
  EXPECT_FALSE(cam.Info().live);
  Frame f;
  for (int i = 0; i < 45; ++i) {
    ASSERT_TRUE(cam.Grab(f).ok()) << "frame " << i;
    EXPECT_EQ(f.index, i);
    EXPECT_NEAR(f.stamp_s, i / 15.0, 1e-9);
    EXPECT_EQ(FrameNumber(f.image), i);
    EXPECT_EQ(f.image.type(), CV_8UC3);
  }
  EXPECT_EQ(cam.Grab(f).code(), Status::Code::kEndOfStream);
  EXPECT_EQ(cam.Grab(f).code(), Status::Code::kEndOfStream);  // stays ended, never hangs
  cam.Reset(0);  // rewinds
  ASSERT_TRUE(cam.Grab(f).ok());
  EXPECT_EQ(f.index, 0);
  EXPECT_EQ(FrameNumber(f.image), 0);
}

TEST_F(RealWorldTest, VideoFileCropResizeFramesLimitAndLoop) {
  const fs::path video = MakeVideo(10, 30.0);
  Build("  cam: {interface: camera, plugin: opencv_camera, params: {source: " + video.string() +
        ", crop: [0.25, 0.0, 0.5, 1.0], output_width: 32, output_height: 40, loop: true, frames: 25}}\n");
  Camera& cam = Get<Camera>("cam");
  EXPECT_EQ(cam.Info().width, 32);
  EXPECT_EQ(cam.Info().height, 40);
  Frame f;
  std::vector<int> seen;
  while (cam.Grab(f).ok()) {
    EXPECT_EQ(f.image.cols, 32);
    EXPECT_EQ(f.image.rows, 40);
    seen.push_back(FrameNumber(f.image));
  }
  ASSERT_EQ(seen.size(), 25u);  // `frames` ends the looping stream
  EXPECT_EQ(seen[9], 9);
  EXPECT_EQ(seen[10], 0);  // looped
  EXPECT_NEAR(f.stamp_s, 24 / 30.0, 1e-9);
}

TEST_F(RealWorldTest, LiveModeKeepsOnlyTheNewestFrame) {
  // A file read as a live camera arrives at its own rate (20 fps); a reader that takes 250 ms per
  // frame gets the newest frame each time, skipping the rest: no lag builds up.
  const fs::path video = MakeVideo(40, 20.0);
  Build("  cam: {interface: camera, plugin: opencv_camera, params: {source: " + video.string() + ", mode: live}}\n");
  Camera& cam = Get<Camera>("cam");
  EXPECT_TRUE(cam.Info().live);
  Frame f;
  ASSERT_TRUE(cam.Grab(f).ok());
  const auto start = std::chrono::steady_clock::now();
  std::vector<int> numbers;
  Status s;
  while ((s = cam.Grab(f)).ok()) {
    numbers.push_back(FrameNumber(f.image));
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // The frame is the one due now, not the next in the file: a queue would fall 4 frames behind
    // per read here (34 by the end); the tolerance leaves room for a loaded machine.
    EXPECT_NEAR(numbers.back(), std::min(39.0, 1 + wall * 20.0), 8.0) << "lag at frame " << numbers.size();
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  EXPECT_EQ(s.code(), Status::Code::kEndOfStream);
  ASSERT_GE(numbers.size(), 4u);
  EXPECT_LT(numbers.size(), 15u);  // most frames were skipped
  for (size_t i = 1; i < numbers.size(); ++i) EXPECT_GT(numbers[i], numbers[i - 1] + 2);
}

TEST_F(RealWorldTest, BadSourcesAreClearErrors) {
  EXPECT_THAT(BuildError("  cam: {interface: camera, plugin: opencv_camera, params: {source: no_such.mp4}}\n"),
              HasSubstr("parameter 'source': " + (dir_ / "no_such.mp4").string() + " does not exist"));
  std::ofstream(dir_ / "junk.mp4") << "not a video";
  EXPECT_THAT(BuildError("  cam: {interface: camera, plugin: opencv_camera, params: {source: junk.mp4, backend: ffmpeg}}\n"),
              HasSubstr("cannot open '" + std::string("junk.mp4") + "'"));
  EXPECT_THAT(BuildError("  cam: {interface: camera, plugin: opencv_camera, params: {source: '0', crop: [0.5, 0, 0.8, 1]}}\n"),
              HasSubstr("parameter 'crop'"));
}

TEST_F(RealWorldTest, ImageFolderPlaysInNaturalNameOrder) {
  const fs::path imgs = dir_ / "imgs";
  fs::create_directories(imgs);
  for (int i : {10, 2, 1, 33}) WritePng(imgs / ("frame" + std::to_string(i) + ".png"), cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(i)));
  std::ofstream(imgs / "notes.txt") << "ignored";
  Build("  cam: {interface: camera, plugin: image_folder, params: {folder: imgs, fps: 10}}\n");
  Camera& cam = Get<Camera>("cam");
  Frame f;
  std::vector<int> order;
  while (cam.Grab(f).ok()) {
    order.push_back(static_cast<int>(cv::mean(f.image)[0]));
    EXPECT_NEAR(f.stamp_s, (order.size() - 1) / 10.0, 1e-12);
  }
  EXPECT_EQ(order, (std::vector<int>{1, 2, 10, 33}));
}

TEST_F(RealWorldTest, ImageFolderSizeMismatchNamesTheFile) {
  const fs::path imgs = dir_ / "imgs";
  fs::create_directories(imgs);
  WritePng(imgs / "a.png", cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(1)));
  WritePng(imgs / "b.png", cv::Mat(9, 8, CV_8UC3, cv::Scalar::all(1)));
  Build("  cam: {interface: camera, plugin: image_folder, params: {folder: imgs}}\n");
  Frame f;
  ASSERT_TRUE(Get<Camera>("cam").Grab(f).ok());
  const Status s = Get<Camera>("cam").Grab(f);
  EXPECT_EQ(s.code(), Status::Code::kError);
  EXPECT_THAT(s.message(), HasSubstr("b.png: 8x9 px"));
}

// Records a pattern_camera (which knows the truth) and replays the recording with image_folder.
TEST_F(RealWorldTest, RecordThenReplayKeepsFramesStampsAndLabels) {
  Build("  cam: {interface: camera, plugin: pattern_camera, params: {motion: random, fps: 25}}\n");
  Camera& cam = Get<Camera>("cam");
  RecordOptions o;
  o.out = dir_ / "rec";
  o.frames = 30;
  o.every = 2;
  o.source = "cam";
  cam.Reset(3);
  const RecordResult r = Record(cam, "cam", o);
  EXPECT_EQ(r.written, 30);
  EXPECT_EQ(r.total, 30);
  const Dataset d = Dataset::Load(dir_ / "rec");
  ASSERT_EQ(d.frames().size(), 30u);
  EXPECT_EQ(d.size(), 30u);  // pattern_camera labels every frame
  EXPECT_EQ(d.frames()[1].index, 2);  // every second frame
  EXPECT_NEAR(d.frames()[1].stamp_s, 2 / 25.0, 1e-6);

  // Recording again appends, numbering after what is there.
  o.frames = 5;
  EXPECT_EQ(Record(cam, "cam", o).total, 35);
  EXPECT_EQ(Dataset::Load(dir_ / "rec").frames().back().file, "images/000034.png");

  components_.reset();
  Build("  replay: {interface: camera, plugin: image_folder, params: {folder: rec}}\n", "replay");
  Camera& replay = Get<Camera>("replay");
  Frame f;
  ASSERT_TRUE(replay.Grab(f).ok());
  ASSERT_TRUE(replay.Grab(f).ok());
  EXPECT_NEAR(f.stamp_s, 2 / 25.0, 1e-6);
  ASSERT_EQ(f.labels.size(), 1u);
  EXPECT_NEAR(f.labels[0].point.u, d.items()[1].point.u, 1e-6);
  int n = 2;
  while (replay.Grab(f).ok()) ++n;
  EXPECT_EQ(n, 35);
}

// Strips a dataset's labels, as a webcam recording would have none.
// As a webcam's recording would be: no labels (and a manifest that counts none).
void DropLabels(const fs::path& dir) {
  WriteFileAtomic(dir / "labels.csv", "file,u,v,cell,kind,source\n");
  nlohmann::json manifest = nlohmann::json::parse(ReadFile(dir / "manifest.json"));
  manifest["count"] = 0;
  WriteFileAtomic(dir / "manifest.json", manifest.dump(2));
}

TEST_F(RealWorldTest, AutoLabelWithColorMarkerMatchesTheTruth) {
  Build("  cam: {interface: camera, plugin: pattern_camera, params: {motion: random, background: plain, noise: 2}}\n"
        "  marker: {interface: estimator, plugin: color_marker}\n");
  const RecordOptions o = RecordCam(60, 5);
  const Dataset truth = Dataset::Load(o.out);
  DropLabels(o.out);
  const AutoLabelResult r = AutoLabel(o.out, Get<PositionEstimator>("marker"), "marker", LabelKind::kHand, 0.5, false);
  EXPECT_EQ(r.labelled + r.uncertain, 60u);
  EXPECT_GE(r.labelled, 57u);
  const Dataset labelled = Dataset::Load(o.out);
  int agree = 0;
  double worst = 0;
  for (const DatasetItem& a : labelled.items()) {
    EXPECT_EQ(a.source, "auto:marker");
    for (const DatasetItem& t : truth.items()) {
      if (t.file != a.file) continue;
      agree += a.cell == t.cell;
      worst = std::max(worst, std::hypot(a.point.u - t.point.u, a.point.v - t.point.v) * 5);
    }
  }
  EXPECT_LT(worst, 0.1);  // cells
  EXPECT_GE(agree, static_cast<int>(labelled.size()) - 2);

  // A person's label is never overwritten; an automatic one is with overwrite.
  std::string first;
  {
    LabelBook book(o.out);  // holds the folder's lock while it lives, as mimic label does
    first = book.dataset().frames()[0].file;
    book.Set(first, LabelKind::kHand, {0.9, 0.9}, "manual");
    book.Save();
  }
  const AutoLabelResult again = AutoLabel(o.out, Get<PositionEstimator>("marker"), "marker", LabelKind::kHand, 0.5, true);
  EXPECT_EQ(again.kept, 1u);
  EXPECT_EQ(LabelBook(o.out).Find(first, LabelKind::kHand)->source, "manual");
}

fs::path WriteEvents(const fs::path& dir, const std::string& text) {
  std::ofstream(dir / "events.txt") << text;
  return dir / "events.txt";
}

TEST_F(RealWorldTest, LabelSessionByScriptedClicksAndResume) {
  Build("  cam: {interface: camera, plugin: pattern_camera}\n");
  const RecordOptions o = RecordCam(6, 1);
  DropLabels(o.out);
  {
    LabelSession session(o.out, {});
    EXPECT_EQ(session.cursor(), 0u);
    ui::ScriptDisplay display(WriteEvents(dir_,
                                          "click 0.1 0.2      # frame 1, then on to frame 2\n"
                                          "key s              # frame 2: no hand in it\n"
                                          "key k\n"
                                          "click 0.9 0.8      # frame 3: the robot\n"
                                          "key p\n"
                                          "key k\n"
                                          "click 0.5 0.5      # frame 3: the hand\n"
                                          "key q\n"));
    session.Run(display);
    EXPECT_GT(display.shown(), 5u);
    EXPECT_GE(display.last_shown().cols, 480);  // enlarged for a person
  }
  const Dataset d = Dataset::Load(o.out);
  ASSERT_EQ(d.size(), 3u);
  const auto frames = d.frames();
  {
    LabelBook book(o.out);
    ASSERT_NE(book.Find(frames[0].file, LabelKind::kHand), nullptr);
    EXPECT_NEAR(book.Find(frames[0].file, LabelKind::kHand)->point.u, 0.1, 1e-6);
    EXPECT_EQ(book.Find(frames[0].file, LabelKind::kHand)->cell, CellOf(0.1, 0.2, 5));
    EXPECT_EQ(book.Find(frames[1].file, LabelKind::kHand), nullptr);
    ASSERT_NE(book.Find(frames[2].file, LabelKind::kRobot), nullptr);
    EXPECT_NEAR(book.Find(frames[2].file, LabelKind::kRobot)->point.v, 0.8, 1e-6);
    EXPECT_NEAR(book.Find(frames[2].file, LabelKind::kHand)->point.u, 0.5, 1e-6);
    EXPECT_EQ(book.Find(frames[2].file, LabelKind::kHand)->source, "manual");
  }

  // A second session resumes at frame 4, where the first stopped; x clears a label.
  {
    LabelSession again(o.out, {});
    EXPECT_EQ(again.cursor(), 3u);
    EXPECT_EQ(again.Skipped(LabelKind::kHand), 1u);
    ui::ScriptDisplay more(WriteEvents(dir_, "key p\nkey x\nkey n\nclick 0.3 0.3\nkey n\nkey n\n"));
    again.Run(more);  // the last 'n' steps past frame 6: the session ends
  }
  LabelBook after(o.out);
  EXPECT_EQ(after.Find(frames[2].file, LabelKind::kHand), nullptr);
  EXPECT_NE(after.Find(frames[2].file, LabelKind::kRobot), nullptr);
  EXPECT_NE(after.Find(frames[3].file, LabelKind::kHand), nullptr);
  EXPECT_EQ(after.size(), 3u);
}

TEST_F(RealWorldTest, ScriptErrorsNameTheLine) {
  EXPECT_THROW(ui::ScriptDisplay(WriteEvents(dir_, "click 0.5\n")), Error);
  try {
    ui::ScriptDisplay(WriteEvents(dir_, "key n\nwiggle 1 2\n"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("events.txt:2: unknown event 'wiggle'"));
  }
}

}  // namespace
}  // namespace mimic
