// Issue 20, the data half: videos, resume records, dataset folders and exports that a hostile but
// ordinary user gets wrong, against the `mimic` executable. Each test failed before its fix.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "scratch_dir.h"
#include "shell.h"

namespace {

using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

using mimic::test::ReadText;
using mimic::test::Result;
using mimic::test::Shell;

const std::string kGood = std::string("--plugin-path ") + MIMIC_TEST_GOOD_DIR;

// A time limit (a hang fails instead of hanging); `prefix` runs first in the same shell (ulimit).
Result Mimic(const std::string& args, const std::string& prefix = "") {
  return Shell(prefix + "MIMIC_REGISTRY_CACHE=off timeout -s KILL 120 " + MIMIC_EXE + " " + args + " 2>&1");
}

size_t Lines(const fs::path& path) {
  const std::string text = ReadText(path);
  return size_t(std::count(text.begin(), text.end(), '\n'));
}

// A stage, since a pipeline needs one (record uses the camera only).
const char* kPreviewStage =
    "  marker: {interface: estimator, plugin: color_marker}\n"
    "stages:\n"
    "  - stage: preview\n"
    "    params: {camera: cam, estimator: marker, frames: 2, save_frames: false}\n";

// These tests limit the address space with ulimit -v, where a sanitizer runtime cannot start.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kUnderAddressSanitizer = true;
#else
constexpr bool kUnderAddressSanitizer = false;
#endif

class HostileData : public mimic::test::ScratchDirTest {
 protected:
  HostileData() : ScratchDirTest("mimic_hostile_data_") {}
  std::string Camera(int size = 64) {
    return Write("cam" + std::to_string(size) + ".yaml",
                 "components:\n  cam: {interface: camera, plugin: pattern_camera, params: {width: " + std::to_string(size) +
                     ", height: " + std::to_string(size) + "}}\n" + kPreviewStage);
  }
};

// --- A: a video that cannot be finished ------------------------------------------------------

// ffmpeg 5 exits 0 when it cannot write the MP4's trailer (its index: a full disk), leaving a file
// that does not play ("moov atom not found"). A file size limit (ulimit -f, with SIGXFSZ ignored
// so that writes past it fail with EFBIG, as on a full disk) needs no root and no mount: the
// frames' files stay below it, the video (written at the end, through a 32 KB buffer) does not.
TEST_F(HostileData, AVideoWhoseIndexCannotBeWrittenFailsTheRecordingAndKeepsItsFrames) {
  if (Shell("command -v ffmpeg > /dev/null").status != 0) GTEST_SKIP() << "needs ffmpeg";
  const std::string p = Camera(64);
  // Unlimited first: the video plays and holds every frame.
  Result r = Mimic("record " + p + " -o " + (d_ / "ok").string() + " --frames 200 --video " + (d_ / "ok.mp4").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const uintmax_t size = fs::file_size(d_ / "ok.mp4");
  ASSERT_LT(fs::file_size(d_ / "ok/frames.csv"), 10240u);
  // 10 KB: above every PNG of these frames (8 KB at most), below the video. ulimit -f counts
  // blocks of 512 bytes in dash, 1024 in bash: measured.
  ASSERT_EQ(Shell("trap '' XFSZ; ulimit -f 1; head -c 4096 /dev/zero > " + (d_ / "block").string() + " 2> /dev/null").status >= 0, true);
  const uintmax_t block = fs::file_size(d_ / "block");
  ASSERT_TRUE(block == 512 || block == 1024) << block;
  for (const auto& e : fs::directory_iterator(d_ / "ok/images")) ASSERT_LT(e.file_size(), 10240u);
  ASSERT_GT(size, 10240u);
  const std::string limit = "trap '' XFSZ; ulimit -f " + std::to_string(10240 / block) + "; ";
  const fs::path video = d_ / "v.mp4";
  r = Mimic("record " + p + " -o " + (d_ / "rec").string() + " --frames 200 --video " + video.string(), limit);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("record: the video " + video.string() + " could not be written"));
  EXPECT_THAT(r.output, HasSubstr("the 200 frames are kept in " + (d_ / "rec").string()));
  EXPECT_FALSE(fs::exists(video)) << "an MP4 without its index does not play: none is left";
  EXPECT_EQ(Lines(d_ / "rec/frames.csv"), 201u);
  // The same in a run's record stage: the stage fails, its frames stay.
  const std::string stage = Write("rec.yaml",
                                  "components:\n  cam: {interface: camera, plugin: pattern_camera, params: {width: 64, height: 64}}\n"
                                  "stages:\n  - stage: record\n    params: {camera: cam, frames: 200, video: " +
                                      (d_ / "stage.mp4").string() + "}\n");
  r = Mimic("run " + stage + " --run-dir " + (d_ / "run").string(), limit);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("could not be written"));
  const nlohmann::json s = nlohmann::json::parse(ReadText(d_ / "run/summary.json"));
  EXPECT_EQ(s["stages"][0]["status"], "failed");
  EXPECT_EQ(nlohmann::json::parse(ReadText(d_ / "run/01_record/recording/manifest.json"))["frames"], 200);
}

// --- B: train_policy's progress.json ---------------------------------------------------------

TEST_F(HostileData, AnEditedPolicyProgressJsonIsRefusedNamingTheFieldAndTheValue) {
  const std::string p = Write("policy.yaml", R"(name: policy_resume
seed: 5
components:
  cam: {interface: camera, plugin: test_camera, params: {frames: 100000000}}
  demo_cam: {interface: camera, plugin: test_camera, params: {frames: 10}}
  est: {interface: estimator, plugin: brightest_cell}
  robot: {interface: robot, plugin: test_robot}
  policy: {interface: policy, plugin: zero_policy}
  explorer: {interface: explorer, plugin: constant_explorer, params: {value: 0.1}}
  task: {interface: task, plugin: imitate}
stages:
  - stage: demonstrate
    params: {camera: demo_cam, estimator: est, save_frames: false}
  - stage: train_policy
    params: {task: task, robot: robot, camera: cam, estimator: est, policy: policy, explorer: explorer, episodes: 6,
             eval_every: 2, eval_episodes: 1, checkpoint_every: 2}
)");
  const fs::path run = d_ / "run";
  ASSERT_EQ(Mimic(kGood + " run " + p + " --run-dir " + run.string()).status, 0);
  const fs::path progress = run / "02_train_policy/policy/progress.json";
  const std::string good = ReadText(progress);
  const nlohmann::json original = nlohmann::json::parse(good);
  ASSERT_GE(original.value("best_episode", -1), 1) << good;
  const auto interrupt = [&] {
    nlohmann::json s = nlohmann::json::parse(ReadText(run / "summary.json"));
    s["status"] = "stopped";
    s["stages"][1]["status"] = "stopped";
    std::ofstream(run / "summary.json") << s.dump(2);
  };
  const auto resume_with = [&](const std::string& field, const nlohmann::json& value) {
    nlohmann::json j = original;
    j[field] = value;
    std::ofstream(progress) << j.dump(2);
    interrupt();
    return Mimic(kGood + " run --resume " + run.string());
  };
  const std::string file = progress.string() + ": ";
  Result r = resume_with("episode", 999);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(file + "'episode' is 999, not from 1 to the stage's 6 episodes"));
  EXPECT_THAT(r.output, HasSubstr("delete the stage's policy/ folder to train this stage from the start"));
  r = resume_with("episode", -1);
  EXPECT_THAT(r.output, HasSubstr(file + "'episode' is -1, not from 1 to the stage's 6 episodes"));
  r = resume_with("total_steps", 5);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(file + "'total_steps' is 5, but "));
  EXPECT_THAT(r.output, HasSubstr("metrics.csv says episode 6 ended at step"));
  r = resume_with("best_success", 7);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(file + "'best_success' is 7, not a success rate from 0 to 1"));
  r = resume_with("best_return", "abc");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(file + "'best_return' is \"abc\", not a number"));
  r = resume_with("best_episode", 99);
  EXPECT_THAT(r.output, HasSubstr(file + "'best_episode' is 99, not -1 (no evaluation yet) or from 1 to 'episode' (6)"));
  // The best so far judged by another criterion than the stage's (keep_best_by: return).
  ASSERT_EQ(original.value("keep_best_by", ""), "return") << good;
  r = resume_with("keep_best_by", "success_then_return");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(file + "'keep_best_by' is \"success_then_return\", but the stage's keep_best_by is "
                                         "\"return\": the best evaluation so far was judged by the checkpoint's; resume "
                                         "with keep_best_by: success_then_return"));
  r = resume_with("keep_best_by", 7);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(file + "'keep_best_by' is 7, not \"return\" or \"success_then_return\""));
  std::ofstream(progress) << "[1, 2]";
  interrupt();
  r = Mimic(kGood + " run --resume " + run.string());
  EXPECT_THAT(r.output, HasSubstr(file + "it is array, not a JSON object"));
  // The record as it was resumes.
  std::ofstream(progress) << good;
  interrupt();
  r = Mimic(kGood + " run --resume " + run.string());
  EXPECT_EQ(r.status, 0) << r.output;
}

// --- C: recording into folders that are not plain datasets -----------------------------------

TEST_F(HostileData, RecordingIntoAFolderWhoseImagesAreTheUsersIsRefusedAndLeavesNothing) {
  const std::string p = Camera(32);
  const fs::path dir = d_ / "mine";
  fs::create_directories(dir / "images");
  std::ofstream(dir / "images/notes.md") << "# my notes\n";
  std::ofstream(dir / "images/README.md") << "mine\n";
  Result r = Mimic("record " + p + " -o " + dir.string() + " --frames 3");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr((dir / "images").string() + ": holds files that the dataset does not list (README.md, notes.md)"));
  std::vector<std::string> left;
  for (const auto& e : fs::recursive_directory_iterator(dir)) left.push_back(fs::relative(e.path(), dir).string());
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{"images", "images/README.md", "images/notes.md"}));
  // A picture of the user's own, named as mimic would name it.
  fs::remove_all(dir);
  fs::create_directories(dir / "images");
  ASSERT_EQ(Mimic("record " + Camera(100) + " -o " + (d_ / "other").string() + " --frames 1").status, 0);
  fs::copy_file(d_ / "other/images/000000.png", dir / "images/000000.png");
  r = Mimic("record " + p + " -o " + dir.string() + " --frames 3");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("holds files that the dataset does not list (000000.png)"));
  EXPECT_FALSE(fs::exists(dir / "labels.csv"));
  EXPECT_FALSE(fs::exists(dir / "manifest.json"));
  // A dataset of mimic's own with an image written just before a crash (not yet listed) is
  // continued: that is not the user's.
  ASSERT_EQ(Mimic("record " + p + " -o " + (d_ / "ds").string() + " --frames 2").status, 0);
  fs::copy_file(d_ / "ds/images/000001.png", d_ / "ds/images/000002.png");
  r = Mimic("record " + p + " -o " + (d_ / "ds").string() + " --frames 2");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(d_ / "ds/images/000004.png"));
}

TEST_F(HostileData, AFolderWithAnotherManifestIsRefusedWithNothingLeftBehind) {
  const fs::path dir = d_ / "theirs";
  fs::create_directories(dir);
  std::ofstream(dir / "manifest.json") << R"({"format": "coco", "images": 3})";
  const Result r = Mimic("record " + Camera(32) + " -o " + dir.string() + " --frames 3");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("manifest.json: field 'format' must be \"mimic-dataset\""));
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"manifest.json"});
  // A new folder refused (another size's dataset elsewhere) is not left either.
  EXPECT_EQ(Mimic("record " + Camera(32) + " -o " + (dir / "manifest.json/x").string() + " --frames 1").status, 1);
  EXPECT_EQ(ReadText(dir / "manifest.json"), R"({"format": "coco", "images": 3})");
}

TEST_F(HostileData, TwoRecordingsIntoOneFolderAtOnceTheSecondIsRefused) {
  const std::string p = Camera(32);
  const fs::path dir = d_ / "cc";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::freopen("/dev/null", "w", stderr);
    ::freopen("/dev/null", "w", stdout);
    ::execl(MIMIC_EXE, MIMIC_EXE, "record", p.c_str(), "-o", dir.c_str(), "--frames", "1000000", nullptr);
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (Lines(dir / "frames.csv") < 3 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const Result second = Mimic("record " + p + " -o " + dir.string() + " --frames 50");
  ::kill(pid, SIGINT);
  int raw = 0;
  ::waitpid(pid, &raw, 0);
  EXPECT_EQ(second.status, 1) << second.output;
  EXPECT_THAT(second.output, HasSubstr(dir.string() + ": another mimic is writing into this dataset right now"));
  EXPECT_TRUE(WIFEXITED(raw)) << raw;
  // One writer's rows only: as many as there are images, and the dataset loads.
  size_t images = 0;
  for (const auto& e : fs::directory_iterator(dir / "images")) images += e.path().extension() == ".png";
  EXPECT_EQ(Lines(dir / "frames.csv"), images + 1);
  const Result after = Mimic("record " + p + " -o " + dir.string() + " --frames 2");
  EXPECT_EQ(after.status, 0) << after.output;
  EXPECT_EQ(Lines(dir / "frames.csv"), images + 3);
}

// --- D: exporting again over the user's own files --------------------------------------------

TEST_F(HostileData, ExportingAgainKeepsTheUsersFilesAndAnotherFolderIsRefused) {
  const fs::path rec = d_ / "rec", out = d_ / "out";
  ASSERT_EQ(Mimic("record " + Camera(32) + " -o " + rec.string() + " --frames 6").status, 0);
  Result r = Mimic("export lerobot " + rec.string() + " -o " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_TRUE(fs::exists(out / "meta/info.json"));
  std::ofstream(out / "mynotes.txt") << "keep me\n";
  fs::create_directories(out / "meta/mine");
  std::ofstream(out / "meta/mine/plot.py") << "print(1)\n";
  r = Mimic("export lerobot " + rec.string() + " -o " + out.string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(ReadText(out / "mynotes.txt"), "keep me\n");
  EXPECT_EQ(ReadText(out / "meta/mine/plot.py"), "print(1)\n");
  EXPECT_TRUE(fs::exists(out / "meta/info.json"));
  EXPECT_TRUE(fs::exists(out / "data/chunk-000/file-000.parquet"));
  // A folder of other files (a LeRobot dataset of someone else's included) is left alone.
  const fs::path other = d_ / "other";
  fs::create_directories(other / "meta");
  std::ofstream(other / "meta/info.json") << "{}";
  std::ofstream(other / "notes.txt") << "mine\n";
  r = Mimic("export lerobot " + rec.string() + " -o " + other.string());
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr(other.string() + ": holds files and is not an export of mimic (it has no meta/mimic_export.json)"));
  EXPECT_EQ(ReadText(other / "notes.txt"), "mine\n");
  EXPECT_EQ(ReadText(other / "meta/info.json"), "{}");
}

// --- F: a network whose training cannot fit --------------------------------------------------

const char* kHugeCnn =
    "components:\n"
    "  cam: {interface: camera, plugin: pattern_camera, params: {width: 32, height: 32}}\n"
    "  cnn:\n"
    "    interface: estimator\n"
    "    plugin: imitation_cnn\n"
    "    params: {grid: 2, input: 512, channels: [512, 512, 512], kernels: [11, 11, 11], hidden: 1}\n"
    "stages:\n"
    "  - stage: collect\n"
    "    params: {hand_camera: cam, robot_frames: 0, hand_frames: 40, grid: 2}\n"
    "  - stage: train_estimator\n"
    "    params: {estimator: cnn, epochs: 1}\n";

// Under a 4 GiB address-space limit (nothing huge is allocated: the check refuses first).
TEST_F(HostileData, ACnnWhoseTrainingCannotFitIsRefusedByCheckNamingTheGiB) {
  if (kUnderAddressSanitizer) GTEST_SKIP() << "AddressSanitizer reserves terabytes of shadow memory: it cannot start under ulimit -v";
  const Result r = Mimic("check " + Write("huge.yaml", kHugeCnn), "ulimit -v 4194304; ");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("a network of these sizes has"));
  EXPECT_THAT(r.output, HasSubstr("its training (for these 'input', 'channels', 'kernels' and 'hidden') needs about"));
  EXPECT_THAT(r.output, HasSubstr("GiB for a batch of 1 frame"));
  EXPECT_THAT(r.output, HasSubstr("more than the 4.0 GiB this process may use (ulimit -v)"));
}

// A network that fits one frame at a time but not train_estimator's batch of 64: refused by name
// before the first batch allocates (under a 3 GiB limit).
TEST_F(HostileData, ABatchThatCannotFitIsRefusedBeforeItIsAllocated) {
  if (kUnderAddressSanitizer) GTEST_SKIP() << "AddressSanitizer reserves terabytes of shadow memory: it cannot start under ulimit -v";
  const std::string p = Write("big.yaml",
                              "components:\n"
                              "  cam: {interface: camera, plugin: pattern_camera, params: {width: 32, height: 32}}\n"
                              "  cnn:\n"
                              "    interface: estimator\n"
                              "    plugin: imitation_cnn\n"
                              "    params: {grid: 2, input: 256, channels: [64, 64, 64], kernels: [3, 3, 3], hidden: 8}\n"
                              "stages:\n"
                              "  - stage: collect\n"
                              "    params: {hand_camera: cam, robot_frames: 0, hand_frames: 80, grid: 2}\n"
                              "  - stage: train_estimator\n"
                              "    params: {estimator: cnn, epochs: 1, batch: 64}\n");
  const Result r = Mimic("run " + p + " --run-dir " + (d_ / "run").string(), "ulimit -v 3145728; ");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("GiB for a batch of"));
  EXPECT_THAT(r.output, HasSubstr("make train_estimator's 'batch' or the network smaller"));
}

// Whatever still runs out of memory says so, not a bare "std::bad_alloc".
TEST_F(HostileData, AStageThatRunsOutOfMemorySaysSo) {
  const std::string p = Write("oom.yaml",
                              "components:\n"
                              "  inner: {interface: camera, plugin: test_camera}\n"
                              "  cam: {interface: camera, plugin: glitch_camera, params: {camera: inner, fault: bad_alloc, after: 2}}\n"
                              "  est: {interface: estimator, plugin: brightest_cell}\n"
                              "stages:\n"
                              "  - stage: preview\n"
                              "    params: {camera: cam, estimator: est, frames: 10, save_frames: false}\n");
  const Result r = Mimic(kGood + " run " + p + " --run-dir " + (d_ / "run").string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("stage 'preview' (preview): ran out of memory (an allocation failed; this machine has"));
  EXPECT_THAT(r.output, HasSubstr("mimic run --resume " + (d_ / "run").string()));
}

// --- G: the pipeline's seed as --seed takes it -----------------------------------------------

TEST_F(HostileData, TheSeedIsReadAsTheCommandLineReadsIt) {
  const std::string rest = std::string("components:\n  cam: {interface: camera, plugin: pattern_camera}\n") + kPreviewStage;
  Result r = Mimic("check " + Write("big.yaml", "seed: 99999999999999999999\n" + rest));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("'seed' is 99999999999999999999, more than the largest seed, 18446744073709551615"));
  r = Mimic("check " + Write("hex.yaml", "seed: 0x10\n" + rest));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("'seed' must be an integer from 0 to 18446744073709551615 written in decimal digits, got '0x10'"));
  r = Mimic("check " + Write("neg.yaml", "seed: -5\n" + rest));
  EXPECT_EQ(r.status, 2) << r.output;
  r = Mimic("check " + Write("max.yaml", "seed: 18446744073709551615\n" + rest));
  EXPECT_EQ(r.status, 0) << r.output;
}

}  // namespace
