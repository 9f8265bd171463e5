// Issue 19 through the `mimic` executable: an arm whose simulation diverges fails the run (exit
// status 1, summary.json "failed"); `mimic check` names every missing file of a URDF at the
// parameter's line and column without building; `exercise` logs every joint and swings each
// toward the side with room.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "shell.h"

namespace {

using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

const std::string kUrdf = std::string(MIMIC_SOURCE_DIR) + "/tests/data/urdf/";

using mimic::test::Result;

Result Mimic(const std::string& args) { return mimic::test::Shell(std::string(MIMIC_EXE) + " " + args + " 2>&1"); }

// A fresh folder with `yaml` written to p.yaml in it.
fs::path Pipeline(const std::string& yaml) {
  const fs::path d = fs::temp_directory_path() /
                     ("mimic_urdf_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
                      std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  std::ofstream(d / "p.yaml") << yaml;
  return d;
}

nlohmann::json Summary(const fs::path& run) {
  std::ifstream in(run / "summary.json");
  return nlohmann::json::parse(in);
}

TEST(UrdfCli, ADivergingSimulationFailsTheRunNamingTheJointAndTheTime) {
  const fs::path d = Pipeline(
      "name: runaway\nseed: 1\ncomponents:\n  arm:\n    interface: robot\n    plugin: bullet_arm\n"
      "    params: {urdf: " + kUrdf + "runaway.urdf, command: effort, button: false}\n"
      "stages:\n  - stage: exercise\n    params: {robot: arm, seconds_per_joint: 0.5}\n");
  const Result r = Mimic("run " + (d / "p.yaml").string() + " --run-dir " + (d / "run").string() + " -q");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("runaway.urdf diverged at t = 0.200 s: joint 'spin' moves at 100.0 rad/s, at Bullet's velocity cap (100) for 5 control periods"));
  const nlohmann::json s = Summary(d / "run");
  EXPECT_EQ(s["status"], "failed");
  EXPECT_EQ(s["stages"][0]["status"], "failed");
  EXPECT_THAT(s["error"].get<std::string>(), HasSubstr("joint 'spin'"));
  fs::remove_all(d);
}

// The default view is the default arm's. A camera that does not see the end effector where the
// arm starts says so when it is built (`check --build`, `run`), with a view that frames the arm;
// that view sees it.
TEST(UrdfCli, ACameraThatDoesNotSeeTheToolSaysSoAndGivesAViewThatDoes) {
  const auto pipeline = [](const std::string& view) {
    return "name: view\ncomponents:\n  arm:\n    interface: robot\n    plugin: bullet_arm\n"
           "    params: {urdf: " + kUrdf + "two_fingers.urdf, button: false, initial: [0.6, 0, 0]}\n"
           "  camera: {interface: camera, plugin: sim_camera, params: {scene: arm, " + view + "}}\n"
           "stages:\n  - stage: preview\n    params: {camera: camera, frames: 1}\n";
  };
  // Looking at a point 2 m above the table, from far to one side.
  const fs::path d = Pipeline(pipeline("eye: [3.0, 2.0, 2.5], target: [0.0, 2.0, 2.0]"));
  Result r = Mimic("check --build " + (d / "p.yaml").string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("camera 'camera': the end effector of 'arm' (link 'hand'"));
  const std::smatch m = [&] {
    std::smatch out;
    std::regex_search(r.output, out, std::regex(R"(give (eye: \[[^\]]*\], target: \[[^\]]*\]))"));
    return out;
  }();
  ASSERT_EQ(m.size(), 2u) << r.output;
  std::ofstream(d / "p.yaml") << pipeline(m[1].str());
  r = Mimic("run " + (d / "p.yaml").string() + " --run-dir " + (d / "run").string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, Not(HasSubstr("where the arm starts")));
  // The frame's robot label: the tool in the image (truth_u, truth_v: columns 8 and 9).
  std::ifstream csv(d / "run" / "01_preview" / "estimates.csv");
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  std::vector<std::string> cells;
  for (std::stringstream ss(row); std::getline(ss, cells.emplace_back(), ',');) {}
  ASSERT_GE(cells.size(), 9u) << row;
  EXPECT_EQ(cells[6], "robot") << row;
  EXPECT_GT(std::stod(cells[7]), 0.1) << row;
  EXPECT_LT(std::stod(cells[7]), 0.9) << row;
  EXPECT_GT(std::stod(cells[8]), 0.1) << row;
  EXPECT_LT(std::stod(cells[8]), 0.9) << row;
  fs::remove_all(d);
}

TEST(UrdfCli, CheckNamesEveryMissingFileAtTheParameterWithoutBuilding) {
  const fs::path d = Pipeline(
      "name: missing\ncomponents:\n  arm:\n    interface: robot\n    plugin: bullet_arm\n    params:\n"
      "      urdf: " + kUrdf + "many_missing.urdf\n      package_dirs: [" + kUrdf + "ros_ws]\n"
      "stages:\n  - stage: exercise\n    params: {robot: arm}\n");
  const Result r = Mimic("check " + (d / "p.yaml").string());
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("p.yaml:7:13: error: component 'arm' (bullet_arm): parameter 'urdf': URDF "));
  EXPECT_THAT(r.output, HasSubstr("4 files named by it are missing or unreadable"));
  for (const char* uri : {"'meshes/gone.stl'", "'package://nowhere_description/meshes/base.stl'",
                          "'package://ur5_fixture_description/meshes/visual/nope.stl'", "'file:///nonexistent/mimic/abs.stl'"}) {
    EXPECT_THAT(r.output, HasSubstr(uri));
  }
  // The same pipeline with every file present passes the check.
  const fs::path ok = Pipeline(
      "name: present\ncomponents:\n  arm:\n    interface: robot\n    plugin: bullet_arm\n    params:\n"
      "      urdf: " + kUrdf + "ur5_like.urdf\n      package_dirs: [" + kUrdf + "ros_ws]\n"
      "stages:\n  - stage: exercise\n    params: {robot: arm}\n");
  const Result good = Mimic("check " + (ok / "p.yaml").string());
  EXPECT_EQ(good.status, 0) << good.output;
  fs::remove_all(d);
  fs::remove_all(ok);
}

// Package folders relative to the pipeline file are the pipeline's, for `mimic check` as for the
// build: the ros_ws fixture copied beside p.yaml and named relatively is found, and a relative
// folder that does not exist there is reported at the parameter, naming the folder searched.
TEST(UrdfCli, RelativePackageFoldersAreThePipelinesForCheckToo) {
  const std::string arm = "name: rel\ncomponents:\n  arm:\n    interface: robot\n    plugin: bullet_arm\n    params:\n"
                          "      urdf: " + kUrdf + "ur5_like.urdf\n";
  const fs::path d = Pipeline(arm + "      package_dirs: [ws]\nstages:\n  - stage: exercise\n    params: {robot: arm}\n");
  fs::copy(kUrdf + "ros_ws", d / "ws", fs::copy_options::recursive);
  const Result good = Mimic("check " + (d / "p.yaml").string());
  EXPECT_EQ(good.status, 0) << good.output;
  const fs::path bad = Pipeline(arm + "      package_dirs: [nowhere]\nstages:\n  - stage: exercise\n    params: {robot: arm}\n");
  const Result r = Mimic("check " + (bad / "p.yaml").string());
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("p.yaml:7:13: error: component 'arm' (bullet_arm): parameter 'urdf'"));
  EXPECT_THAT(r.output, HasSubstr((bad / "nowhere").string()));
  fs::remove_all(d);
  fs::remove_all(bad);
}

// `mimic inspect PIPELINE` builds the components and shows each robot's joints with their limits
// and efforts, saying which effort is a default because the URDF gives none (issue 19, item 3).
TEST(UrdfCli, InspectAPipelineShowsEveryJointsEffortAndWhereItCameFrom) {
  const fs::path d = Pipeline(
      "name: heavy\ncomponents:\n  arm:\n    interface: robot\n    plugin: bullet_arm\n"
      "    params: {urdf: " + kUrdf + "heavy_arm.urdf, table: false, button: false}\n"
      "stages:\n  - stage: exercise\n    params: {robot: arm}\n");
  const Result r = Mimic("inspect " + (d / "p.yaml").string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("arm  (robot, bullet_arm)"));
  EXPECT_THAT(r.output, HasSubstr("max effort"));
  EXPECT_THAT(r.output, HasSubstr("effort: a default, the URDF gives none"));
  const Result j = Mimic("inspect --json " + (d / "p.yaml").string());
  ASSERT_EQ(j.status, 0) << j.output;
  const nlohmann::json built = nlohmann::json::parse(j.output.substr(j.output.find("[\n")));
  ASSERT_EQ(built.size(), 1u);
  int defaults = 0;
  for (const auto& joint : built[0]["joints"]) {
    EXPECT_GT(joint["max_effort"].get<double>(), 0.0) << joint.dump();
    defaults += joint.contains("note");
  }
  EXPECT_GT(defaults, 0) << j.output;
  // A pipeline whose arm cannot be built: the file, the parameter and the reason, exit status 2.
  std::ofstream(d / "bad.yaml") << "name: bad\ncomponents:\n  arm:\n    interface: robot\n    plugin: bullet_arm\n"
                                   "    params: {urdf: " + kUrdf + "mass_nan.urdf}\n"
                                   "stages:\n  - stage: exercise\n    params: {robot: arm}\n";
  const Result bad = Mimic("inspect " + (d / "bad.yaml").string());
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_THAT(bad.output, HasSubstr("bad.yaml:6:20: error: component 'arm' (bullet_arm): parameter 'urdf'"));
  EXPECT_THAT(bad.output, HasSubstr("link 'bad_link'"));
  fs::remove_all(d);
}

TEST(UrdfCli, ExerciseLogsEveryJointAndSwingsTowardTheRoom) {
  const fs::path d = Pipeline(
      "name: limits\nseed: 1\ncomponents:\n  arm:\n    interface: robot\n    plugin: bullet_arm\n"
      "    params: {urdf: " + kUrdf + "limits_bot.urdf}\n"
      "  ur5:\n    interface: robot\n    plugin: bullet_arm\n"
      "    params: {urdf: " + kUrdf + "ur5_like.urdf, package_dirs: [" + kUrdf + "ros_ws]}\n"
      "stages:\n  - stage: exercise\n    params: {robot: arm}\n  - stage: exercise\n    params: {robot: ur5}\n");
  const Result r = Mimic("run " + (d / "p.yaml").string() + " --run-dir " + (d / "run").string() + " -q");
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream csv(d / "run/01_exercise/joints.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "t,joint,command,target,position,velocity,q_yaw,q_down_only");
  // down_only starts at its upper limit (0): it swings down, and tracks.
  double lowest = 0.0, highest = -1.0;
  for (std::string line; std::getline(csv, line);) {
    std::stringstream row(line);
    std::string t, joint, command, target, position;
    std::getline(row, t, ',');
    std::getline(row, joint, ',');
    std::getline(row, command, ',');
    std::getline(row, target, ',');
    std::getline(row, position, ',');
    if (joint != "down_only") continue;
    lowest = std::min(lowest, std::stod(position));
    highest = std::max(highest, std::stod(position));
  }
  EXPECT_LT(lowest, -0.14);
  EXPECT_LT(highest, 0.002);
  const nlohmann::json s = Summary(d / "run");
  EXPECT_LT(s["stages"][0]["metrics"]["error_rad_down_only"].get<double>(), 0.005);
  // The UR5-like arm in the default world: every joint swings, none leaves its limits.
  const nlohmann::json& ur5 = s["stages"][1]["metrics"];
  EXPECT_EQ(ur5.size(), 12u) << ur5.dump();  // error and lag per joint, no limit_excess_*
  for (const auto& [key, value] : ur5.items()) EXPECT_THAT(key, Not(HasSubstr("limit_excess"))) << value;
  fs::remove_all(d);
}

}  // namespace
