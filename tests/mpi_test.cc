// `mpirun -np 2 mimic run PIPELINE` (issue 22): the same pipeline as one process, data-parallel.
// These tests start real MPI jobs (mpirun -np 2 --oversubscribe, as root --allow-run-as-root):
// rank 0 owns the run folder, the other writes only its shard log; train_estimator with two
// ranks learns as one does, and two runs with the same seed and N give the same figures; a rank
// SIGKILLed mid-run ends the job with a clear error, the last checkpoint intact, and the run
// resumes with the same number of ranks (the figures of a run not killed) or another; train_policy with
// two arms trains and evaluates.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "config_text.h"
#include "shell.h"

namespace mimic::test {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

std::string Mpirun(int ranks) {
  // Under AddressSanitizer (scripts/test's ASAN_OPTIONS) the ranks check every access and every
  // undefined behaviour as any test does, but not leaks: what OpenMPI's start-up allocates
  // outlives MPI_Finalize, and its components are dlclose()d there, so their stacks show
  // "<unknown module>" frames no suppression can name (OpenMPI has no frame pointers). The slow
  // unwinder, which would reach the OpenMPI libraries below them, deadlocks: a rank's malloc
  // inside libgcc's _Unwind_Find_FDE unwinds again and waits on the unwinder's own lock (seen in
  // the sweep test, both threads of a rank parked on it). The code these jobs run is leak-checked
  // by the single-process tests of the same suite.
  std::string env;
  if (const char* asan = std::getenv("ASAN_OPTIONS"); asan != nullptr && *asan != '\0') {
    env = "ASAN_OPTIONS='" + std::string(asan) + ":detect_leaks=0' ";
  }
  return env + MIMIC_MPIEXEC + " -np " + std::to_string(ranks) + " --oversubscribe --allow-run-as-root ";
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A small estimator pipeline: pattern_camera frames, a small CNN on a 3x3 grid.
std::string EstimatorPipeline(int epochs, int frames = 400, const std::string& cnn = "grid: 3, input: 16, channels: [4, 8, 8], hidden: 32",
                              int batch = 16) {
  return R"(name: mpi_learn
seed: 5
components:
  cam:
    interface: camera
    plugin: pattern_camera
    params: {width: 32, height: 32, motion: random, radius: 0.12, noise: 2}
  cnn:
    interface: estimator
    plugin: imitation_cnn
    params: {)" + cnn + R"(}
stages:
  - stage: collect
    params: {hand_camera: cam, robot_frames: 0, hand_frames: )" +
         std::to_string(frames) + R"(, grid: 3}
  - stage: train_estimator
    params: {estimator: cnn, epochs: )" +
         std::to_string(epochs) + R"(, batch: )" + std::to_string(batch) + R"(, patience: 1000, learning_rate: 0.003}
)";
}

// Pendulum swing-up on every rank: `policy` (its plugin line and params, indented as a
// component's), Gaussian noise, train_policy for `episodes` with an evaluation and a checkpoint
// every 2 episodes; then `more_stages`.
std::string PendulumPipeline(const std::string& policy, int episodes, const std::string& more_stages = "") {
  return R"(name: mpi_pendulum
seed: 3
components:
  pendulum:
    interface: robot
    plugin: pendulum
  swing_up:
    interface: task
    plugin: swing_up
  policy:
    interface: policy
)" + policy + R"(
  noise:
    interface: explorer
    plugin: gaussian
    params: {sigma: 0.2, fade: false}
stages:
  - stage: train_policy
    params: {task: swing_up, robot: pendulum, policy: policy, explorer: noise, episodes: )" +
         std::to_string(episodes) + R"(, eval_every: 2, eval_episodes: 3,
             checkpoint_every: 2}
)" + more_stages;
}

class MpiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mimic_mpi_test_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
    else std::cerr << "kept for a look: " << dir_.string() << "\n";
  }
  fs::path Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  Result Run(int ranks, const fs::path& pipeline, const fs::path& run_dir, const std::string& extra = "") {
    return Shell(Mpirun(ranks) + MIMIC_EXE " run " + pipeline.string() + " --run-dir " + run_dir.string() + " " + extra + " 2>&1");
  }
  static nlohmann::json Summary(const fs::path& run_dir) { return nlohmann::json::parse(ReadAll(run_dir / "summary.json")); }
  // A CSV file's rows, each its cells (a trailing comma: an empty last cell).
  static std::vector<std::vector<std::string>> Cells(const fs::path& csv) {
    std::stringstream in(ReadAll(csv));
    std::vector<std::vector<std::string>> rows;
    for (std::string line; std::getline(in, line);) {
      std::vector<std::string> cells;
      std::stringstream fields(line);
      for (std::string cell; std::getline(fields, cell, ',');) cells.push_back(cell);
      if (!line.empty() && line.back() == ',') cells.emplace_back();
      rows.push_back(std::move(cells));
    }
    return rows;
  }
  // metrics.csv without its seconds column (the only one that depends on the machine's speed).
  static std::string Figures(const fs::path& csv) {
    std::stringstream out;
    int seconds = -1;
    bool header = true;
    for (const std::vector<std::string>& cells : Cells(csv)) {
      if (header) seconds = int(std::find(cells.begin(), cells.end(), "seconds") - cells.begin());
      header = false;
      for (size_t i = 0; i < cells.size(); ++i) {
        if (int(i) != seconds) out << cells[i] << ',';
      }
      out << "\n";
    }
    return out.str();
  }
  static std::set<std::string> Files(const fs::path& run_dir) {
    std::set<std::string> names;
    for (const auto& e : fs::recursive_directory_iterator(run_dir)) names.insert(fs::relative(e.path(), run_dir).string());
    return names;
  }
  fs::path dir_;
};

TEST_F(MpiTest, TwoRanksTrainTheEstimatorAsOneAndTheSameSeedGivesTheSameFigures) {
  const fs::path pipeline = Write("learn.yaml", EstimatorPipeline(6));
  const Result one = Run(1, pipeline, dir_ / "one");
  ASSERT_EQ(one.status, 0) << one.output;
  const Result two = Run(2, pipeline, dir_ / "two");
  ASSERT_EQ(two.status, 0) << two.output;
  const Result again = Run(2, pipeline, dir_ / "again");
  ASSERT_EQ(again.status, 0) << again.output;

  const nlohmann::json s1 = Summary(dir_ / "one"), s2 = Summary(dir_ / "two");
  EXPECT_EQ(s2.at("status"), "ok");
  EXPECT_EQ(s2.at("ranks"), 2);
  const auto& m1 = s1.at("stages").at(1).at("metrics");
  const auto& m2 = s2.at("stages").at(1).at("metrics");
  EXPECT_EQ(m2.at("ranks"), 2);
  EXPECT_GT(m1.at("val_accuracy").get<double>(), 0.6) << "one rank did not learn";
  // The same frames and augmentations in every global batch whatever N: only the order of the
  // sums differs between one rank and two.
  EXPECT_NEAR(m2.at("val_accuracy").get<double>(), m1.at("val_accuracy").get<double>(), 0.05);
  // Same seed, same N: the same figures, epoch by epoch.
  const fs::path csv = "02_train_estimator/metrics.csv";
  EXPECT_EQ(Figures(dir_ / "two" / csv), Figures(dir_ / "again" / csv));
  // Rank 1 wrote nothing in the run folder but its shard log.
  std::set<std::string> files1 = Files(dir_ / "one"), files2 = Files(dir_ / "two");
  EXPECT_TRUE(files2.count("log.rank1.txt"));
  files2.erase("log.rank1.txt");
  EXPECT_EQ(files1, files2);
  EXPECT_THAT(ReadAll(dir_ / "two" / "log.rank1.txt"), HasSubstr("rank 1 of 2"));
}

// The CNN's fully connected weights (65,536 here, as many as the host's large-sum path takes on:
// core/host/job.cc) summed over three ranks: shards of 21,846 and 21,844 numbers, each rank's
// shard of a batch of 8 two or three frames. The ranks of one machine sum through MPI shared
// memory (here from 65,536 numbers: MIMIC_MPI_SHARED_MEMORY); with MIMIC_MPI_SHARED_MEMORY=0
// round the ring (what ranks on several machines do).
// Past step 100 the ranks compare their weights (the job fails if they differ), the sums are the
// one rank's (the same training loss epoch by epoch up to the order of the additions), and the
// two paths add in the same order: the same figures, bit for bit.
TEST_F(MpiTest, ThreeRanksSumALargeLayerThroughSharedMemoryAndRoundTheRingAsOneRankDoes) {
  const fs::path pipeline = Write("ring.yaml", EstimatorPipeline(4, 300, "grid: 3, input: 32, channels: [4, 8, 16], hidden: 64", 8));
  const Result one = Run(1, pipeline, dir_ / "one");
  ASSERT_EQ(one.status, 0) << one.output;
  const Result three = Shell("MIMIC_MPI_SHARED_MEMORY=65536 " + Mpirun(3) + MIMIC_EXE " run " + pipeline.string() + " --run-dir " +
                             (dir_ / "three").string() + " 2>&1");
  ASSERT_EQ(three.status, 0) << three.output;
  const Result ring = Shell("MIMIC_MPI_SHARED_MEMORY=0 " + Mpirun(3) + MIMIC_EXE " run " + pipeline.string() + " --run-dir " +
                            (dir_ / "ring").string() + " 2>&1");
  ASSERT_EQ(ring.status, 0) << ring.output;
  // By default sums of fewer than 1,048,576 numbers: the 65,536 on their own, with no messages.
  const Result flat = Run(3, pipeline, dir_ / "flat");
  ASSERT_EQ(flat.status, 0) << flat.output;
  EXPECT_THAT(ReadAll(dir_ / "flat/log.txt"), HasSubstr("smaller sums (65536 numbers here) go through shared memory"));
  const std::string shared = "sums of 65536 numbers or more go through shared memory";
  EXPECT_THAT(ReadAll(dir_ / "three/log.txt"), HasSubstr(shared));
  EXPECT_THAT(ReadAll(dir_ / "ring/log.txt"), Not(HasSubstr(shared)));
  const auto losses = [](const fs::path& csv) {
    std::vector<double> out;
    std::stringstream in(ReadAll(csv));
    std::string line;
    std::getline(in, line);  // epoch,train_loss,...
    while (std::getline(in, line)) out.push_back(std::stod(line.substr(line.find(',') + 1)));
    return out;
  };
  const fs::path csv = "02_train_estimator/metrics.csv";
  const std::vector<double> l1 = losses(dir_ / "one" / csv);
  const std::vector<double> l3 = losses(dir_ / "three" / csv);
  ASSERT_EQ(l1.size(), 4u);
  ASSERT_EQ(l3.size(), 4u);
  EXPECT_GT(l1[0], l1[3]) << "one rank did not learn";
  for (size_t e = 0; e < 2; ++e) EXPECT_NEAR(l3[e], l1[e], 0.01 * l1[e]) << "epoch " << e + 1;
  EXPECT_EQ(Figures(dir_ / "three" / csv), Figures(dir_ / "ring" / csv));
  EXPECT_EQ(Figures(dir_ / "flat" / csv), Figures(dir_ / "ring" / csv));
  EXPECT_EQ(Summary(dir_ / "three").at("ranks"), 3);
}

// The sweep as one MPI job (bench/compare_explorers.sh under mpirun): two runs over two ranks,
// each a plain mimic run of its own (not a rank of the job), and rank 0's one table the same as
// the one a single process writes for the same runs. The "finished push_button run" it starts
// from is a tiny one: configs/push_button.yaml's components, 60 frames, one epoch, the
// demonstration.
TEST_F(MpiTest, ASweepOverTwoRanksGathersTheTableOneProcessWrites) {
  std::string config = ReadAll(fs::path(MIMIC_SOURCE_DIR) / "configs/push_button.yaml");
  for (size_t at; (at = config.find("urdf: urdf/")) != std::string::npos;) {
    config.replace(at, 11, "urdf: " MIMIC_SOURCE_DIR "/configs/urdf/");
  }
  config = config.substr(0, config.find("\nstages:")) + R"(
stages:
  - stage: collect
    params: {robot: arm_anywhere, robot_camera: camera_anywhere, hand_camera: hands, robot_frames: 30, hand_frames: 30}
  - stage: train_estimator
    params: {estimator: cnn, epochs: 1, onnx: false}
  - stage: demonstrate
    params: {camera: demo, estimator: cnn}
)";
  const Result base = Run(1, Write("push_button_tiny.yaml", config), dir_ / "base");
  ASSERT_EQ(base.status, 0) << base.output;
  const std::string sweep = std::string("cd ") + MIMIC_SOURCE_DIR + " && VARIANTS=heuristic_alone MIMIC=" MIMIC_EXE " ";
  const std::string args = " bench/compare_explorers.sh " + (dir_ / "base").string() + " 2 2 ";
  const Result one = Shell(sweep + "JOBS=1 bash" + args + (dir_ / "one").string() + " 2>&1");
  ASSERT_EQ(one.status, 0) << one.output;
  const Result two = Shell(sweep + Mpirun(2) + "bash" + args + (dir_ / "two").string() + " 2>&1");
  ASSERT_EQ(two.status, 0) << two.output;
  EXPECT_THAT(two.output, HasSubstr("compare_explorers: rank 1 of 2: 1 run to do"));
  const std::string table = ReadAll(dir_ / "two/table.md");
  EXPECT_THAT(table, HasSubstr("| heuristic_alone | 2 |"));  // both runs, one from each rank
  EXPECT_EQ(table, ReadAll(dir_ / "one/table.md"));
  for (const char* run : {"heuristic_alone-1", "heuristic_alone-2"}) {
    EXPECT_EQ(Summary(dir_ / "two" / run).at("status"), "ok") << run;
    EXPECT_FALSE(fs::exists(dir_ / "two" / run / "log.rank1.txt")) << run << " ran as a rank of the sweep's job";
  }
}

// A seed sweep (scripts/sweep) as one MPI job: three runs of a short pendulum pipeline over two
// ranks (rank 0 takes seeds 1 and 3, rank 1 seed 2, made slow so that rank 0 must wait for it),
// each a plain mimic run of its own, and rank 0's tables the same as one process's; started
// again, nothing is run again; a run that fails is reported as failed, with exit status 1.
TEST_F(MpiTest, ASeedSweepSpreadsItsRunsOverTwoRanksAndWritesOneProcesssTables) {
  const fs::path pipeline =
      Write("pendulum_short.yaml", test::EditedConfig("configs/pendulum.yaml", {{"episodes: 100, eval_every: 10", "episodes: 4, eval_every: 2"},
                                                                                  {"episodes: 50}", "episodes: 2}"}}));
  // mimic, but seed 2's run starts 3 s late, and with SWEEP_TEST_FAIL=N seed N's run fails.
  const fs::path wrapper = Write("mimic_wrapper.sh", std::string("#!/bin/sh\n"
                                                                 "case \"$*\" in\n"
                                                                 "  *\"--seed 2\"*) sleep 3 ;;\n"
                                                                 "esac\n"
                                                                 "case \"$*\" in\n"
                                                                 "  *\"--seed ${SWEEP_TEST_FAIL:-none}\"*) echo 'a failure' >&2; exit 3 ;;\n"
                                                                 "esac\n"
                                                                 "exec " MIMIC_EXE " \"$@\"\n"));
  fs::permissions(wrapper, fs::perms::owner_all);
  const std::string sweep = std::string("cd ") + MIMIC_SOURCE_DIR + " && MIMIC=" + wrapper.string() + " ";
  const std::string args = " scripts/sweep -s 1-3 -o ";
  const Result one = Shell(sweep + "JOBS=1 bash" + args + (dir_ / "one").string() + " " + pipeline.string() + " 2>&1");
  ASSERT_EQ(one.status, 0) << one.output;
  const Result two = Shell(sweep + Mpirun(2) + "bash" + args + (dir_ / "two").string() + " " + pipeline.string() + " 2>&1");
  ASSERT_EQ(two.status, 0) << two.output;
  EXPECT_THAT(two.output, HasSubstr("sweep: rank 1 of 2: 1 run to do"));
  EXPECT_THAT(two.output, HasSubstr("sweep: rank 0 of 2: 2 runs to do"));
  // runs.csv without its wall-clock column, table.md without its date line and wall seconds: the same.
  const auto figures = [](const std::string& csv) {
    std::stringstream in(csv), out;
    for (std::string line; std::getline(in, line);) {
      std::vector<std::string> cells;
      std::stringstream row(line);
      for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
      for (size_t i = 0; i < cells.size(); ++i) {
        if (i != 3) out << cells[i] << ',';
      }
      out << '\n';
    }
    return out.str();
  };
  const std::string csv = ReadAll(dir_ / "two/runs.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4) << csv;  // the header and three runs
  EXPECT_THAT(csv, HasSubstr("\"pendulum_short\",2,\"ok\""));  // rank 1's, which rank 0 waited for
  EXPECT_THAT(csv, HasSubstr("evaluate.mean_return"));
  EXPECT_EQ(figures(csv), figures(ReadAll(dir_ / "one/runs.csv")));
  const auto figures_of_table = [](const std::string& table) {
    std::stringstream in(table), out;
    for (std::string line; std::getline(in, line);) {
      if (line.find(" UTC, ") == std::string::npos && line.find("(wall seconds)") == std::string::npos) out << line << '\n';
    }
    return out.str();
  };
  const std::string table = ReadAll(dir_ / "two/table.md");
  EXPECT_THAT(table, HasSubstr("3 of 3 runs finished (seeds 1, 2, 3)"));
  EXPECT_THAT(table, HasSubstr("| evaluate.mean_return |"));
  EXPECT_EQ(figures_of_table(table), figures_of_table(ReadAll(dir_ / "one/table.md")));
  for (const char* run : {"pendulum_short-s1", "pendulum_short-s2", "pendulum_short-s3"}) {
    EXPECT_EQ(Summary(dir_ / "two" / run).at("status"), "ok") << run;
    EXPECT_FALSE(fs::exists(dir_ / "two" / run / "log.rank1.txt")) << run << " ran as a rank of the sweep's job";
  }
  const Result again = Shell(sweep + "bash" + args + (dir_ / "two").string() + " " + pipeline.string() + " 2>&1");
  ASSERT_EQ(again.status, 0) << again.output;
  EXPECT_THAT(again.output, HasSubstr("sweep: 0 runs to do"));
  const Result failing = Shell(sweep + "SWEEP_TEST_FAIL=3 bash" + args + (dir_ / "failing").string() + " " + pipeline.string() + " 2>&1");
  EXPECT_EQ(failing.status, 1) << failing.output;
  EXPECT_THAT(failing.output, HasSubstr("failed: " + (dir_ / "failing/pendulum_short-s3").string()));
  EXPECT_THAT(ReadAll(dir_ / "failing/runs.csv"), HasSubstr("\"pendulum_short\",3,\"failed\""));
  EXPECT_THAT(ReadAll(dir_ / "failing/table.md"), HasSubstr("2 of 3 runs finished (seeds 1, 2); seed 3: failed"));
  const Result bad = Shell(sweep + "bash scripts/sweep -s 3-1 " + pipeline.string() + " 2>&1");
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_THAT(bad.output, HasSubstr("-s '3-1': '3-1' is not a seed or a range a-b"));
}

TEST_F(MpiTest, ARankKilledMidRunEndsTheJobWithAClearErrorAndTheRunResumesWithTheSameOrAnotherN) {
  // Epochs of about a second or more here, so that the kill lands mid-run.
  const int epochs = 8;
  const fs::path pipeline = Write("learn.yaml", EstimatorPipeline(epochs, 1000, "grid: 3, input: 32, channels: [8, 16, 16], hidden: 64"));
  const fs::path run = dir_ / "run";
  const fs::path progress = run / "02_train_estimator" / "checkpoint" / "progress.json";
  const fs::path output = dir_ / "job.txt";
  const pid_t job = ::fork();
  ASSERT_GE(job, 0);
  if (job == 0) {
    const std::string cmd = Mpirun(2) + MIMIC_EXE " run " + pipeline.string() + " --run-dir " + run.string() + " > " +
                            output.string() + " 2>&1";
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait for two epochs' checkpoints, then SIGKILL rank 1 (its pid is in its shard log).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(4);
  int epoch = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!fs::exists(progress)) continue;
    try {
      epoch = nlohmann::json::parse(ReadAll(progress)).at("epoch").get<int>();
    } catch (const std::exception&) {
      continue;
    }
    if (epoch >= 2) break;
  }
  ASSERT_GE(epoch, 2) << ReadAll(output);
  const std::string shard = ReadAll(run / "log.rank1.txt");
  const size_t at = shard.find("(pid ");
  ASSERT_NE(at, std::string::npos) << shard;
  const pid_t rank1 = pid_t(std::atoi(shard.c_str() + at + 5));
  ASSERT_GT(rank1, 1);
  ASSERT_EQ(::kill(rank1, SIGKILL), 0);
  int raw = 0;
  ASSERT_EQ(::waitpid(job, &raw, 0), job);
  const std::string text = ReadAll(output);
  EXPECT_TRUE(!WIFEXITED(raw) || WEXITSTATUS(raw) != 0) << text;
  EXPECT_THAT(text, HasSubstr("rank 1")) << "mpirun names the rank that died";

  // summary.json tells what happened; the checkpoint is a whole one.
  const nlohmann::json s = Summary(run);
  EXPECT_NE(s.at("status"), "ok");
  EXPECT_NE(s.at("status"), "running") << "rank 0 wrote its summary before the job ended";
  EXPECT_THAT(s.value("error", ""), HasSubstr("the MPI job is ending"));
  const int kept = nlohmann::json::parse(ReadAll(progress)).at("epoch").get<int>();
  EXPECT_GE(kept, 2);

  // Resumed with two ranks again: the figures of the run that was not killed, epoch by epoch.
  // The checkpoint holds the whole optimiser state though each rank stepped only its shard of
  // the large weights (ZeRO stage 1: the shards' moments gathered before rank 0 saves); without
  // the gather rank 1 would resume from rank 0's stale copy of its shard's moments.
  fs::copy(run, dir_ / "again", fs::copy_options::recursive);
  const Result again = Shell(Mpirun(2) + MIMIC_EXE " run --resume " + (dir_ / "again").string() + " 2>&1");
  ASSERT_EQ(again.status, 0) << again.output;
  const Result whole = Run(2, pipeline, dir_ / "whole");
  ASSERT_EQ(whole.status, 0) << whole.output;
  EXPECT_EQ(Figures(dir_ / "again" / "02_train_estimator" / "metrics.csv"), Figures(dir_ / "whole" / "02_train_estimator" / "metrics.csv"));

  // Resumed with one rank (any N): it continues after the kept epoch and finishes.
  const Result resumed = Shell(Mpirun(1) + MIMIC_EXE " run --resume " + run.string() + " 2>&1");
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  EXPECT_THAT(resumed.output, HasSubstr("resuming after epoch " + std::to_string(kept)));
  EXPECT_EQ(Summary(run).at("status"), "ok");
  const std::string rows = Figures(run / "02_train_estimator" / "metrics.csv");
  EXPECT_EQ(std::count(rows.begin(), rows.end(), '\n'), epochs + 1) << rows;
}

// A rank other than 0 dies while rank 0 runs a stage of its own alone (collect): the other
// ranks are idle then, so mpirun is what hears it; it ends the job at once (SIGTERM to rank 0),
// and rank 0's stage stops as on Ctrl-C: the frames collected so far kept, a whole dataset, and
// summary.json says "stopped" (mpirun's message names the rank).
TEST_F(MpiTest, ARankKilledWhileRankZeroCollectsAloneEndsTheJobAtOnceAndKeepsTheFrames) {
  const std::string pipeline = EstimatorPipeline(1, 200000);
  const fs::path run = dir_ / "run";
  const fs::path output = dir_ / "job.txt";
  const pid_t job = ::fork();
  ASSERT_GE(job, 0);
  if (job == 0) {
    const std::string cmd = Mpirun(2) + MIMIC_EXE " run " + Write("collect.yaml", pipeline).string() + " --run-dir " +
                            run.string() + " > " + output.string() + " 2>&1";
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Rank 1's pid from its shard log, once rank 0 has begun collecting.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(2);
  pid_t rank1 = 0;
  while (std::chrono::steady_clock::now() < deadline && rank1 == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!fs::exists(run / "01_collect" / "dataset" / "images")) continue;
    const std::string shard = ReadAll(run / "log.rank1.txt");
    if (const size_t at = shard.find("(pid "); at != std::string::npos) rank1 = pid_t(std::atoi(shard.c_str() + at + 5));
  }
  ASSERT_GT(rank1, 1) << ReadAll(output);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_EQ(::kill(rank1, SIGKILL), 0);
  const auto killed = std::chrono::steady_clock::now();
  int raw = 0;
  ASSERT_EQ(::waitpid(job, &raw, 0), job);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  const std::string text = ReadAll(output);
  EXPECT_TRUE(!WIFEXITED(raw) || WEXITSTATUS(raw) != 0) << text;
  EXPECT_THAT(text, HasSubstr("rank 1")) << "mpirun names the rank that died";
  EXPECT_LT(seconds, 30.0) << "the job went on after rank 1 died (200,000 frames take minutes)\n" << text;
  const nlohmann::json s = Summary(run);
  const auto& collect = s.at("stages").at(0);
  EXPECT_EQ(collect.at("status"), "stopped") << s.dump(2);
  const double frames = collect.at("metrics").at("hand_frames").get<double>();
  EXPECT_GT(frames, 0);
  EXPECT_LT(frames, 200000);
  // The dataset is a whole one: every frame collected is listed and labelled.
  const std::string labels = ReadAll(run / "01_collect" / "dataset" / "labels.csv");
  EXPECT_EQ(double(std::count(labels.begin(), labels.end(), '\n')), frames + 1);
}

TEST_F(MpiTest, TwoArmsTrainOnePolicyAndTheSameSeedGivesTheSameFigures) {
  const fs::path pipeline = Write("pendulum.yaml", PendulumPipeline(R"(    plugin: ddpg
    params: {actor_hidden: [32, 32], critic_hidden: [32, 32], batch: 32, warmup: 300})",
                                                                      6, R"(  - stage: evaluate
    params: {task: swing_up, robot: pendulum, policy: policy, episodes: 3}
)"));
  // The networks' sums (the critic's 1,251 numbers, the actor's 1,219) through shared memory, with no message between the ranks;
  // again round the ring of MPI's messages (MIMIC_MPI_SHARED_MEMORY=0): the same run, bit for bit.
  const Result two = Run(2, pipeline, dir_ / "two");
  ASSERT_EQ(two.status, 0) << two.output;
  const Result again = Shell("MIMIC_MPI_SHARED_MEMORY=0 " + Mpirun(2) + MIMIC_EXE " run " + pipeline.string() + " --run-dir " +
                             (dir_ / "again").string() + " 2>&1");
  ASSERT_EQ(again.status, 0) << again.output;
  const std::string flat = "smaller sums (1251 numbers here) go through shared memory with no message";
  EXPECT_THAT(ReadAll(dir_ / "two/log.txt"), HasSubstr(flat));
  EXPECT_THAT(ReadAll(dir_ / "again/log.txt"), Not(HasSubstr("go through shared memory")));
  const nlohmann::json s = Summary(dir_ / "two");
  EXPECT_EQ(s.at("status"), "ok");
  const auto& train = s.at("stages").at(0).at("metrics");
  EXPECT_EQ(train.at("episodes").get<double>(), 6);
  // Six episodes of 200 steps over both arms: 1200 environment steps in three rounds.
  EXPECT_EQ(train.at("steps").get<double>(), 1200);
  const fs::path csv = "01_train_policy/metrics.csv";
  const std::string rows = Figures(dir_ / "two" / csv);
  EXPECT_EQ(std::count(rows.begin(), rows.end(), '\n'), 1 + 3) << rows;  // the header, a row a round
  EXPECT_EQ(rows, Figures(dir_ / "again" / csv));
  EXPECT_EQ(ReadAll(dir_ / "two" / "02_evaluate" / "evaluation.csv"), ReadAll(dir_ / "again" / "02_evaluate" / "evaluation.csv"));
  // What the stage's collective calls cost rank 0 (two sums an update and the rounds' agreements),
  // in its summary and in each rank's log.
  const auto& mpi = s.at("stages").at(0).at("mpi");
  EXPECT_GT(mpi.at("calls").get<double>(), 2 * 300);
  EXPECT_GT(mpi.at("seconds").get<double>(), 0);
  EXPECT_LE(mpi.at("waiting_seconds").get<double>(), mpi.at("seconds").get<double>());
  EXPECT_FALSE(s.at("stages").at(1).contains("mpi")) << "evaluate is rank 0's alone";
  EXPECT_THAT(ReadAll(dir_ / "two/log.rank1.txt"), HasSubstr("stage train_policy: MPI: "));
}

// A stop request that reaches one rank late (here rank 1, during a round's updates, after the
// round's agreement: as Ctrl-C can reach one process of several a moment after the others) stops
// both ranks together at the next agreement: the job ends "stopped" with the last checkpoint, not
// with ranks making different collective calls (before: rank 1 left the stage while rank 0 went
// on, and rank 1's wait ended the job as failed; with the patient wait of a rank between stages,
// the two would now wait for each other for ever: the test times out).
class MpiStopTest : public MpiTest {
 protected:
  // Two arms whose policy (glitch_policy) requests a stop on rank 1 at its update `at` (from 1).
  void RunWithStopAt(int at) {
    const fs::path pipeline = Write("stop.yaml", PendulumPipeline(R"(    plugin: glitch_policy
    params: {fault: stop, rank: 1, after: )" + std::to_string(at - 1) + ", count: 1}",
                                                                  20));
    const Result r = Run(2, pipeline, dir_ / "run", std::string("--plugin-path ") + MIMIC_TEST_GOOD_DIR);
    EXPECT_EQ(r.status, 130) << r.output;
    EXPECT_THAT(r.output, Not(HasSubstr("waited for the others")));
    const nlohmann::json s = Summary(dir_ / "run");
    EXPECT_EQ(s.at("status"), "stopped") << s.dump(1);
    EXPECT_EQ(s.at("stages").at(0).at("status"), "stopped");
    progress_ = nlohmann::json::parse(ReadAll(dir_ / "run" / "01_train_policy" / "policy" / "progress.json"));
    table_ = Cells(dir_ / "run" / "01_train_policy" / "metrics.csv");
  }
  // Row `row`'s evaluation (0: the header), "" when it has none.
  std::string Evaluation(size_t row) const {
    const size_t eval = size_t(std::find(table_[0].begin(), table_[0].end(), "eval_return") - table_[0].begin());
    return eval < table_.at(row).size() ? table_[row][eval] : "";
  }
  nlohmann::json progress_;
  std::vector<std::vector<std::string>> table_;
};

// The stop at update 251, the 51st of round 2: the ranks agree on a stop every 50 updates, so
// round 2 ends at its 100th, uncounted; the checkpoint is round 1's.
TEST_F(MpiStopTest, AStopOneRankSeesDuringTheUpdatesStopsBothWithinFiftyUpdates) {
  RunWithStopAt(251);
  ASSERT_EQ(table_.size(), 1u + 1) << "the header and round 1";
  EXPECT_NE(Evaluation(1), "");
  EXPECT_EQ(progress_.at("episode"), 2);
}

// The stop at update 391, the 191st of round 2, after its last agreement: round 2 ends whole, but
// its evaluation ran with rank 1's stop pending (rank 1 ran none of its share): dropped on both
// ranks (its cells empty; the best policy is still round 1's). Round 2 is checkpointed, and round
// 3's first agreement stops both.
TEST_F(MpiStopTest, AStopOneRankSeesAfterTheLastAgreementDropsTheEvaluationItCutShort) {
  RunWithStopAt(391);
  ASSERT_EQ(table_.size(), 1u + 2) << "the header and rounds 1 and 2";
  EXPECT_NE(Evaluation(1), "") << "round 1's evaluation is a real one";
  EXPECT_EQ(Evaluation(2), "") << "round 2's was cut short";
  EXPECT_EQ(progress_.at("episode"), 4);
  EXPECT_EQ(progress_.at("best_episode"), 2);
}

}  // namespace
}  // namespace mimic::test
