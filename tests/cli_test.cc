// The `mimic` executable as users run it: exit statuses, messages, the run folder, Ctrl-C.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <random>
#include <sstream>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "learn_pipeline.h"
#include "shell.h"

namespace {

using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

using mimic::test::Result;
using mimic::test::Shell;

Result Mimic(const std::string& args) { return Shell(std::string(MIMIC_EXE) + " " + args + " 2>&1"); }

const std::string kGood = std::string("--plugin-path ") + MIMIC_TEST_GOOD_DIR;
const std::string kBroken = std::string("--plugin-path ") + MIMIC_TEST_BROKEN_DIR;

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("mimic_cli_" + name + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(Cli, HelpOnEveryVerb) {
  for (const char* verb : {"run", "check", "plugins", "inspect"}) {
    const Result r = Mimic(std::string(verb) + " --help");
    EXPECT_EQ(r.status, 0) << verb;
    EXPECT_THAT(r.output, HasSubstr("Usage")) << verb;
  }
}

TEST(Cli, PluginsListsBuiltInsWithNoVariableSet) {
  const Result r = Mimic("plugins");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.output, HasSubstr("(built-in)"));
  EXPECT_THAT(r.output, HasSubstr("pattern_camera"));
  EXPECT_THAT(r.output, HasSubstr("color_marker"));
}

TEST(Cli, PluginsListsBrokenLibrariesWithReasonsAndDoesNotCrash) {
  const Result r = Mimic("plugins " + kBroken + " " + kGood);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("mimic_test_good 1.2.3"));
  EXPECT_THAT(r.output, HasSubstr("not loaded: "));
  EXPECT_THAT(r.output, HasSubstr("ABI 0"));
  EXPECT_THAT(r.output, HasSubstr("undefined symbol"));
  EXPECT_THAT(r.output, HasSubstr("not an ELF"));
  // --plugin-path comes first in the search order.
  EXPECT_LT(r.output.find(MIMIC_TEST_BROKEN_DIR), r.output.find("(built-in)"));
}

TEST(Cli, PluginsJsonParses) {
  const Result r = Mimic("plugins --json " + kGood);
  ASSERT_EQ(r.status, 0);
  const auto j = nlohmann::json::parse(r.output);
  bool found = false;
  for (const auto& p : j["plugins"]) found |= p["name"] == "mimic_test_good";
  EXPECT_TRUE(found);
}

TEST(Cli, MimicPluginPathIsSearched) {
  const Result r = Shell(std::string("MIMIC_PLUGIN_PATH=") + MIMIC_TEST_GOOD_DIR + " " +
                         MIMIC_EXE + " plugins 2>&1");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.output, HasSubstr("(MIMIC_PLUGIN_PATH)"));
  EXPECT_THAT(r.output, HasSubstr("test_camera"));
}

TEST(Cli, InspectShowsTheWholeSchema) {
  const Result r = Mimic("inspect pattern_camera");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.output, HasSubstr("pattern_camera  (camera)"));
  EXPECT_THAT(r.output, HasSubstr("motion"));
  EXPECT_THAT(r.output, HasSubstr("one of sweep, circle, random"));
  EXPECT_THAT(r.output, HasSubstr("unit px"));
  EXPECT_THAT(r.output, HasSubstr("range [8, 4096]"));
  const Result stage = Mimic("inspect preview");
  EXPECT_EQ(stage.status, 0);
  EXPECT_THAT(stage.output, HasSubstr("component(camera)"));
  EXPECT_THAT(stage.output, HasSubstr("required"));
}

TEST(Cli, InspectJson) {
  const Result r = Mimic("inspect color_marker --json");
  ASSERT_EQ(r.status, 0);
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["interface"], "estimator");
  EXPECT_GE(j["params"].size(), 5u);
}

TEST(Cli, InspectUnknownSuggests) {
  const Result r = Mimic("inspect color_markr");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("did you mean 'color_marker'?"));
}

TEST(Cli, EveryShippedConfigValidates) {
  std::string files;
  int n = 0;
  for (const auto& e : fs::directory_iterator(std::string(MIMIC_SOURCE_DIR) + "/configs")) {
    if (e.path().extension() == ".yaml") files += " " + e.path().string(), ++n;
  }
  const Result r = Mimic("check" + files);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_GE(n, 8);
  size_t oks = 0;
  for (size_t at = 0; (at = r.output.find(": ok (", at)) != std::string::npos; ++at) ++oks;
  EXPECT_EQ(oks, static_cast<size_t>(n)) << r.output;
}

TEST(Cli, CheckShippedConfigs) {
  const Result r = Mimic(std::string("check ") + MIMIC_SOURCE_DIR + "/configs/preview.yaml --build");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("ok (2 components, 1 stages, built)"));
}

TEST(Cli, CheckReportsEveryErrorWithPositionsAndFails) {
  const fs::path d = TempDir("check");
  std::ofstream(d / "bad.yaml") << "components:\n"
                                   "  cam:\n"
                                   "    interface: camera\n"
                                   "    plugin: pattern_camra\n"
                                   "  est:\n"
                                   "    interface: estimator\n"
                                   "    plugin: color_marker\n"
                                   "    params: {grid: 0, hue: 3}\n"
                                   "stages:\n"
                                   "  - stage: preview\n"
                                   "    params: {camera: cam, estimator: ets}\n";
  const Result r = Mimic("check " + (d / "bad.yaml").string());
  EXPECT_EQ(r.status, 2);
  const std::string f = (d / "bad.yaml").string();
  EXPECT_THAT(r.output, HasSubstr(f + ":4:13: error: component 'cam': unknown plugin 'pattern_camra' "
                                      "(did you mean 'pattern_camera'?)"));
  EXPECT_THAT(r.output, HasSubstr(f + ":8:20: error: component 'est': parameter 'grid'"));
  EXPECT_THAT(r.output, HasSubstr(f + ":8:23: error: component 'est': unknown parameter 'hue'"));
  EXPECT_THAT(r.output, HasSubstr(f + ":11:38: error: stage 'preview': parameter 'estimator' names "
                                      "component 'ets'"));
  EXPECT_THAT(r.output, HasSubstr("4 errors"));
  fs::remove_all(d);
}

TEST(Cli, CheckOfAMissingFile) {
  const Result r = Mimic("check /nonexistent/p.yaml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.output, HasSubstr("/nonexistent/p.yaml: error: cannot read the pipeline: does not exist"));
}

TEST(Cli, RunWritesARunFolderAndEndsWithTheReportPath) {
  const fs::path d = TempDir("run");
  const Result r = Mimic(std::string("run ") + MIMIC_SOURCE_DIR + "/configs/preview.yaml --runs " +
                         d.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("report: " + d.string()));
  ASSERT_TRUE(fs::exists(d / "latest/summary.json"));
  std::ifstream in(d / "latest/summary.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_GE(j["stages"][0]["metrics"]["cell_accuracy"].get<double>(), 0.95);
  fs::remove_all(d);
}

// Starts `mimic ARGS...` (its output, both streams, into `log`), waits until `ready()` (at most
// `limit`), sends SIGINT and waits for it to end. Returns its exit status, or -1 if a signal
// killed it; `was_ready` says whether ready() came true before the limit.
int RunThenInterrupt(const std::vector<std::string>& args, const std::function<bool()>& ready, std::chrono::seconds limit,
                     bool* was_ready = nullptr, const fs::path& log = "/dev/null") {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::freopen(log.c_str(), "w", stderr);
    ::dup2(2, 1);  // one file, one offset: the progress lines and the log together
    std::vector<char*> argv{const_cast<char*>(MIMIC_EXE)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(MIMIC_EXE, argv.data());
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + limit;
  bool ok = false;
  while (!(ok = ready()) && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (was_ready != nullptr) *was_ready = ok;
  ::kill(pid, SIGINT);
  int raw = 0;
  ::waitpid(pid, &raw, 0);
  return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
}

TEST(Cli, CtrlCStopsCleanlyAndKeepsTheRunFolder) {
  const fs::path d = TempDir("sigint");
  std::ofstream(d / "long.yaml") << "components:\n"
                                    "  cam: {interface: camera, plugin: pattern_camera}\n"
                                    "stages:\n"
                                    "  - stage: preview\n"
                                    "    params: {camera: cam, frames: 1000000, save_frames: false}\n";
  // Once the stage runs (and a little more), interrupt.
  std::optional<std::chrono::steady_clock::time_point> seen;
  const auto started = [&] {
    if (!fs::exists(d / "runs/01_preview/estimates.csv")) return false;
    if (!seen) seen = std::chrono::steady_clock::now();
    return std::chrono::steady_clock::now() - *seen > std::chrono::milliseconds(200);
  };
  EXPECT_EQ(RunThenInterrupt({"run", (d / "long.yaml").string(), "--run-dir", (d / "runs").string()}, started,
                             std::chrono::seconds(30)),
            130);
  std::ifstream in(d / "runs/summary.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["status"], "stopped");
  EXPECT_EQ(j["stages"][0]["status"], "stopped");
  EXPECT_GT(j["stages"][0]["metrics"]["frames"].get<double>(), 0.0);
  fs::remove_all(d);
}

// Ctrl-C while DDPG updates: most of an update is oneDNN's AVX-512 sgemm, whose kernel points
// rsp into the heap while it runs (uxlfoundation/oneDNN#4845, in Debian 12's oneDNN 2.6). A
// signal delivered to a thread inside it wrote its frame there, and the run aborted on a
// corrupted heap instead of stopping: 4 of 8 such interrupts here before the fix. The host takes
// SIGINT and SIGTERM in a thread of their own, blocked in every other (core/cli/main.cc): each
// interrupt, at a different moment of the updates, stops the run cleanly.
TEST(Cli, CtrlCDuringDdpgUpdatesStopsCleanlyEveryTime) {
  const fs::path d = TempDir("sigint_ddpg");
  std::ofstream(d / "p.yaml") << R"(name: sig
seed: 1
components:
  pendulum: {interface: robot, plugin: pendulum}
  swing_up: {interface: task, plugin: swing_up}
  ddpg: {interface: policy, plugin: ddpg, params: {actor_hidden: [256, 256], critic_hidden: [256, 256], batch: 256, warmup: 200}}
  noise: {interface: explorer, plugin: gaussian}
stages:
  - stage: train_policy
    params: {task: swing_up, robot: pendulum, policy: ddpg, explorer: noise, episodes: 1000, eval_every: 0}
)";
  for (int attempt = 0; attempt < 8; ++attempt) {
    const fs::path run = d / ("run" + std::to_string(attempt));
    const fs::path csv = run / "01_train_policy" / "metrics.csv";
    std::optional<std::chrono::steady_clock::time_point> seen;
    const auto updating = [&] {  // a row written: past the warm-up, the updates run; then a while
      std::ifstream in(csv);
      const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (std::count(text.begin(), text.end(), '\n') < 2) return false;
      if (!seen) seen = std::chrono::steady_clock::now();
      return std::chrono::steady_clock::now() - *seen > std::chrono::milliseconds(37 * attempt);
    };
    bool was_ready = false;
    const int status = RunThenInterrupt({"run", (d / "p.yaml").string(), "--run-dir", run.string()}, updating,
                                        std::chrono::seconds(60), &was_ready, d / "log.txt");
    ASSERT_TRUE(was_ready) << ReadText(d / "log.txt");
    ASSERT_EQ(status, 130) << "interrupt " << attempt + 1 << ": " << ReadText(d / "log.txt");
    EXPECT_EQ(nlohmann::json::parse(ReadText(run / "summary.json")).at("status"), "stopped");
  }
  fs::remove_all(d);
}

// Ctrl-C while train_estimator trains a CNN whose weights are larger than the 1 MB from which a
// read gives way to a stop request (the imitation CNN at its default 64x64: 8.5 MB): the stage
// stops, it does not fail, and nothing it cannot finish is attempted (before, its final
// evaluation read weights.bin, the read ended "stopped on request" and the stage said "failed").
TEST(Cli, CtrlCWhileALargeCnnTrainsStopsTheStageAndDoesNotFailIt) {
  const fs::path d = TempDir("sigint_cnn");
  std::ofstream(d / "cnn.yaml") << "seed: 3\n"
                                   "components:\n"
                                   "  cam: {interface: camera, plugin: pattern_camera, params: {width: 64, height: 64, motion: random}}\n"
                                   "  cnn: {interface: estimator, plugin: imitation_cnn, params: {grid: 5, threads: 1}}\n"
                                   "stages:\n"
                                   "  - stage: collect\n"
                                   "    params: {hand_camera: cam, robot_frames: 0, hand_frames: 200, grid: 5}\n"
                                   "  - stage: train_estimator\n"
                                   "    params: {estimator: cnn, epochs: 1000, patience: 1000, onnx: false}\n";
  const fs::path run = d / "run";
  // Once an epoch has written its best weights (8.5 MB), interrupt.
  const fs::path weights = run / "02_train_estimator/weights.bin";
  bool trained = false;
  EXPECT_EQ(RunThenInterrupt({"run", (d / "cnn.yaml").string(), "--run-dir", run.string()},
                             [&] { return fs::exists(weights) && fs::file_size(weights) > (1u << 20); },
                             std::chrono::seconds(120), &trained, d / "out.txt"),
            130);
  ASSERT_TRUE(trained) << "no epoch finished in 120 s";
  std::ifstream in(run / "summary.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["status"], "stopped");
  EXPECT_EQ(j["stages"][1]["status"], "stopped");
  std::ifstream log(d / "out.txt");
  const std::string out((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_THAT(out, Not(HasSubstr("reading stopped on request"))) << out;
  EXPECT_TRUE(fs::exists(run / "02_train_estimator/checkpoint/checkpoint.bin"));
  fs::remove_all(d);
}

const char* kRecordPipeline =
    "components:\n"
    "  cam: {interface: camera, plugin: pattern_camera, params: {motion: random, background: plain}}\n"
    "  other: {interface: camera, plugin: pattern_camera}\n"
    "  marker: {interface: estimator, plugin: color_marker}\n"
    "stages:\n"
    "  - stage: preview\n"
    "    params: {camera: cam}\n";

int CountLines(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) ++n;
  return n;
}

TEST(Cli, RecordThenLabelAutomaticallyAndByScript) {
  const fs::path d = TempDir("record_label");
  std::ofstream(d / "p.yaml") << kRecordPipeline;
  const std::string p = (d / "p.yaml").string(), rec = (d / "rec").string();
  Result r = Mimic("record " + p + " -o " + rec + " --frames 20");
  EXPECT_EQ(r.status, 2) << r.output;  // two cameras: which one?
  EXPECT_THAT(r.output, HasSubstr("several camera components (cam, other): choose one with --camera"));
  r = Mimic("record " + p + " --camera cma -o " + rec + " --frames 20");
  EXPECT_THAT(r.output, HasSubstr("no camera component named 'cma' (did you mean 'cam'?"));
  r = Mimic("record " + p + " --camera cam -o " + rec + " --frames 20 --every 2");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("20 frames written to " + rec + " (20 in the folder)"));
  EXPECT_THAT(r.output, HasSubstr("next: mimic label " + rec));
  EXPECT_EQ(CountLines(d / "rec/frames.csv"), 21);

  r = Mimic("label " + rec + " --auto marker --pipeline " + p + " --kind robot");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("20 frames labelled by 'marker', 0 already labelled, 0 left"));
  EXPECT_EQ(CountLines(d / "rec/labels.csv"), 41);  // the camera's 20 hand labels + 20 robot

  std::ofstream(d / "events.txt") << "key k\nclick 0.25 0.75\nkey s\nkey q\n";
  r = Mimic("label " + rec + " --events " + (d / "events.txt").string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("20 frames; hand 20 labelled, 0 absent; robot 19 labelled, 1 absent; next time it "
                                  "resumes at frame 3"));

  // No window without a display, and the message says what to do.
  r = Shell("env -u DISPLAY -u WAYLAND_DISPLAY " + std::string(MIMIC_EXE) + " label " + rec + " 2>&1");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("xvfb-run"));
  fs::remove_all(d);
}

// The issue's proof that the estimator is replaceable: one preview pipeline, run with each of the
// three estimators by changing only the estimator's plugin line (and its params). The CNN is
// trained first; the ONNX model train_estimator wrote gives the CNN's estimates, frame by frame.
TEST(Cli, TheSamePipelineRunsWithEachEstimatorChangingOnlyItsPlugin) {
  const fs::path d = TempDir("three_estimators");
  std::ofstream(d / "train.yaml") << R"(name: train
seed: 2
components:
  arm: {interface: robot, plugin: bullet_arm, params: {urdf: )" << MIMIC_SOURCE_DIR << R"(/configs/urdf/mimic_arm.urdf, init_noise: 0.6}}
  camera: {interface: camera, plugin: sim_camera, params: {scene: arm}}
  hands: {interface: camera, plugin: human_demo, params: {scene: arm, mode: random, marker: [0.1, 0.85, 0.2]}}
  cnn: {interface: estimator, plugin: imitation_cnn}
stages:
  - stage: collect
    params: {robot: arm, robot_camera: camera, hand_camera: hands, robot_frames: 60, hand_frames: 60}
  - stage: train_estimator
    params: {estimator: cnn, epochs: 2}
)";
  Result r = Mimic("run " + (d / "train.yaml").string() + " --run-dir " + (d / "train").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path trained = d / "train/02_train_estimator";
  ASSERT_TRUE(fs::exists(trained / "model.onnx"));
  EXPECT_THAT(ReadText(trained / "model.onnx.yaml"),
              HasSubstr("plugin: onnx_estimator\nparams: {width: 64, height: 64, channels: rgb, normalize: per_image, "
                        "output: logits, grid: 5, model: model.onnx}"));
  const std::string lines[] = {
      "{interface: estimator, plugin: imitation_cnn, params: {weights: train/02_train_estimator/weights.bin}}",
      "{interface: estimator, plugin: onnx_estimator, params: {model: train/02_train_estimator/model.onnx}}",
      "{interface: estimator, plugin: color_marker, params: {hue_min: 45, hue_max: 75}}",
  };
  std::vector<std::string> estimates;
  for (const std::string& line : lines) {
    std::ofstream(d / "preview.yaml") << R"(name: preview
components:
  arm: {interface: robot, plugin: bullet_arm, params: {urdf: )" << MIMIC_SOURCE_DIR << R"(/configs/urdf/mimic_arm.urdf}}
  demo: {interface: camera, plugin: human_demo, params: {scene: arm, mode: scripted, marker: [0.1, 0.85, 0.2]}}
  est: )" << line << R"(
stages:
  - stage: preview
    params: {camera: demo, estimator: est, frames: 40}
)";
    fs::remove_all(d / "preview");
    r = Mimic("run " + (d / "preview.yaml").string() + " --run-dir " + (d / "preview").string());
    ASSERT_EQ(r.status, 0) << line << "\n" << r.output;
    estimates.push_back(ReadText(d / "preview/01_preview/estimates.csv"));
    EXPECT_EQ(std::count(estimates.back().begin(), estimates.back().end(), '\n'), 41) << line;
  }
  // The CNN and its ONNX export: the same cells, the same points and confidences (to float
  // rounding: the two runtimes sum in different orders).
  auto rows = [](const std::string& csv) {
    std::vector<std::vector<std::string>> out;
    std::istringstream in(csv);
    std::string line, field;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      out.emplace_back();
      while (std::getline(fields, field, ',')) out.back().push_back(field);
    }
    return out;
  };
  const auto cnn = rows(estimates[0]), onnx = rows(estimates[1]);
  ASSERT_EQ(cnn.size(), onnx.size());
  for (size_t i = 0; i < cnn.size(); ++i) {
    EXPECT_EQ(cnn[i][2], onnx[i][2]) << "frame " << i << ": cell";
    for (int col : {3, 4, 5}) EXPECT_NEAR(std::stod(cnn[i][col]), std::stod(onnx[i][col]), 1e-5) << "frame " << i << " column " << col;
  }
  EXPECT_NE(estimates[0], estimates[2]);
  fs::remove_all(d);
}

TEST(Cli, CtrlCDuringRecordKeepsEveryFrame) {
  const fs::path d = TempDir("record_sigint");
  std::ofstream(d / "p.yaml") << kRecordPipeline;
  EXPECT_EQ(RunThenInterrupt({"record", (d / "p.yaml").string(), "--camera", "cam", "-o", (d / "rec").string()},
                             [&] { return CountLines(d / "rec/frames.csv") >= 30; }, std::chrono::seconds(30)),
            130);
  // Every image is listed, every listed image exists, and the manifest counts them.
  const int listed = CountLines(d / "rec/frames.csv") - 1;
  EXPECT_GE(listed, 30);
  int images = 0;
  for (const auto& e : fs::directory_iterator(d / "rec/images")) images += e.path().extension() == ".png";
  EXPECT_EQ(images, listed);
  std::ifstream in(d / "rec/manifest.json");
  EXPECT_EQ(nlohmann::json::parse(in)["frames"].get<int>(), listed);
  fs::remove_all(d);
}

TEST(Cli, ArmBringUpRunsOnTheFakeArmByChangingOneComponent) {
  const fs::path d = TempDir("bringup");
  const int port = 20000 + ::getpid() % 20000;
  const pid_t fake = ::fork();
  if (fake == 0) {
    ::freopen("/dev/null", "w", stdout);
    const std::string p = std::to_string(port);
    ::execl(MIMIC_FAKE_ARM, MIMIC_FAKE_ARM, "--tcp", p.c_str(), nullptr);
    ::_exit(127);
  }
  // The shipped pipeline, with a free port and shorter swings.
  std::ifstream in(std::string(MIMIC_SOURCE_DIR) + "/configs/arm_bringup.yaml");
  std::string yaml((std::istreambuf_iterator<char>(in)), {});
  for (size_t at; (at = yaml.find("5555")) != std::string::npos;) yaml.replace(at, 4, std::to_string(port));
  yaml.replace(yaml.find("seconds_per_joint: 2.0"), 22, "seconds_per_joint: 0.3");
  std::ofstream(d / "bringup.yaml") << yaml;
  Result r;
  for (int attempt = 0; attempt < 50; ++attempt) {  // until the fake arm listens
    r = Mimic("run " + (d / "bringup.yaml").string() + " --run-dir " + (d / "run").string());
    if (r.status == 0 || r.output.find("cannot connect") == std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ::kill(fake, SIGTERM);
  ::waitpid(fake, nullptr, 0);
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream summary(d / "run/summary.json");
  const auto j = nlohmann::json::parse(summary);
  const auto& m = j["stages"][0]["metrics"];
  const std::vector<std::pair<std::string, double>> joints = {{"j0", 1.0}, {"j3", 1.5}, {"j5", 2.0}};
  for (const auto& [joint, max_velocity] : joints) {
    // The fake arm answers each command with the state before it: one control period behind,
    // so it trails by less than one period's motion at full speed.
    EXPECT_NEAR(m["lag_s_" + joint].get<double>(), 0.0333, 1e-3) << joint;
    EXPECT_LT(m["error_rad_" + joint].get<double>(), max_velocity * 0.0333) << joint;
    EXPECT_GT(m["error_rad_" + joint].get<double>(), 0.0) << joint;
  }
  EXPECT_TRUE(fs::exists(d / "run/01_exercise/joints.png"));
  fs::remove_all(d);
}

// Runs `mimic [--plugin-path P] run PIPELINE --run-dir RUN` (then `--resume RUN`) `attempts`
// times, each killed with SIGKILL after a random delay from `rng`; `check(attempt)` looks at the
// folder after each kill. A run that ends by itself must have succeeded. Returns the kills that
// landed mid-run.
int KillRepeatedly(const std::string& plugin_path, const std::string& pipeline, const std::string& run, int attempts,
                   std::mt19937& rng, std::uniform_int_distribution<int> delay_ms,
                   const std::function<void(int)>& check) {
  int kills = 0;
  for (int attempt = 0; attempt < attempts; ++attempt) {
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::freopen("/dev/null", "w", stdout);
      ::freopen("/dev/null", "w", stderr);
      std::vector<std::string> args = {MIMIC_EXE};
      if (!plugin_path.empty()) args.insert(args.end(), {"--plugin-path", plugin_path});
      args.insert(args.end(), {"run", pipeline, attempt == 0 ? "--run-dir" : "--resume", run});
      std::vector<char*> argv;
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(MIMIC_EXE, argv.data());
      ::_exit(127);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    const bool killed = ::kill(pid, SIGKILL) == 0;
    int raw = 0;
    ::waitpid(pid, &raw, 0);
    if (killed && WIFSIGNALED(raw)) {
      ++kills;
    } else {
      EXPECT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << "attempt " << attempt << " ended with " << raw;
    }
    check(attempt);
  }
  return kills;
}

// A training run killed with SIGKILL at random moments (seeded) never corrupts its run folder or
// its last checkpoint, and resuming finishes it with every epoch done exactly once.
TEST(Cli, SigkillAtRandomMomentsThenResumeFinishesTheRun) {
  const fs::path d = TempDir("sigkill");
  std::ofstream(d / "p.yaml") << mimic::test::LearnPipeline(200, 600);
  const std::string pipeline = (d / "p.yaml").string(), run = (d / "run").string();
  std::mt19937 rng(20261212);
  const int kills = KillRepeatedly("", pipeline, run, 5, rng, std::uniform_int_distribution<int>(100, 700), [&](int attempt) {
    // Whatever the moment: the files that exist are whole.
    if (fs::exists(d / "run/summary.json")) {
      std::ifstream in(d / "run/summary.json");
      EXPECT_NO_THROW(nlohmann::json::parse(in)) << "after kill " << attempt;
    }
    const fs::path ckpt = d / "run/02_train_estimator/checkpoint";
    if (fs::exists(ckpt)) {
      EXPECT_TRUE(fs::exists(ckpt / "checkpoint.bin")) << "after kill " << attempt;
      std::ifstream in(ckpt / "progress.json");
      EXPECT_NO_THROW(nlohmann::json::parse(in)) << "after kill " << attempt;
    }
  });
  EXPECT_GE(kills, 3);  // most attempts were killed mid-run
  const Result r = Mimic("run " + pipeline + " --resume " + run);
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(d / "run/summary.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["stages"][0]["metrics"]["hand_frames"], 600.0);
  EXPECT_EQ(j["stages"][1]["metrics"]["epochs"], 200.0);
  EXPECT_GT(j["stages"][2]["metrics"]["cell_accuracy"].get<double>(), 0.8);
  // Every epoch exactly once in metrics.csv, in order.
  std::ifstream metrics(d / "run/02_train_estimator/metrics.csv");
  std::string line;
  std::getline(metrics, line);
  int expected = 1;
  while (std::getline(metrics, line)) EXPECT_EQ(std::stoi(line), expected++) << line;
  EXPECT_EQ(expected, 201);
  // The dataset holds exactly what collect wanted, every row's image on disk (Dataset checks).
  EXPECT_EQ(CountLines(d / "run/01_collect/dataset/labels.csv"), 601);
  fs::remove_all(d);
}

// A run resumed after train_estimator finished: the stage is skipped, and the estimator gets its
// trained weights back, so the stage after it measures what the uninterrupted run measured (it
// measured an untrained network before: issue 20's "a resumed run gives the same result").
TEST(Cli, AResumeAfterTrainEstimatorGivesTheLaterStagesTheTrainedWeights) {
  const fs::path d = TempDir("resume_weights");
  std::ofstream(d / "p.yaml") << mimic::test::LearnPipeline(30, 300);
  const std::string pipeline = (d / "p.yaml").string(), run = (d / "run").string();
  ASSERT_EQ(Mimic("run " + pipeline + " --run-dir " + run + " -q").status, 0);
  nlohmann::json j;
  {
    std::ifstream in(d / "run/summary.json");
    j = nlohmann::json::parse(in);
  }
  const double whole = j["stages"][2]["metrics"]["cell_accuracy"].get<double>();
  EXPECT_GT(whole, 0.8);
  // As if the run had stopped before its last stage.
  j["stages"][2]["status"] = "pending";
  j["stages"][2].erase("metrics");
  j["status"] = "stopped";
  std::ofstream(d / "run/summary.json") << j.dump(2);
  const Result r = Mimic("run " + pipeline + " --resume " + run);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("has its trained weights again"));
  std::ifstream in(d / "run/summary.json");
  const auto resumed = nlohmann::json::parse(in);
  EXPECT_EQ(resumed["status"], "ok");
  EXPECT_EQ(resumed["stages"][2]["metrics"]["cell_accuracy"].get<double>(), whole);
  fs::remove_all(d);
}

TEST(Cli, AStalledPluginEndsTheRunWithTheRobotsStoppedAndTheSummaryWritten) {
  const fs::path d = TempDir("stall");
  std::ofstream(d / "p.yaml") << R"(name: stall
components:
  cam: {interface: camera, plugin: test_camera, params: {frames: 1000000}}
  demo_cam: {interface: camera, plugin: test_camera, params: {frames: 12}}
  est: {interface: estimator, plugin: brightest_cell}
  robot: {interface: robot, plugin: test_robot}
  explorer: {interface: explorer, plugin: constant_explorer, params: {value: 0.0}}
  task: {interface: task, plugin: imitate}
  g: {interface: policy, plugin: glitch_policy, params: {fault: stall, after: 5, stall: 60}}
stages:
  - stage: demonstrate
    params: {camera: demo_cam, estimator: est, save_frames: false}
  - stage: train_policy
    params: {task: task, robot: robot, camera: cam, estimator: est, policy: g, explorer: explorer, episodes: 2, stall_timeout: 0.5}
)";
  const auto start = std::chrono::steady_clock::now();
  const Result r = Mimic(kGood + " run " + (d / "p.yaml").string() + " --run-dir " + (d / "run").string());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_LT(seconds, 10.0);  // not the plugin's 60 s
  EXPECT_THAT(r.output, HasSubstr("policy 'g' (glitch_policy): Update has not returned for"));
  std::ifstream in(d / "run/summary.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["status"], "failed");
  EXPECT_EQ(j["stages"][1]["status"], "failed");
  EXPECT_THAT(j["error"].get<std::string>(), HasSubstr("the plugin is stalled; the robots were stopped"));
  fs::remove_all(d);
}

// The same for train_policy: its checkpoint (policy/ with progress.json) is committed whole, and
// the episodes after it are dropped from metrics.csv on resume.
TEST(Cli, SigkillDuringTrainPolicyThenResumeRunsEveryEpisodeOnce) {
  const fs::path d = TempDir("sigkill_policy");
  std::ofstream(d / "p.yaml") << R"(name: policy_kill
seed: 5
components:
  cam: {interface: camera, plugin: test_camera, params: {frames: 100000000}}
  demo_cam: {interface: camera, plugin: test_camera, params: {frames: 40}}
  est: {interface: estimator, plugin: brightest_cell}
  robot: {interface: robot, plugin: test_robot}
  policy: {interface: policy, plugin: zero_policy}
  explorer: {interface: explorer, plugin: constant_explorer, params: {value: 0.1}}
  task: {interface: task, plugin: imitate}
stages:
  - stage: demonstrate
    params: {camera: demo_cam, estimator: est, save_frames: false}
  - stage: train_policy
    params: {task: task, robot: robot, camera: cam, estimator: est, policy: policy, explorer: explorer, episodes: 12000,
             eval_every: 0, checkpoint_every: 7}
)";
  const std::string pipeline = (d / "p.yaml").string(), run = (d / "run").string();
  std::mt19937 rng(7);
  const int kills = KillRepeatedly(MIMIC_TEST_GOOD_DIR, pipeline, run, 4, rng, std::uniform_int_distribution<int>(150, 600),
                                   [&](int attempt) {
    const fs::path progress = d / "run/02_train_policy/policy/progress.json";
    if (fs::exists(progress)) {
      std::ifstream in(progress);
      EXPECT_NO_THROW(nlohmann::json::parse(in)) << "after kill " << attempt;
    }
  });
  EXPECT_GE(kills, 3);
  const Result r = Mimic(kGood + " run " + pipeline + " --resume " + run);
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream metrics(d / "run/02_train_policy/metrics.csv");
  std::string line;
  std::getline(metrics, line);
  int expected = 1;
  while (std::getline(metrics, line)) EXPECT_EQ(std::stoi(line), expected++) << line;
  EXPECT_EQ(expected, 12001);
  fs::remove_all(d);
}

}  // namespace
