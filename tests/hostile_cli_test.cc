// Issue 20: the second round of bad inputs and faults, against the `mimic` executable as a hostile
// but ordinary user runs it. Each test failed before its fix.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "learn_pipeline.h"
#include "scratch_dir.h"
#include "shell.h"

namespace {

using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

using mimic::test::ReadText;
using mimic::test::Result;
using mimic::test::Shell;

// With a registry cache of the test's own, and a time limit (a hang fails instead of hanging).
Result Mimic(const std::string& args, const std::string& env = "") {
  return Shell("MIMIC_REGISTRY_CACHE=off " + env + " timeout -s KILL 120 " + MIMIC_EXE + " " + args + " 2>&1");
}

class Hostile : public mimic::test::ScratchDirTest {
 protected:
  Hostile() : ScratchDirTest("mimic_hostile_") {}
};

const char* kPreview =
    "components:\n"
    "  cam: {interface: camera, plugin: pattern_camera, params: {width: 32, height: 32}}\n"
    "  marker: {interface: estimator, plugin: color_marker}\n"
    "stages:\n"
    "  - stage: preview\n"
    "    params: {camera: cam, estimator: marker, frames: 5, save_frames: false}\n";

// --- crash -----------------------------------------------------------------------------------

TEST_F(Hostile, ATruncatedPluginIsListedAsBrokenNotASigbus) {
  const std::string good = ReadText(MIMIC_TEST_GOOD_PLUGIN);
  ASSERT_GT(good.size(), 20000u);
  fs::create_directories(d_ / "plugins");
  for (size_t n : {size_t(1000), size_t(10000), good.size() / 2, good.size() - 100}) {
    std::ofstream(d_ / "plugins" / ("cut_" + std::to_string(n) + ".so"), std::ios::binary) << good.substr(0, n);
  }
  const std::string path = "--plugin-path " + (d_ / "plugins").string();
  Result r = Mimic("plugins " + path);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("is truncated"));
  r = Mimic(path + " check " + Write("p.yaml", kPreview));
  EXPECT_EQ(r.status, 0) << r.output;
  r = Mimic(path + " run " + Write("p.yaml", kPreview) + " --runs " + (d_ / "runs").string());
  EXPECT_EQ(r.status, 0) << r.output;
}

// --- data lost or corrupted ------------------------------------------------------------------

// A reviewer's finds (session 15).
TEST_F(Hostile, ALogThatCannotBeWrittenEndsTheRunWithItsErrorNotAnAbort) {
  // A full disk under the run folder's log (a link to /dev/full: every write is ENOSPC). The log's
  // last flush, in a destructor, used to throw and abort (exit 134) with summary.json half done.
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "needs /dev/full";
  const fs::path pipeline = d_ / "p.yaml";
  std::ofstream(pipeline) << std::string(kPreview) +
                                 "  - stage: train_estimator\n"
                                 "    params: {estimator: marker, dataset: empty}\n";
  fs::create_directories(d_ / "empty");  // there (mimic check looks), but the stage cannot use it
  const fs::path run = d_ / "run";
  Result r = Mimic("-q run " + pipeline.string() + " --run-dir " + run.string());
  ASSERT_EQ(r.status, 1) << r.output;  // color_marker does not learn
  fs::remove(run / "log.txt");
  fs::create_symlink("/dev/full", run / "log.txt");
  r = Mimic("run --resume " + run.string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("does not learn"));
  EXPECT_THAT(r.output, HasSubstr("the run's log could not be written to the end"));
  EXPECT_THAT(ReadText(run / "summary.json"), HasSubstr("\"failed\""));
}

TEST_F(Hostile, AStageThatLooksThroughASceneSeesTheSameWorldWhateverRanBefore) {
  // collect resets the arm (its button jittered, its joints at random) as it goes; a preview of
  // the demo camera, which draws that arm's world, saw where collect left it. So a resumed run,
  // which skips a finished collect, drew another world than the run it resumes.
  const std::string components =
      "seed: 3\n"
      "components:\n"
      "  arm: {interface: robot, plugin: bullet_arm, params: {urdf: " MIMIC_SOURCE_DIR "/configs/urdf/mimic_arm.urdf, init_noise: 0.5, button_jitter: [0.04, 0.08]}}\n"
      "  camera: {interface: camera, plugin: sim_camera, params: {scene: arm, width: 48, height: 48}}\n"
      "  hands: {interface: camera, plugin: human_demo, params: {scene: arm, mode: random, width: 48, height: 48}}\n"
      "  demo: {interface: camera, plugin: human_demo, params: {scene: arm, mode: scripted, width: 48, height: 48}}\n"
      "stages:\n";
  const std::string view = "  - stage: preview\n    name: view\n    params: {camera: demo, frames: 3, save_frames: true}\n";
  std::ofstream(d_ / "after_collect.yaml")
      << components
      << "  - stage: collect\n    params: {robot: arm, robot_camera: camera, hand_camera: hands, robot_frames: 12, hand_frames: 12}\n"
      << view;
  std::ofstream(d_ / "alone.yaml") << components << view;
  Result r = Mimic("-q run " + (d_ / "after_collect.yaml").string() + " --run-dir " + (d_ / "a").string());
  ASSERT_EQ(r.status, 0) << r.output;
  r = Mimic("-q run " + (d_ / "alone.yaml").string() + " --run-dir " + (d_ / "b").string());
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* f : {"frame_0000.png", "frame_0002.png"}) {
    const std::string a = ReadText(d_ / "a" / "02_view" / "frames" / f), b = ReadText(d_ / "b" / "01_view" / "frames" / f);
    ASSERT_FALSE(a.empty());
    EXPECT_TRUE(a == b) << f << ": the preview after collect drew another world";
  }
}

TEST_F(Hostile, ARunFolderThatCannotBeMadeExitsTwo) {
  // Nothing ran: the command line's mistake (as root no folder is unwritable; below a file, none
  // can be made).
  const std::string pipeline = Write("p.yaml", kPreview);
  Result r = Mimic("run " + pipeline + " --run-dir /dev/null/run");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("/dev/null/run: cannot create the run folder"));
  std::ofstream(d_ / "a_file") << "x";
  r = Mimic("run " + pipeline + " --runs " + (d_ / "a_file" / "runs").string());
  EXPECT_EQ(r.status, 2) << r.output;
}

TEST_F(Hostile, WarningsNeverBreakTheJsonACommandPrints) {
  // The log goes to stderr: stdout is the JSON alone, whatever is warned.
  const Result r = Shell(std::string("MIMIC_REGISTRY_CACHE=off ") + MIMIC_EXE + " --plugin-path " +
                         (d_ / "nonexistent").string() + " plugins --json 2> " + (d_ / "err.txt").string());
  ASSERT_EQ(r.status, 0);
  EXPECT_NO_THROW((void)nlohmann::json::parse(r.output)) << r.output.substr(0, 300);
  EXPECT_THAT(ReadText(d_ / "err.txt"), HasSubstr("nonexistent: does not exist"));
}

TEST_F(Hostile, TwoRunsIntoOneRunDirAtOnceTheSecondIsRefused) {
  const std::string p = Write("long.yaml",
                              "components:\n  cam: {interface: camera, plugin: pattern_camera}\n"
                              "stages:\n  - stage: preview\n    params: {camera: cam, frames: 1000000, save_frames: false}\n");
  const fs::path run = d_ / "run";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::freopen("/dev/null", "w", stderr);
    ::freopen("/dev/null", "w", stdout);
    ::execl(MIMIC_EXE, MIMIC_EXE, "run", p.c_str(), "--run-dir", run.c_str(), nullptr);
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!fs::exists(run / "01_preview/estimates.csv") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const Result second = Mimic("run " + p + " --run-dir " + run.string());
  const Result resumed = Mimic("run --resume " + run.string());
  ::kill(pid, SIGINT);
  int raw = 0;
  ::waitpid(pid, &raw, 0);
  EXPECT_EQ(second.status, 2) << second.output;
  EXPECT_THAT(second.output, HasSubstr("another mimic run is writing into this folder"));
  EXPECT_EQ(resumed.status, 2) << resumed.output;
  EXPECT_THAT(resumed.output, HasSubstr("another mimic run is writing into this folder"));
  EXPECT_EQ(WEXITSTATUS(raw), 130);
}

TEST_F(Hostile, RunDirAtAnotherPipelinesFinishedRunIsRefused) {
  const fs::path run = d_ / "run";
  ASSERT_EQ(Mimic("run " + Write("a.yaml", kPreview) + " --run-dir " + run.string()).status, 0);
  const std::string before = ReadText(run / "summary.json"), pipeline = ReadText(run / "pipeline.yaml");
  const Result r = Mimic("run " + Write("b.yaml", std::string("name: other\n") + kPreview) + " --run-dir " + run.string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("holds the run of pipeline 'a' (ok) already"));
  EXPECT_THAT(r.output, HasSubstr("mimic run --resume " + run.string()));
  EXPECT_EQ(ReadText(run / "summary.json"), before);
  EXPECT_EQ(ReadText(run / "pipeline.yaml"), pipeline);
}

TEST_F(Hostile, ARecordStageWhoseVideoCannotBeWrittenFailsAndKeepsItsFrames) {
  if (Shell("command -v ffmpeg > /dev/null").status != 0) GTEST_SKIP() << "needs ffmpeg";
  const std::string p = Write("rec.yaml",
                              "components:\n  cam: {interface: camera, plugin: pattern_camera, params: {width: 32, height: 32}}\n"
                              "stages:\n  - stage: record\n    params: {camera: cam, frames: 12, video: /dev/full}\n");
  const Result r = Mimic("run " + p + " --run-dir " + (d_ / "run").string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("the video /dev/full could not be written"));
  const nlohmann::json s = nlohmann::json::parse(ReadText(d_ / "run/summary.json"));
  EXPECT_EQ(s["stages"][0]["status"], "failed");
  EXPECT_EQ(nlohmann::json::parse(ReadText(d_ / "run/01_record/recording/manifest.json"))["frames"], 12);
  const Result cli = Mimic("record " + p + " -o " + (d_ / "rec").string() + " --frames 5 --video /dev/full");
  EXPECT_EQ(cli.status, 1) << cli.output;
  EXPECT_THAT(cli.output, HasSubstr("the 5 frames are kept in"));
}

// --- hangs, runaway memory ---------------------------------------------------------------------

TEST_F(Hostile, DevicesFifosAndFoldersWhereAFileIsExpectedAreRefusedAtOnce) {
  Result r = Mimic("check /dev/zero");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("/dev/zero: error: cannot read the pipeline: is a character device, not a file"));
  ASSERT_EQ(::mkfifo((d_ / "fifo.yaml").c_str(), 0600), 0);
  r = Mimic("check " + (d_ / "fifo.yaml").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("is a FIFO (named pipe), not a file"));
  r = Mimic("check " + d_.string());
  EXPECT_THAT(r.output, HasSubstr("is a directory, not a file"));
  fs::create_symlink("/dev/urandom", d_ / "w.bin");
  for (const std::string& w : {std::string("/dev/zero"), (d_ / "w.bin").string(), (d_ / "fifo.yaml").string()}) {
    const std::string p = Write("cnn.yaml", "components:\n  cnn:\n    interface: estimator\n    plugin: imitation_cnn\n"
                                            "    params: {grid: 2, input: 16, channels: [4, 8, 8], hidden: 16, weights: " +
                                                w + "}\n  cam: {interface: camera, plugin: pattern_camera}\n"
                                                    "stages:\n  - stage: preview\n    params: {camera: cam, estimator: cnn}\n");
    r = Mimic("check --build " + p);
    EXPECT_EQ(r.status, 2) << w << r.output;
    EXPECT_THAT(r.output, HasSubstr("not a file")) << w;
  }
  // A registry cache that is a symlink to /dev/zero only costs speed.
  fs::create_symlink("/dev/zero", d_ / "cache.json");
  r = Shell("MIMIC_REGISTRY_CACHE=" + (d_ / "cache.json").string() + " timeout -s KILL 60 " + MIMIC_EXE + " plugins 2>&1");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("pattern_camera"));
}

TEST_F(Hostile, SigtermDuringStartUpEndsTheProcessAtOnce) {
  // A big pipeline keeps `check` busy parsing; SIGTERM must not wait for it.
  std::string big = "components:\n";
  for (int i = 0; i < 200000; ++i) big += "  c" + std::to_string(i) + ": {interface: camera, plugin: pattern_camera}\n";
  big += "stages:\n  - stage: preview\n    params: {camera: c0}\n";
  const std::string p = Write("big.yaml", big);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::freopen("/dev/null", "w", stderr);
    ::freopen("/dev/null", "w", stdout);
    ::execl(MIMIC_EXE, MIMIC_EXE, "check", p.c_str(), nullptr);
    ::_exit(127);
  }
  // Once the process catches SIGTERM (its handler is installed: /proc/PID/status SigCgt), or
  // after 10 s if it never does; then it is parsing for several seconds.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream status("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    bool caught = false;
    while (std::getline(status, line)) {
      if (line.rfind("SigCgt:", 0) == 0) caught = (std::stoull(line.substr(7), nullptr, 16) >> (SIGTERM - 1)) & 1;
    }
    if (caught) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const auto start = std::chrono::steady_clock::now();
  ::kill(pid, SIGTERM);
  int raw = 0;
  ::waitpid(pid, &raw, 0);
  ASSERT_TRUE(WIFEXITED(raw)) << "killed by signal " << WTERMSIG(raw);
  EXPECT_EQ(WEXITSTATUS(raw), 130);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 2.0);
}

TEST_F(Hostile, SigtermWhileAComponentIsStartingEndsTheRun) {
  const std::string p = Write("slow.yaml", "components:\n  cam: {interface: camera, plugin: slow_start_camera}\n"
                                           "stages:\n  - stage: preview\n    params: {camera: cam}\n");
  const fs::path run = d_ / "run";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::freopen("/dev/null", "w", stderr);
    ::freopen("/dev/null", "w", stdout);
    ::execl(MIMIC_EXE, MIMIC_EXE, "--plugin-path", MIMIC_TEST_GOOD_DIR, "run", p.c_str(), "--run-dir", run.c_str(),
            nullptr);
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!fs::exists(run / "summary.json") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto start = std::chrono::steady_clock::now();
  ::kill(pid, SIGTERM);
  int raw = 0;
  ::waitpid(pid, &raw, 0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(WIFEXITED(raw)) << "killed by signal " << WTERMSIG(raw);
  EXPECT_EQ(WEXITSTATUS(raw), 130);
  EXPECT_LT(seconds, 20.0);  // not the factory's 60 s
  EXPECT_EQ(nlohmann::json::parse(ReadText(run / "summary.json"))["status"], "stopped");
}

TEST_F(Hostile, FlatAliasExpansionIsBounded) {
  std::string yaml = "big: &b \"" + std::string(200000, 'x') + "\"\ncomponents:\n";
  yaml += "  cam: {interface: camera, plugin: pattern_camera, params: {motion: sweep}}\n";
  yaml += "stages:\n  - stage: preview\n    params: {camera: cam}\nmore: [";
  for (int i = 0; i < 1000; ++i) yaml += "*b, ";
  yaml += "*b]\n";
  const Result r = Mimic("check " + Write("laughs.yaml", yaml));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("expands (through its aliases) into more than"));
}

TEST_F(Hostile, NegativeAndOutOfRangeNumbersOnTheCommandLineExitTwo) {
  const std::string p = Write("p.yaml", kPreview);
  const std::string out = " -o " + (d_ / "rec").string();
  for (const std::string bad : {"--frames -5", "--seconds -1", "--seconds nan", "--every 0", "--every -3", "--grid 0",
                                 "--seed -1", "--seed 99999999999999999999999", "--seed 1.5"}) {
    const Result r = Mimic("record " + p + " --camera cam" + out + " " + bad);
    EXPECT_EQ(r.status, 2) << bad << ": " << r.output;
    EXPECT_FALSE(fs::exists(d_ / "rec/images/000000.png")) << bad;
  }
  for (const std::string seed : {"-1", "99999999999999999999999", "18446744073709551616", "+3", "0x10"}) {
    const Result r = Mimic("run " + p + " --seed " + seed + " --runs " + (d_ / "runs").string());
    EXPECT_EQ(r.status, 2) << seed << ": " << r.output;
    EXPECT_THAT(r.output, HasSubstr("must be an integer from 0 to 18446744073709551615")) << seed;
  }
  EXPECT_FALSE(fs::exists(d_ / "runs"));
  const Result max = Mimic("run " + p + " --seed 18446744073709551615 --run-dir " + (d_ / "max").string());
  EXPECT_EQ(max.status, 0) << max.output;
  EXPECT_EQ(nlohmann::json::parse(ReadText(d_ / "max/summary.json"))["seed"].get<uint64_t>(), 18446744073709551615ull);
}

// --- silently wrong ----------------------------------------------------------------------------

TEST_F(Hostile, DuplicateKeysAnywhereAreErrors) {
  Result r = Mimic("check " + Write("seed.yaml", std::string("seed: 1\nseed: 2\n") + kPreview));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("seed.yaml:2:1: error: key 'seed' is given twice in the same map (first at line 1)"));
  r = Mimic("check " + Write("nested.yaml",
                             "components:\n  cam:\n    interface: camera\n    plugin: pattern_camera\n    plugin: color_marker\n"
                             "stages:\n  - stage: preview\n    params: {camera: cam, frames: 3, frames: 4}\n"));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("nested.yaml:5:5: error: key 'plugin' is given twice"));
  EXPECT_THAT(r.output, HasSubstr("nested.yaml:8:38: error: key 'frames' is given twice"));
}

TEST_F(Hostile, ASecondYamlDocumentIsAnErrorNotDropped) {
  const int lines = int(std::count(kPreview, kPreview + std::strlen(kPreview), '\n'));
  Result r = Mimic("check " + Write("two.yaml", std::string(kPreview) + "---\nname: other\n"));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("two.yaml:" + std::to_string(lines + 2) + ":1: error: a second YAML document"));
  // Document markers around one document, and an empty one after it, are fine.
  r = Mimic("check " + Write("marked.yaml", "---\n" + std::string(kPreview) + "...\n"));
  EXPECT_EQ(r.status, 0) << r.output;
}

TEST_F(Hostile, ResumeWithSeedIsRefusedAndResumeKeepsTheRunsSeed) {
  const fs::path run = d_ / "run";
  const std::string p = Write("p.yaml", kPreview);
  ASSERT_EQ(Mimic("run " + p + " --seed 77 --run-dir " + run.string()).status, 0);
  Result r = Mimic("run --resume " + run.string() + " --seed 5");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--seed cannot change it"));
  r = Mimic("run --resume " + run.string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(nlohmann::json::parse(ReadText(run / "summary.json"))["seed"], 77);
}

TEST_F(Hostile, ResumingAChangedPipelineExitsTwo) {
  const fs::path run = d_ / "run";
  const std::string p = Write("p.yaml", kPreview);
  ASSERT_EQ(Mimic("run " + p + " --run-dir " + run.string()).status, 0);
  Write("p.yaml", std::string(kPreview) + "# edited\n");
  const Result r = Mimic("run " + p + " --resume " + run.string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("has changed since the run in"));
}

TEST_F(Hostile, NamesThatAreNotOneFolderAreRefusedAtCheck) {
  for (const std::string name : {"../../../../x", "/abs/path", "a/b/c", "..", "latest"}) {
    const Result r = Mimic("check " + Write("n.yaml", "name: " + name + "\n" + kPreview));
    EXPECT_EQ(r.status, 2) << name << r.output;
    EXPECT_THAT(r.output, HasSubstr("'name' names the run folder")) << name;
  }
  const Result r = Mimic("check " + Write("s.yaml", std::string(kPreview) + "    name: ../../stage_escape\n"));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("s.yaml:7:11: error: a stage's 'name' names its folder in the run folder"));
}

TEST_F(Hostile, RecordRefusesAFolderOfOtherFilesAndFramesOfAnotherSize) {
  fs::create_directories(d_ / "mine");
  std::ofstream(d_ / "mine/frames.csv") << "my own,data\n1,2\n";
  std::ofstream(d_ / "mine/notes.txt") << "keep me\n";
  const std::string p = Write("p.yaml", kPreview);
  Result r = Mimic("record " + p + " --camera cam -o " + (d_ / "mine").string() + " --frames 3");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("holds files that are not part of a mimic dataset (frames.csv, notes.txt)"));
  EXPECT_EQ(ReadText(d_ / "mine/frames.csv"), "my own,data\n1,2\n");
  ASSERT_EQ(Mimic("record " + p + " --camera cam -o " + (d_ / "ds").string() + " --frames 3").status, 0);
  const std::string p64 = Write("p64.yaml", "components:\n  cam: {interface: camera, plugin: pattern_camera, params: {width: 64, height: 48}}\n"
                                            "stages:\n  - stage: preview\n    params: {camera: cam}\n");
  r = Mimic("record " + p64 + " -o " + (d_ / "ds").string() + " --frames 3");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("holds frames of 32x32, not 64x48"));
  EXPECT_EQ(nlohmann::json::parse(ReadText(d_ / "ds/manifest.json"))["frames"], 3);
}

TEST_F(Hostile, ARegistryCacheEntryThatLiesDoesNotHideAPlugin) {
  const std::string cache = (d_ / "cache.json").string();
  const std::string env = "MIMIC_REGISTRY_CACHE=" + cache;
  const std::string path = std::string("--plugin-path ") + MIMIC_TEST_GOOD_DIR;
  const auto run = [&](const std::string& args) {
    return Shell(env + " timeout -s KILL 60 " + MIMIC_EXE + " " + args + " 2>&1");
  };
  ASSERT_EQ(run("plugins").status, 0);
  nlohmann::json j = nlohmann::json::parse(ReadText(cache));
  bool edited = false;
  for (auto& [key, entry] : j["libraries"].items()) {
    if (key.find("mimic_vision") != std::string::npos) {
      entry["components"] = nlohmann::json::array();  // right size and times, wrong contents
      edited = true;
    }
  }
  ASSERT_TRUE(edited);
  std::ofstream(cache) << j.dump();
  const Result r = run("check " + Write("p.yaml", kPreview));
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, Not(HasSubstr("unknown plugin 'color_marker'")));
}

TEST_F(Hostile, AMissingPluginPathWarns) {
  const Result r = Mimic("plugins --plugin-path /nonexistent/plugins");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.output, HasSubstr("--plugin-path /nonexistent/plugins: does not exist"));
}

// --- the third round: a hostile tester against the second round's fixes ------------------------

TEST_F(Hostile, ARegistryCacheThatIsNotMimicsOwnFileIsLeftAlone) {
  // A FIFO, a folder, a user's file, and (as root) a device node of the test's own: each stays
  // what it was, and the warning names it. Before, each was replaced by a JSON file (as root,
  // MIMIC_REGISTRY_CACHE=/dev/urandom replaced the system's /dev/urandom).
  const fs::path fifo = d_ / "fifo", folder = d_ / "folder", notes = d_ / "notes.txt", dev = d_ / "null";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  fs::create_directories(folder);
  std::ofstream(notes) << "my notes\n";
  const bool have_dev = ::geteuid() == 0 && ::mknod(dev.c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0;
  for (const fs::path& cache : {fifo, folder, notes, dev}) {
    if (cache == dev && !have_dev) continue;
    const Result r = Mimic("plugins", "MIMIC_REGISTRY_CACHE=" + cache.string());
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_THAT(r.output, HasSubstr("registry cache " + cache.string())) << r.output;
    EXPECT_THAT(r.output, HasSubstr("pattern_camera"));  // the plugins are listed all the same
  }
  struct stat st {};
  ASSERT_EQ(::stat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_TRUE(fs::is_directory(folder));
  EXPECT_EQ(ReadText(notes), "my notes\n");
  if (have_dev) {
    ASSERT_EQ(::stat(dev.c_str(), &st), 0);
    EXPECT_TRUE(S_ISCHR(st.st_mode));
  }
  // A symlink to mimic's own cache keeps the link; the file it names is the one written.
  fs::create_directories(d_ / "real");
  fs::create_symlink(d_ / "real/cache.json", d_ / "link.json");
  EXPECT_EQ(Mimic("plugins", "MIMIC_REGISTRY_CACHE=" + (d_ / "link.json").string()).status, 0);
  EXPECT_TRUE(fs::is_symlink(d_ / "link.json"));
  EXPECT_THAT(ReadText(d_ / "real/cache.json"), HasSubstr("\"libraries\""));
}

TEST_F(Hostile, ARunDirOrResumeFolderHoldingTheUsersFilesIsRefused) {
  const std::string p = Write("p.yaml", kPreview);
  fs::create_directories(d_ / "mine/01_preview");
  std::ofstream(d_ / "mine/notes.txt") << "mine\n";
  Result r = Mimic("run " + p + " --run-dir " + (d_ / "mine").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("holds 'notes.txt', which no mimic run wrote"));
  EXPECT_EQ(ReadText(d_ / "mine/notes.txt"), "mine\n");
  EXPECT_FALSE(fs::exists(d_ / "mine/pipeline.yaml"));
  // --resume on a folder that holds no run (a dataset, say) is refused the same way.
  std::ofstream(d_ / "mine/manifest.json") << "{}";
  r = Mimic("run " + p + " --resume " + (d_ / "mine").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--resume needs the folder of a run"));
  EXPECT_FALSE(fs::exists(d_ / "mine/summary.json"));
  // An empty folder is a new run's; a run's own folder resumes (files the user added stay).
  fs::create_directories(d_ / "empty");
  r = Mimic("run " + p + " --run-dir " + (d_ / "empty").string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::ofstream(d_ / "empty/my_note.txt") << "note\n";
  r = Mimic("run " + p + " --resume " + (d_ / "empty").string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(ReadText(d_ / "empty/my_note.txt"), "note\n");
}

TEST_F(Hostile, RunsLatestThatIsTheUsersFileIsLeftAlone) {
  const std::string p = Write("p.yaml", kPreview);
  fs::create_directories(d_ / "runs");
  std::ofstream(d_ / "runs/latest") << "mine\n";
  Result r = Mimic("run " + p + " --runs " + (d_ / "runs").string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("latest: not a link mimic made (a file): left alone"));
  EXPECT_EQ(ReadText(d_ / "runs/latest"), "mine\n");
  fs::remove(d_ / "runs/latest");
  r = Mimic("run " + p + " --runs " + (d_ / "runs").string());
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_TRUE(fs::is_symlink(d_ / "runs/latest"));
  EXPECT_TRUE(fs::exists(d_ / "runs/latest/summary.json"));
}

TEST_F(Hostile, MoreCommandLineMistakesExitTwoAndNameWhatIsWrong) {
  const std::string p = Write("p.yaml", kPreview);
  const std::string file = Write("notes.txt", "x\n");
  struct Case {
    std::string args, says;
  };
  const Case cases[] = {
      {"run " + p + " --runs " + file, "is not a folder; --runs names the folder"},
      {"run " + p + " --runs ''", "--runs is empty"},
      {"run " + p + " --live 0 --live-address 999.1.1.1", "'999.1.1.1' is not an IP address"},
      {"run " + p + " --seed ''", "must be an integer from 0 to 18446744073709551615, got ''"},
      {"export csv " + d_.string() + " -o " + (d_ / "x").string(), "unknown export format 'csv'"},
      {"-x plugins", "unknown option '-x' before the command"},
      {"record " + p + " -o " + (d_ / "rec").string() + " --frames abc", "'abc' is not an integer"},
      {"record " + p + " -o " + (d_ / "rec").string() + " --frames 99999999999999999999",
       "must be an integer from 0 to 1000000000000"},
      {"plugins --pipeline " + (d_ / "none.yaml").string(), "cannot read the pipeline: does not exist"},
  };
  for (const Case& c : cases) {
    const Result r = Mimic(c.args);
    EXPECT_EQ(r.status, 2) << c.args << ": " << r.output;
    EXPECT_THAT(r.output, HasSubstr(c.says)) << c.args;
  }
  EXPECT_FALSE(fs::exists(d_ / "rec"));
}

TEST_F(Hostile, APipelineThatIsNotUtf8OrHoldsANulIsRefusedAtCheck) {
  Result r = Mimic("check " + Write("a.yaml", std::string("name: pre\xff\xfeview\n") + kPreview));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("a.yaml:1:10: error: the byte 0xFF is not UTF-8 text"));
  r = Mimic("check " + Write("b.yaml", std::string(kPreview) + "# \xc3\x28\n"));  // a broken sequence
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("the byte 0xC3 is not UTF-8 text"));
  r = Mimic("check " + Write("c.yaml", std::string("name: \"a\0b\"\n", 12) + kPreview));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("c.yaml:1:9: error: a NUL byte (0x00)"));
  // UTF-8 with a byte-order mark and characters of every length is text.
  r = Mimic("check " + Write("d.yaml", "\xef\xbb\xbf# caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\xa4\x96\n" + std::string(kPreview)));
  EXPECT_EQ(r.status, 0) << r.output;
  // Deep block nesting says nothing of aliases (there are none).
  std::string deep = "x:\n";
  for (int i = 1; i < 80; ++i) deep += std::string(2 * i, ' ') + "k:\n";
  r = Mimic("check " + Write("deep.yaml", deep));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("levels deep; a pipeline needs only a few levels"));
  EXPECT_THAT(r.output, Not(HasSubstr("aliases")));
}

TEST_F(Hostile, AUrdfOrOnnxModelThatIsNoFileSaysWhatItIs) {
  ASSERT_EQ(::mkfifo((d_ / "fifo.urdf").c_str(), 0600), 0);
  fs::create_directories(d_ / "folder.onnx");
  const std::string yaml = Write("notes.urdf", "name: not a urdf\n");
  const auto pipeline = [&](const std::string& arm_urdf, const std::string& model) {
    return Write("p.yaml", "components:\n"
                           "  cam: {interface: camera, plugin: pattern_camera, params: {width: 32, height: 32}}\n"
                           "  arm: {interface: robot, plugin: bullet_arm, params: {urdf: " + arm_urdf + "}}\n"
                           "  est: {interface: estimator, plugin: onnx_estimator, params: {model: " + model + "}}\n"
                           "stages:\n"
                           "  - stage: preview\n"
                           "    params: {camera: cam, estimator: est, frames: 2, save_frames: false}\n");
  };
  const std::string good_urdf = std::string(MIMIC_SOURCE_DIR) + "/configs/urdf/mimic_arm.urdf";
  Result r = Mimic("check --build " + pipeline((d_ / "fifo.urdf").string(), (d_ / "folder.onnx").string()));
  EXPECT_NE(r.status, 0);
  EXPECT_THAT(r.output, HasSubstr("fifo.urdf: is a FIFO (named pipe), not a file")) << r.output;
  r = Mimic("check --build " + pipeline(yaml, (d_ / "folder.onnx").string()));
  EXPECT_THAT(r.output, HasSubstr("not a URDF: it has no <robot> element")) << r.output;
  r = Mimic("check --build " + pipeline(good_urdf, (d_ / "folder.onnx").string()));
  EXPECT_NE(r.status, 0);
  EXPECT_THAT(r.output, HasSubstr("folder.onnx is a directory, not a file")) << r.output;
}

TEST_F(Hostile, AResumeWhosePipelineCopyIsNoFileExitsTwo) {
  const std::string p = Write("p.yaml", kPreview);
  ASSERT_EQ(Mimic("run " + p + " --run-dir " + (d_ / "r").string()).status, 0);
  fs::remove(d_ / "r/pipeline.yaml");
  ASSERT_EQ(::mkfifo((d_ / "r/pipeline.yaml").c_str(), 0600), 0);
  const Result r = Mimic("run " + p + " --resume " + (d_ / "r").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("pipeline.yaml: is a FIFO (named pipe), not a file: resume compares it with"));
}

// A run of the small learning pipeline (collect, train_estimator, preview), then stage 2 marked
// as interrupted, as a Ctrl-C during training leaves it.
void InterruptTraining(const fs::path& run) {
  nlohmann::json s = nlohmann::json::parse(ReadText(run / "summary.json"));
  s["status"] = "stopped";
  s["stages"][1]["status"] = "stopped";
  s["stages"][2]["status"] = "pending";
  std::ofstream(run / "summary.json") << s.dump(2);
}

TEST_F(Hostile, ACopiedOrMovedRunFolderResumesWithItsOwnFiles) {
  const fs::path a = d_ / "a", b = d_ / "b";
  const std::string p = Write("learn.yaml", mimic::test::LearnPipeline(1, 60));
  ASSERT_EQ(Mimic("run " + p + " --run-dir " + a.string()).status, 0);
  const nlohmann::json s = nlohmann::json::parse(ReadText(a / "summary.json"));
  EXPECT_EQ(s["stages"][0]["artifacts"]["dataset"], "01_collect/dataset");  // relative to the run folder
  InterruptTraining(a);
  fs::copy(a, b, fs::copy_options::recursive);
  fs::remove_all(a);  // as if moved
  const Result r = Mimic("run --resume " + b.string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, Not(HasSubstr(a.string() + "/")));
}

TEST_F(Hostile, AnEditedProgressJsonIsRefused) {
  const fs::path run = d_ / "run";
  ASSERT_EQ(Mimic("run " + Write("learn.yaml", mimic::test::LearnPipeline(2, 60)) + " --run-dir " + run.string()).status, 0);
  InterruptTraining(run);
  const fs::path progress = run / "02_train_estimator/checkpoint/progress.json";
  nlohmann::json j = nlohmann::json::parse(ReadText(progress));
  j["epoch"] = 999;
  std::ofstream(progress) << j.dump();
  Result r = Mimic("run --resume " + run.string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(progress.string() + ": 'epoch' is 999, not from 1 to the stage's 2 epochs"));
  std::ofstream(progress) << "{\"epoch\": ";
  r = Mimic("run --resume " + run.string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(progress.string() + ": not a valid checkpoint record"));
}

// --- unclear messages ------------------------------------------------------------------------

TEST_F(Hostile, TabsAndDeepNestingAreNamed) {
  Result r = Mimic("check " + Write("tabs.yaml", "components:\n\tcam: {interface: camera, plugin: pattern_camera}\nstages: []\n"));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("tabs.yaml:2:1: error: a tab in the indentation"));
  r = Mimic("check " + Write("deep.yaml", "components: " + std::string(5000, '[') + std::string(5000, ']') + "\n"));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("nests more than 64 levels deep"));
}

TEST_F(Hostile, ACorruptWeightsLengthFieldSaysCorrupt) {
  const fs::path run = d_ / "run";
  ASSERT_EQ(Mimic("run " + Write("learn.yaml", mimic::test::LearnPipeline(1, 60)) + " --run-dir " + run.string()).status, 0);
  std::string w = ReadText(run / "02_train_estimator/weights.bin");
  w[12] = '\xbb';  // the kind's length field
  w[13] = '\xbb';
  std::ofstream(d_ / "bad.bin", std::ios::binary) << w;
  const Result r = Mimic("check --build " + Write("cnn.yaml", "components:\n  cnn:\n    interface: estimator\n    plugin: imitation_cnn\n"
                                                             "    params: {grid: 2, input: 16, channels: [4, 8, 8], hidden: 16, weights: bad.bin}\n"
                                                             "  cam: {interface: camera, plugin: pattern_camera}\n"
                                                             "stages:\n  - stage: preview\n    params: {camera: cam, estimator: cnn}\n"));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("corrupt or truncated weights file"));
}

TEST_F(Hostile, AMissingVideoFileSaysItDoesNotExist) {
  const Result r = Mimic("check --build " + Write("v.yaml", "components:\n  cam: {interface: camera, plugin: opencv_camera, params: {source: nothere.mp4}}\n"
                                                           "stages:\n  - stage: record\n    params: {camera: cam}\n"));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("nothere.mp4 does not exist"));
}

TEST_F(Hostile, ACnnAtTheSchemasMaximumSizesIsRefusedAtCheckForItsMemory) {
  const Result r = Mimic("check " + Write("max.yaml", "components:\n  cnn:\n    interface: estimator\n    plugin: imitation_cnn\n"
                                                     "    params: {input: 512, channels: [512, 512, 512], hidden: 4096}\n"
                                                     "  cam: {interface: camera, plugin: pattern_camera}\n"
                                                     "stages:\n  - stage: preview\n    params: {camera: cam, estimator: cnn}\n"));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("max.yaml:5:61: error: component 'cnn' (imitation_cnn): parameter 'hidden': a network of these sizes has"));
  EXPECT_THAT(r.output, HasSubstr("more than this machine's"));
}

TEST_F(Hostile, CommandLineErrorsExitTwoAndAnUnknownVerbIsNamed) {
  Result r = Mimic("frobnicate x.yaml");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("unknown command 'frobnicate'"));
  r = Mimic("chek x.yaml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("unknown command 'chek' (did you mean 'check'?)"));
  for (const std::string bad : {"", "run --no-such-option p.yaml", "check", "inspect", "label", "record p.yaml",
                                 "label d --kind foot", "label d --view-size 1"}) {
    r = Mimic(bad);
    EXPECT_EQ(r.status, 2) << "'" << bad << "': " << r.output;
  }
  EXPECT_EQ(Mimic("--help").status, 0);
  EXPECT_EQ(Mimic("--version").status, 0);
}

TEST_F(Hostile, LabelOnAFolderThatIsNotADatasetSaysSo) {
  fs::create_directories(d_ / "photos");
  Result r = Mimic("label " + (d_ / "photos").string() + " --events " + Write("e.txt", ""));
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("is not a mimic dataset: it has no manifest.json"));
  r = Mimic("label " + (d_ / "none").string() + " --events " + Write("e.txt", ""));
  EXPECT_THAT(r.output, HasSubstr("none: does not exist"));
}

}  // namespace
