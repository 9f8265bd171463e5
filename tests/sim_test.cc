// The simulated world: URDF import, physics, the button, determinism, rendering and labels.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include <opencv2/imgproc.hpp>

#include "bullet_arm.h"
#include "human_demo.h"
#include "robot_model.h"
#include "scene_fit.h"
#include "sim_camera.h"

namespace mimic::sim {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

const fs::path kData = fs::path(MIMIC_SOURCE_DIR) / "tests/data/urdf";
const fs::path kArm = fs::path(MIMIC_SOURCE_DIR) / "configs/urdf/mimic_arm.urdf";

std::vector<std::string> Words(std::initializer_list<const char*> words) {
  return std::vector<std::string>(words.begin(), words.end());
}

Params Defaults(const ParamSchema& schema, const std::map<std::string, ParamValue>& set) {
  return schema.Defaults({set.begin(), set.end()});
}

std::map<std::string, Component*> g_components;

ComponentContext Context(const std::string& name, Params p, uint64_t seed = 1) {
  return ComponentContext(name, "test", std::move(p), seed, MIMIC_SOURCE_DIR,
                          [](const std::string& n) { return g_components.count(n) ? g_components[n] : nullptr; });
}

std::unique_ptr<BulletArm> MakeArm(const fs::path& urdf, std::map<std::string, ParamValue> set = {},
                                   uint64_t seed = 1) {
  set["urdf"] = urdf.string();
  return std::make_unique<BulletArm>(Context("arm", Defaults(BulletArm::Schema(), set), seed));
}

std::string UrdfError(const std::string& file, std::vector<fs::path> packages = {}) {
  try {
    LoadUrdf(kData / file, packages);
  } catch (const Error& e) {
    return e.what();
  }
  return "(loaded)";
}

TEST(Urdf, EveryJointTypeAndMeshesLoad) {
  const RobotModel m = LoadUrdf(kData / "all_joints.urdf", {kData / "pkg"});
  ASSERT_EQ(m.joints.size(), 4u);
  EXPECT_EQ(m.joints[0].kind, JointKind::kRevolute);
  EXPECT_EQ(m.joints[1].kind, JointKind::kContinuous);
  EXPECT_EQ(m.joints[2].kind, JointKind::kPrismatic);
  EXPECT_EQ(m.joints[3].kind, JointKind::kFixed);
  EXPECT_DOUBLE_EQ(m.joints[0].lower, -1.0);
  EXPECT_DOUBLE_EQ(m.joints[2].upper, 0.05);
  EXPECT_DOUBLE_EQ(m.joints[2].max_velocity, 0.2);
  const LinkModel& l2 = m.links[m.FindLink("l2")];
  ASSERT_EQ(l2.collisions.size(), 1u);
  EXPECT_EQ(l2.collisions[0].shape.kind, Shape::Kind::kMesh);
  EXPECT_EQ(l2.collisions[0].shape.mesh->indices.size(), 12u);  // 4 triangles
  const LinkModel& l1 = m.links[m.FindLink("l1")];
  ASSERT_EQ(l1.visuals.size(), 1u);
  EXPECT_EQ(l1.visuals[0].shape.mesh->indices.size(), 12u);  // the OBJ
  // package:// resolved, scale 2 applied: the wedge's far corner is at 0.08 m.
  const Mesh& scaled = *m.links[m.FindLink("l3")].visuals[0].shape.mesh;
  float top = 0;
  for (const auto& p : scaled.positions) top = std::max(top, p.z());
  EXPECT_NEAR(top, 0.08f, 1e-6f);
  EXPECT_EQ(m.MovableJoints().size(), 3u);
}

TEST(Urdf, BadFilesGetClearErrors) {
  EXPECT_THAT(UrdfError("missing_mesh.urdf"),
              HasSubstr("missing_mesh.urdf: link 'base' collision 0: mesh file 'meshes/nope.stl' not found"));
  const std::string limits = UrdfError("missing_limits.urdf");
  EXPECT_THAT(limits, HasSubstr("missing_limits.urdf"));
  EXPECT_THAT(limits, HasSubstr("elbow"));
  EXPECT_THAT(limits, HasSubstr("limits"));
  const std::string malformed = UrdfError("malformed.urdf");
  EXPECT_THAT(malformed, HasSubstr("malformed.urdf: "));
  EXPECT_THAT(malformed, Not(HasSubstr("(loaded)")));
  EXPECT_THAT(UrdfError("unknown_link.urdf"), HasSubstr("ghost"));
  EXPECT_THAT(UrdfError("all_joints.urdf"), HasSubstr("package 'fixture_pkg' is not in any package folder"));
  EXPECT_THAT(UrdfError("nonexistent.urdf"), HasSubstr(": does not exist"));
}

TEST(Urdf, DefaultArmHasSixJointsAndATool) {
  auto arm = MakeArm(kArm);
  EXPECT_EQ(arm->Info().joints.size(), 6u);
  EXPECT_EQ(arm->Info().end_effector, "tool");
}

TEST(Urdf, JointsAndEndEffectorByName) {
  auto arm = MakeArm(kData / "all_joints.urdf",
                     {{"joints", std::vector<std::string>{"slide", "yaw"}},
                      {"end_effector", std::string("l2")},
                      {"package_dirs", std::vector<std::string>{(kData / "pkg").string()}}});
  ASSERT_EQ(arm->Info().joints.size(), 2u);
  EXPECT_EQ(arm->Info().joints[0].name, "slide");
  EXPECT_EQ(arm->Info().joints[0].type, JointType::kPrismatic);
  EXPECT_EQ(arm->Info().end_effector, "l2");
  try {
    MakeArm(kArm, {{"joints", std::vector<std::string>{"elbw"}}});
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("names 'elbw'"));
    EXPECT_THAT(e.what(), HasSubstr("elbow"));
  }
}

void Hold(BulletArm& arm, const std::vector<double>& command, int steps) {
  for (int i = 0; i < steps; ++i) ASSERT_TRUE(arm.Apply(command).ok());
}

TEST(Physics, AVelocityCommandIsTracked) {
  auto arm = MakeArm(kArm, {{"initial", std::vector<double>{0, 0.4, 0.8, 0, 0.5, 0}}});
  // 0.5 of 1.5 rad/s on the shoulder yaw for one second.
  Hold(*arm, {0.5, 0, 0, 0, 0, 0}, 30);
  EXPECT_NEAR(arm->State().position[0], 0.75, 0.03);
  EXPECT_NEAR(arm->State().velocity[0], 0.75, 0.05);
  // The other joints held their place against gravity.
  EXPECT_NEAR(arm->State().position[1], 0.4, 0.01);
  EXPECT_NEAR(arm->State().position[2], 0.8, 0.01);
}

TEST(Physics, EveryJointOfTheDefaultArmFollowsItsCommand) {
  for (int j = 0; j < 6; ++j) {
    auto arm = MakeArm(kArm, {{"initial", std::vector<double>{0, 0.4, 0.8, 0, 0.5, 0}}});
    const double start = arm->State().position[j];
    std::vector<double> command(6, 0.0);
    command[j] = -0.4;
    Hold(*arm, command, 15);  // 0.5 s
    const double expected = -0.4 * arm->Info().joints[j].max_velocity * 0.5;
    EXPECT_NEAR(arm->State().position[j] - start, expected, 0.02) << "joint " << j;
  }
}

TEST(Physics, PositionLimitsHold) {
  auto arm = MakeArm(kData / "all_joints.urdf", {{"package_dirs", std::vector<std::string>{(kData / "pkg").string()}}});
  Hold(*arm, {1.0, 1.0, 1.0}, 90);  // 3 s: far past every limit
  const JointState s = arm->State();
  EXPECT_LE(s.position[0], 1.0 + 0.01);    // revolute
  EXPECT_GT(s.position[1], 5.0);           // continuous: no limit
  EXPECT_LE(s.position[2], 0.05 + 0.002);  // prismatic
}

TEST(Physics, TheButtonPressesWhenPushed) {
  auto arm = MakeArm(kData / "pusher.urdf");
  EXPECT_FALSE(arm->Task().success);
  bool event = false;
  for (int i = 0; i < 45 && !arm->Task().success; ++i) {
    ASSERT_TRUE(arm->Apply({-1.0}).ok());
    for (const std::string& e : arm->Task().events) event |= e == "button_pressed";
  }
  EXPECT_TRUE(arm->Task().success);
  EXPECT_TRUE(event);
  EXPECT_GT(arm->Task().values.at("button_travel_m"), 0.6 * 0.012 - 1e-9);
}

TEST(Physics, TheButtonDoesNotPressWhenNotPushed) {
  auto arm = MakeArm(kData / "pusher.urdf");
  Hold(*arm, {-0.6}, 15);  // 3 cm down: still above the cap
  Hold(*arm, {0.0}, 30);
  EXPECT_FALSE(arm->Task().success);
  EXPECT_LT(arm->Task().values.at("button_travel_m"), 1e-4);
}

// configs/push_button.yaml's arm: two joints controlled, the others held where `hold` says, the
// tool point on the palm face. Pitched down at yaw 0 it presses the button: the button lies on
// the surface the tool sweeps.
TEST(Physics, TheTwoJointArmOfPushButtonPressesTheButtonWhenPitchedDown) {
  auto arm = MakeArm(kArm, {{"joints", std::vector<std::string>{"shoulder_yaw", "shoulder_pitch"}},
                            {"hold", std::vector<double>{1.87, 0.0, 0.70, 0.0}},
                            {"tool_offset", std::vector<double>{0.0, 0.0, 0.01}},
                            {"initial", std::vector<double>{0.0, 0.2}}});
  ASSERT_EQ(arm->Info().joints.size(), 2u);
  const Eigen::Vector3d start = arm->EndEffectorPosition();
  Hold(*arm, {0.0, 0.0}, 20);  // gravity does not move the held joints
  EXPECT_LT((arm->EndEffectorPosition() - start).norm(), 2e-3);
  for (int i = 0; i < 120 && !arm->Task().success; ++i) ASSERT_TRUE(arm->Apply({0.0, 0.15}).ok());
  EXPECT_TRUE(arm->Task().success);
  const Eigen::Vector3d tool = arm->EndEffectorPosition();
  EXPECT_NEAR(tool.x(), 0.25, 0.02);  // on the button
  EXPECT_NEAR(tool.y(), 0.0, 1e-3);
  EXPECT_LT(tool.z(), 0.035);  // below the cap's top at rest
}

TEST(Physics, ToolOffsetAndHoldAreCheckedAndApplied) {
  const std::vector<std::string> two = {"shoulder_yaw", "shoulder_pitch"};
  auto plain = MakeArm(kArm, {{"joints", two}, {"hold", std::vector<double>{1.0, 0.0, 0.5, 0.0}}});
  auto offset = MakeArm(kArm, {{"joints", two}, {"hold", std::vector<double>{1.0, 0.0, 0.5, 0.0}},
                               {"tool_offset", std::vector<double>{0.0, 0.0, 0.05}}});
  EXPECT_NEAR((offset->EndEffectorPosition() - plain->EndEffectorPosition()).norm(), 0.05, 1e-9);
  auto straight = MakeArm(kArm, {{"joints", two}});
  EXPECT_GT((straight->EndEffectorPosition() - plain->EndEffectorPosition()).norm(), 0.05);  // the hold bent it
  auto error = [&](std::map<std::string, ParamValue> set) {
    try {
      MakeArm(kArm, std::move(set));
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(built)");
  };
  EXPECT_THAT(error({{"joints", two}, {"hold", std::vector<double>{1.0}}}),
              HasSubstr("parameter 'hold' has 1 values for the 4 joints that are not controlled (elbow, wrist_roll, wrist_pitch, tool_roll)"));
  EXPECT_THAT(error({{"joints", two}, {"hold", std::vector<double>{9.0, 0.0, 0.0, 0.0}}}),
              HasSubstr("parameter 'hold': 9.000000 for joint 'elbow' is outside its limits [-2.500000, 2.500000]"));
}

TEST(Physics, TheSameSeedAndCommandsGiveTheSameTrajectoryBitForBit) {
  auto run = [](uint64_t seed) {
    auto arm = MakeArm(kArm, {{"init_noise", 0.3}}, seed);
    std::mt19937_64 rng(99);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<double> trace;
    for (int i = 0; i < 60; ++i) {
      std::vector<double> c(6);
      for (double& x : c) x = u(rng);
      EXPECT_TRUE(arm->Apply(c).ok());
      for (double q : arm->State().position) trace.push_back(q);
    }
    return trace;
  };
  const auto a = run(5), b = run(5), c = run(6);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double)));
  EXPECT_NE(a, c);
}

TEST(Physics, ResetRestoresTheSameStart) {
  auto arm = MakeArm(kArm, {{"init_noise", 0.2}}, 3);
  arm->Reset(11);
  const auto start = arm->State().position;
  Hold(*arm, {1, 1, 1, 1, 1, 1}, 10);
  arm->Reset(11);
  EXPECT_EQ(arm->State().position, start);
}

TEST(Physics, BadCommandsAreRefusedNotApplied) {
  auto arm = MakeArm(kArm);
  EXPECT_FALSE(arm->Apply({0, 0, 0}).ok());
  EXPECT_THAT(arm->Apply({0, 0, 1.5, 0, 0, 0}).message(), HasSubstr("elbow"));
  EXPECT_FALSE(arm->Apply({0, NAN, 0, 0, 0, 0}).ok());
}

std::unique_ptr<SimCamera> MakeCamera(BulletArm& arm, std::map<std::string, ParamValue> set) {
  g_components["arm"] = &arm;
  set["scene"] = std::string("arm");
  return std::make_unique<SimCamera>(Context("cam", Defaults(SimCamera::Schema(), set)));
}

// Centroid (pixel centres at +0.5) of the orange pixels, normalised.
bool OrangeCentroid(const cv::Mat& bgr, ImagePoint& out) {
  double su = 0, sv = 0, n = 0;
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      const double b = p[0], g = p[1], r = p[2];
      if (r > 40 && g > 0.3 * r && g < 0.7 * r && b < 0.2 * r) {  // lit and shaded sides
        su += x + 0.5;
        sv += y + 0.5;
        ++n;
      }
    }
  }
  if (n < 5) return false;
  out = {su / n / bgr.cols, sv / n / bgr.rows};
  return true;
}

TEST(Render, TheEndEffectorIsDrawnWhereItsProjectionSays) {
  auto arm = MakeArm(kData / "sphere_bot.urdf", {{"table", false}, {"button", false}, {"gravity", 0.0}});
  auto cam = MakeCamera(*arm, {{"width", int64_t{320}}, {"height", int64_t{240}}, {"msaa", int64_t{0}}});
  const std::vector<std::vector<double>> moves = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 1}, {-1, -1, -1}};
  for (const auto& m : moves) {
    Hold(*arm, m, 10);
    Frame f;
    ASSERT_TRUE(cam->Grab(f).ok());
    ASSERT_EQ(f.image.cols, 320);
    ASSERT_EQ(f.image.rows, 240);
    const Label* label = f.Find(LabelKind::kRobot);
    ASSERT_NE(label, nullptr);
    ASSERT_TRUE(label->visible);
    ImagePoint seen;
    ASSERT_TRUE(OrangeCentroid(f.image, seen));
    EXPECT_NEAR(seen.u * 320, label->point.u * 320, 1.0);
    EXPECT_NEAR(seen.v * 240, label->point.v * 240, 1.0);
  }
}

TEST(Render, AnOccludedEndEffectorIsNotVisible) {
  auto arm = MakeArm(kData / "occluded_bot.urdf", {{"table", false}, {"button", false}, {"gravity", 0.0}});
  auto cam = MakeCamera(*arm, {{"width", int64_t{160}}, {"height", int64_t{120}}});
  Frame f;
  ASSERT_TRUE(cam->Grab(f).ok());
  ImagePoint seen;
  EXPECT_FALSE(OrangeCentroid(f.image, seen));  // the wall hides it...
  EXPECT_FALSE(f.labels.at(0).visible);        // ... and the label says so
  auto open = MakeArm(kData / "sphere_bot.urdf", {{"table", false}, {"button", false}, {"gravity", 0.0}});
  auto cam2 = MakeCamera(*open, {{"width", int64_t{160}}, {"height", int64_t{120}}, {"msaa", int64_t{4}}});
  ASSERT_TRUE(cam2->Grab(f).ok());
  EXPECT_TRUE(f.labels.at(0).visible);  // the same point without the wall, with MSAA
}

TEST(Render, TheDefaultSceneShowsArmTableAndButton) {
  auto arm = MakeArm(kArm, {{"initial", std::vector<double>{0, 0.5, 1.2, 0, 0.9, 0}}});
  auto cam = MakeCamera(*arm, {});
  Frame f;
  ASSERT_TRUE(cam->Grab(f).ok());
  EXPECT_EQ(f.image.cols, 64);
  EXPECT_TRUE(f.labels.at(0).visible);  // the tool point is in view at this pose
  cv::Scalar mean = cv::mean(f.image);
  EXPECT_GT(mean[0] + mean[1] + mean[2], 100);  // lit, not black
  Frame again;
  ASSERT_TRUE(cam->Grab(again).ok());
  EXPECT_EQ(cv::norm(f.image, again.image, cv::NORM_INF), 0.0);  // nothing moved: same pixels
}

// More MSAA samples than the OpenGL driver has: an error that names the parameter and the limit,
// not "the framebuffer is incomplete".
TEST(Render, TooManyMsaaSamplesNamesTheDriversLimit) {
  auto arm = MakeArm(kArm, {});
  try {
    MakeCamera(*arm, {{"msaa", int64_t{16}}});
    GTEST_SKIP() << "this OpenGL driver takes 16 samples";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("parameter 'msaa' is 16"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("at most"));
  }
}

TEST(Render, SimCameraNeedsABulletArm) {
  Params p = Defaults(SimCamera::Schema(), {{"scene", std::string("missing")}});
  EXPECT_THROW(SimCamera(Context("cam", p)), Error);
}

std::unique_ptr<HumanDemo> MakeHuman(std::map<std::string, ParamValue> set, uint64_t seed = 1) {
  return std::make_unique<HumanDemo>(Context("human", Defaults(HumanDemo::Schema(), set), seed));
}

TEST(HumanDemo, TheScriptedDemoEndsOnItsLastWaypoint) {
  auto human = MakeHuman({{"duration", 2.0}, {"fps", 10.0}});
  Frame f;
  int frames = 0;
  ImagePoint first, last;
  while (human->Grab(f).ok()) {
    const Label* l = f.Find(LabelKind::kHand);
    ASSERT_NE(l, nullptr);
    EXPECT_TRUE(l->visible) << "frame " << f.index;
    if (frames == 0) first = l->point;
    last = l->point;
    ++frames;
  }
  EXPECT_EQ(frames, 21);
  EXPECT_LT(first.u, 0.5);  // starts on the left...
  EXPECT_LT(first.v, 0.4);  // ... high up
  EXPECT_EQ(human->Grab(f).code(), Status::Code::kEndOfStream);
  // The last waypoint is the button's top.
  View view;
  ImagePoint button;
  ASSERT_TRUE(view.Project({0.25, 0.0, 0.045}, button));
  EXPECT_NEAR(last.u, button.u, 0.02);
  EXPECT_NEAR(last.v, button.v, 0.02);
}

TEST(HumanDemo, HoldKeepsTheHandAtTheLastWaypoint) {
  auto human = MakeHuman({{"duration", 1.0}, {"hold", 0.5}, {"fps", 10.0}, {"tremor", 0.0}});
  Frame f;
  std::vector<ImagePoint> points;
  while (human->Grab(f).ok()) points.push_back(f.Find(LabelKind::kHand)->point);
  ASSERT_EQ(points.size(), 16u);  // 1.5 s at 10 Hz, both ends
  for (size_t i = 11; i < points.size(); ++i) {
    EXPECT_DOUBLE_EQ(points[i].u, points[10].u) << i;
    EXPECT_DOUBLE_EQ(points[i].v, points[10].v) << i;
  }
  EXPECT_GT(std::hypot(points[10].u - points[5].u, points[10].v - points[5].v), 0.05);  // it did move before
}

TEST(HumanDemo, SeedsGiveRepeatableButDifferentHands) {
  auto grab = [](uint64_t seed) {
    auto human = MakeHuman({{"mode", std::string("random")}}, seed);
    Frame f;
    EXPECT_TRUE(human->Grab(f).ok());
    return f.image.clone();
  };
  const cv::Mat a = grab(1), b = grab(1), c = grab(2);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace mimic::sim

namespace mimic::sim {
namespace {
// ---- Issue 19: any arm's URDF, stable by default and honest when it is not.

const fs::path kWs = kData / "ros_ws";

std::string ArmError(const fs::path& urdf, std::map<std::string, ParamValue> set = {}) {
  try {
    MakeArm(urdf, std::move(set));
  } catch (const Error& e) {
    return e.what();
  }
  return "(built)";
}

// Zero command for `seconds`; the largest |q - q0| over the controlled joints. Every step must
// be ok (the simulation did not diverge).
double DriftUnderZeroCommand(BulletArm& arm, double seconds) {
  const std::vector<double> start = arm.State().position;
  const int steps = static_cast<int>(std::lround(seconds / arm.Info().control_period_s));
  double drift = 0.0;
  for (int i = 0; i < steps; ++i) {
    const Status status = arm.Apply(std::vector<double>(start.size(), 0.0));
    EXPECT_TRUE(status.ok()) << status.message();
    if (!status.ok()) return 1e9;
    const JointState s = arm.State();
    for (size_t j = 0; j < start.size(); ++j) drift = std::max(drift, std::fabs(s.position[j] - start[j]));
  }
  return drift;
}

// Item 4: packages by the <name> of their package.xml, found recursively; the explicit map.
TEST(Packages, APackageIsFoundByItsPackageXmlNameNotItsFolder) {
  const RobotModel ur = LoadUrdf(kData / "ur5_like.urdf", {kWs});  // two folders down, other name
  ASSERT_EQ(ur.links.size(), 7u);
  EXPECT_THAT(ur.links[1].visuals.at(0).shape.mesh_file,
              HasSubstr("universal_robot/ur_description_fixture/meshes/visual/shoulder_link.stl"));
  const RobotModel drake = LoadUrdf(kData / "drake_like.urdf", {kWs});  // package://drake/
  EXPECT_THAT(drake.links[1].collisions.at(0).shape.mesh_file, HasSubstr("share/drake_models/meshes/link.stl"));
  PackagePaths map;
  map.packages["drake"] = kWs / "share/drake_models";
  EXPECT_NO_THROW(LoadUrdf(kData / "drake_like.urdf", map));
  // Through the component: packages as a map {name: folder} (the host resolves relative folders:
  // Pipeline.PathListsAndMapsAreResolvedCheckedAndRoundTrip).
  EXPECT_NO_THROW(MakeArm(kData / "drake_like.urdf", {{"packages", StringMap{{"drake", (kWs / "share/drake_models").string()}}}}));
  EXPECT_THAT(ArmError(kData / "drake_like.urdf", {{"packages", StringMap{{"drake", (kWs / "nowhere").string()}}}}),
              HasSubstr("drake"));
}

// Item 4: every missing file in one error, each with its URI, the paths tried and the cause.
TEST(Packages, EveryMissingFileIsReportedInOneErrorWithItsCause) {
  const std::string e = UrdfError("many_missing.urdf", {kWs});
  EXPECT_THAT(e, HasSubstr("4 files named by it are missing or unreadable"));
  EXPECT_THAT(e, HasSubstr("link 'base' visual 0: mesh file 'meshes/gone.stl' not found (tried " +
                           (kData / "meshes/gone.stl").string() + ")"));
  EXPECT_THAT(e, HasSubstr("link 'base' collision 0: mesh 'package://nowhere_description/meshes/base.stl' not found: "
                           "package 'nowhere_description' is not in the package folders"));
  EXPECT_THAT(e, HasSubstr("searched recursively under " + kWs.string()));
  EXPECT_THAT(e, HasSubstr("link 'l1' visual 0: mesh 'package://ur5_fixture_description/meshes/visual/nope.stl' not found: "
                           "package 'ur5_fixture_description' is at " + (kWs / "src/universal_robot/ur_description_fixture").string() +
                           " (found by its package.xml), but the file is missing there (tried "));
  EXPECT_THAT(e, HasSubstr("link 'l1' collision 0: mesh file 'file:///nonexistent/mimic/abs.stl' not found (tried /nonexistent/mimic/abs.stl)"));
}

// Item 8: the same, before anything is built (what `mimic check` reports).
TEST(Packages, PreflightFindsEveryMissingFileWithoutBuilding) {
  const auto problems = [](const fs::path& urdf, std::map<std::string, ParamValue> set) {
    set["urdf"] = urdf.string();
    return BulletArm::Preflight(Defaults(BulletArm::Schema(), set));
  };
  const auto many = problems(kData / "many_missing.urdf", {{"package_dirs", Words({kWs.c_str()})}});
  ASSERT_EQ(many.size(), 1u);
  EXPECT_EQ(many[0].param, "urdf");
  EXPECT_THAT(many[0].message, HasSubstr("many_missing.urdf: 4 files named by it are missing or unreadable:\n  link "));
  EXPECT_THAT(many[0].message, HasSubstr("nope.stl"));
  EXPECT_TRUE(problems(kData / "ur5_like.urdf", {{"package_dirs", Words({kWs.c_str()})}}).empty());
  EXPECT_THAT(problems(kData / "nonexistent.urdf", {}).at(0).message, HasSubstr("nonexistent.urdf: does not exist"));
  // What building refuses in a joint, and what parsing does, is found without building too.
  EXPECT_THAT(problems(kData / "limit_no_bounds.urdf", {}).at(0).message, HasSubstr("joint 'swing' (line 6)"));
  EXPECT_THAT(problems(kData / "floating.urdf", {}).at(0).message, HasSubstr("joint 'float': floating joints are not supported"));
  EXPECT_THAT(problems(kData / "arm.xacro", {}).at(0).message, HasSubstr("is a xacro element"));
}

// Item 5: an unreadable visual mesh is a warning; an unreadable collision mesh an error saying why.
TEST(Meshes, AnUnreadableVisualIsAWarningAndAnUnreadableColliderAnError) {
  const RobotModel m = LoadUrdf(kData / "zero_visual.urdf", PackagePaths{});
  ASSERT_EQ(m.links[1].visuals.size(), 1u);  // drawn with its collision box instead
  EXPECT_EQ(m.links[1].visuals[0].shape.kind, Shape::Kind::kBox);
  ASSERT_EQ(m.warnings.size(), 1u);
  EXPECT_THAT(m.warnings[0], HasSubstr("link 'l1' visual 0: mesh file " + (kData / "meshes/zeros.stl").string()));
  EXPECT_THAT(m.warnings[0], HasSubstr("the link is drawn with its collision shapes"));
  EXPECT_THAT(UrdfError("zero_collision.urdf"),
              HasSubstr("zero_collision.urdf: link 'l1' collision 0: mesh file " + (kData / "meshes/zeros.stl").string()));
  EXPECT_THAT(UrdfError("empty_collision.urdf"), HasSubstr("empty.stl is empty (0 bytes)"));
  EXPECT_THAT(UrdfError("text_collision.urdf"), HasSubstr("not_a_mesh.stl is not a mesh that can be read (STL, DAE or OBJ)"));
}

// Item 7: inertials refused naming the link; zero inertia floored with a warning.
TEST(Inertials, BadMassesAndInertiasAreRefusedNamingTheLink) {
  EXPECT_THAT(UrdfError("mass_nan.urdf"), HasSubstr("mass_nan.urdf: link 'bad_link': its <inertial> is not numbers (Inertial: mass [nan] is not a float)"));
  EXPECT_THAT(UrdfError("mass_abc.urdf"), HasSubstr("link 'bad_link': its <inertial> is not numbers (Inertial: mass [abc] is not a float)"));
  EXPECT_THAT(UrdfError("mass_huge.urdf"), HasSubstr("link 'bad_link': mass 1e+300 kg is beyond physical sense for a link (> 100000 kg)"));
  EXPECT_THAT(UrdfError("inertia_negative.urdf"), HasSubstr("link 'bad_link': inertia ixx -0.001 is negative"));
  EXPECT_THAT(UrdfError("origin_nan.urdf"), HasSubstr("Unable to parse component [nan] to a double (while parsing a vector value); "
                                                      "Malformed parent origin element for joint [bad_joint]"));
  const RobotModel zero = LoadUrdf(kData / "inertia_zero.urdf", PackagePaths{});
  ASSERT_EQ(zero.warnings.size(), 1u);
  EXPECT_THAT(zero.warnings[0], HasSubstr("link 'bad_link': the inertia is all zero; the floor of 1e-05 kg m^2"));
  auto arm = MakeArm(kData / "inertia_zero.urdf", {{"button", false}});
  EXPECT_LT(DriftUnderZeroCommand(*arm, 1.0), 1e-3);
  const RobotModel grams = LoadUrdf(kData / "mass_grams.urdf", PackagePaths{});
  ASSERT_GE(grams.warnings.size(), 1u);
  EXPECT_THAT(grams.warnings[0], HasSubstr("link 'bad_link': mass 56143 kg is more than a link of an arm weighs"));
}

// Item 6: <mimic> joints follow their leader and are not commanded.
TEST(Mimic, FollowersTrackTheirLeaderAndAreNotCommanded) {
  auto arm = MakeArm(kData / "gripper_mimic.urdf", {{"button", false}});
  ASSERT_EQ(arm->Info().joints.size(), 2u);
  EXPECT_EQ(arm->Info().joints[0].name, "wrist");
  EXPECT_EQ(arm->Info().joints[1].name, "finger_left");
  const RobotModel& m = arm->model();
  const int right = m.FindJoint("finger_right"), thumb = m.FindJoint("thumb");
  EXPECT_EQ(m.joints[thumb].mimic_leader, m.FindJoint("finger_left"));
  EXPECT_DOUBLE_EQ(m.joints[thumb].mimic_multiplier, 10.0);
  EXPECT_NEAR(arm->world().JointPosition(thumb), 0.1, 1e-9);  // the offset, from the start
  Hold(*arm, {0.0, 1.0}, 9);  // 0.3 s at 0.1 m/s
  const double left = arm->State().position[1];
  EXPECT_NEAR(left, 0.03, 2e-3);
  EXPECT_NEAR(arm->world().JointPosition(right), left, 1e-3);
  EXPECT_NEAR(arm->world().JointPosition(thumb), 10 * left + 0.1, 0.02);
  EXPECT_THAT(ArmError(kData / "gripper_mimic.urdf", {{"joints", Words({"finger_right"})}}),
              HasSubstr("names 'finger_right', which follows joint 'finger_left' (<mimic>) and cannot be commanded"));
  EXPECT_THAT(UrdfError("mimic_unknown.urdf"), HasSubstr("joint 'j': <mimic joint='ghost_joint'> names a joint the URDF does not have"));
}

// Item 3: a missing or zero effort gets the documented default, said per joint.
TEST(Effort, MissingEffortsGetADefaultThatHoldsAHeavyArm) {
  const RobotModel heavy = LoadUrdf(kData / "heavy_arm.urdf", PackagePaths{});
  const int a2 = heavy.FindJoint("a2");
  EXPECT_EQ(heavy.joints[a2].effort_source, EffortSource::kDefault);
  // a2 carries links 2-6 stretched out: 2 g sum(m r) with r from the a2 axis.
  const double expected = 2 * 9.81 * (80 * 0.34 + 40 * 1.015 + 15 * 1.40 + 10 * 1.50 + 3 * 1.57);
  EXPECT_NEAR(heavy.joints[a2].max_effort, expected, 0.02 * expected);
  EXPECT_THAT(heavy.warnings.at(1), HasSubstr("joint 'a2': the URDF gives no effort limit; using "));
  const RobotModel drake = LoadUrdf(kData / "drake_like.urdf", {kWs});  // <limit> without effort
  EXPECT_EQ(drake.joints[0].effort_source, EffortSource::kDefault);
  EXPECT_GE(drake.joints[0].max_effort, 1.0);
  // The heavy arm holds still for 1 s in the default world under zero command.
  auto arm = MakeArm(kData / "heavy_arm.urdf");
  EXPECT_EQ(arm->Info().joints[1].max_effort, heavy.joints[a2].max_effort);
  EXPECT_LT(DriftUnderZeroCommand(*arm, 1.0), 0.01);
}

// Item 3: limits hold on a heavy link, driven into them and dropped onto them.
TEST(Effort, LimitsHoldUnderAHeavyLink) {
  auto driven = MakeArm(kData / "heavy_arm.urdf", {{"table", false}, {"button", false}});
  Hold(*driven, {0, 1, 0, 0, 0, 0}, 60);  // 2 s at 2.5 rad/s toward a2's upper limit 1.48
  EXPECT_LE(driven->State().position[1], 1.48 + 0.02);
  EXPECT_GT(driven->State().position[1], 1.40);
  auto dropped = MakeArm(kData / "heavy_arm.urdf", {{"table", false}, {"button", false}, {"command", std::string("effort")}});
  double highest = -1e9;
  for (int i = 0; i < 60; ++i) {  // no torque: 300 kg fall onto the limit
    const Status s = dropped->Apply({0, 0, 0, 0, 0, 0});
    ASSERT_TRUE(s.ok()) << s.message();
    highest = std::max(highest, dropped->State().position[1]);
  }
  EXPECT_GT(highest, 1.3);  // it fell
  EXPECT_LE(highest, 1.48 + BulletWorld::kLimitMargin);
  EXPECT_GT(dropped->world().limit_corrections(), 0);  // the limp wrist was whipped past its stop
  const JointState end = dropped->State();
  for (size_t j = 0; j < end.position.size(); ++j) {
    const JointInfo info = dropped->Info().joints[j];
    EXPECT_LE(end.position[j], info.upper + 2e-3) << info.name;
    EXPECT_GE(end.position[j], info.lower - 2e-3) << info.name;
  }
}

// Item 2: the default scene fits the arm; a user's initial pose inside the scene is named.
TEST(Scene, TheBaseIsRaisedSoThatNoLinkStartsInsideTheTable) {
  auto arm = MakeArm(kData / "ur5_like.urdf", {{"package_dirs", std::vector<std::string>{(kData / "ros_ws").string()}}});
  EXPECT_NEAR(arm->base_lift(), 0.049 + 0.002, 1e-3);  // the wrist hung 49 mm below the table
  const auto low = LowestPoints(arm->model(), std::vector<double>(6, 0.0), arm->world().spec().base_position);
  for (const Eigen::Vector3d& p : low) EXPECT_GE(p.z(), 0.0);
  // It holds still for 1 s under zero command: no joint past its limits, none at the cap.
  EXPECT_LT(DriftUnderZeroCommand(*arm, 1.0), 0.01);
  auto plain = MakeArm(kArm);
  EXPECT_EQ(plain->base_lift(), 0.0);  // the default arm stands on the table already
  auto off = MakeArm(kData / "ur5_like.urdf", {{"package_dirs", std::vector<std::string>{(kData / "ros_ws").string()}}, {"fit_base", false}});
  EXPECT_EQ(off->base_lift(), 0.0);
}

TEST(Scene, AnInitialPoseInsideTheSceneNamesTheLinksAndWhatTheyTouch) {
  // The shoulder pitched down 0.6 rad: the forearm goes into the table.
  EXPECT_THAT(ArmError(kArm, {{"initial", std::vector<double>{0, 1.7, 1.5, 0, 0, 0}}}),
              HasSubstr("parameter 'initial': the arm starts inside the scene: link '"));
  EXPECT_THAT(ArmError(kArm, {{"initial", std::vector<double>{0, 1.7, 1.5, 0, 0, 0}}}), HasSubstr("mm into the table"));
  // The plunger started 4 cm lower: inside the button's cap.
  EXPECT_THAT(ArmError(kData / "pusher.urdf", {{"initial", std::vector<double>{-0.06}}}),
              HasSubstr("link 'plunger' is"));
  EXPECT_THAT(ArmError(kData / "pusher.urdf", {{"initial", std::vector<double>{-0.06}}}),
              HasSubstr("inside the button's cap"));
}

// Other people's URDFs (session 15): meshes collide where they are, xacro is named, limits
// without bounds, geometry urdfdom drops, and the default end effector of a hand with fingers.
TEST(Meshes, AMeshCollidesWhereItIsAsTheSameBoxDoes) {
  // The same 3 cm cube, as a <box> and as a mesh, lowered onto the table: both rest on it.
  const auto rest = [](const char* file) {
    auto arm = MakeArm(kData / file, {{"command", std::string("position")}, {"button", false}});
    Hold(*arm, {-1.0}, 90);  // goal: the joint's lower limit, 0.1 m below the table top
    return arm->State().position[0];
  };
  const double box = rest("plunger_box.urdf"), mesh = rest("plunger_mesh.urdf");
  EXPECT_NEAR(box, -0.085, 0.005);  // the cube's bottom, 8.5 cm above the table, came down to it
  EXPECT_NEAR(mesh, box, 0.003);    // not held up by Bullet's default 4 cm margin around a hull
}

TEST(Urdf, XacroIsNamedAsXacroWithTheLine) {
  EXPECT_THAT(UrdfError("arm.xacro"),
              AllOf(HasSubstr("arm.xacro: line 4: <xacro:property> is a xacro element: this is a xacro file, not a URDF"),
                    HasSubstr("xacro FILE > arm.urdf")));
  EXPECT_THAT(UrdfError("xacro_leftover.urdf"),
              HasSubstr("xacro_leftover.urdf: line 8: '${pi/2}' is a xacro expression left in it"));
}

TEST(Urdf, ALimitWithoutBoundsIsAnErrorAndWithoutOneAWarning) {
  EXPECT_THAT(UrdfError("limit_no_bounds.urdf"),
              HasSubstr("joint 'swing' (line 6): its <limit> gives neither lower nor upper"));
  const RobotModel m = LoadUrdf(kData / "limit_no_upper.urdf", std::vector<fs::path>{});
  ASSERT_EQ(m.warnings.size(), 1u);
  EXPECT_THAT(m.warnings[0], HasSubstr("joint 'swing' (line 6): its <limit> gives no 'upper': 0 is taken"));
  EXPECT_EQ(m.joints[m.FindJoint("swing")].upper, 0.0);
}

TEST(Urdf, GeometryUrdfdomCannotParseIsAnErrorNotADroppedCollider) {
  EXPECT_THAT(UrdfError("bad_scale.urdf"),
              AllOf(HasSubstr("bad_scale.urdf: link 'l': its <collision> could not be read"), HasSubstr("1,1,1")));
}

TEST(Urdf, PercentEncodedAndModelUrisAreFound) {
  const RobotModel m = LoadUrdf(kData / "uri_forms.urdf", std::vector<fs::path>{kData / "ros_ws"});
  const LinkModel& l = m.links[m.FindLink("l")];
  ASSERT_EQ(l.visuals.size(), 1u);
  EXPECT_THAT(l.visuals[0].shape.mesh_file, HasSubstr("meshes/cube 30.stl"));
  ASSERT_EQ(l.collisions.size(), 1u);
  EXPECT_THAT(l.collisions[0].shape.mesh_file, HasSubstr("ur_description_fixture/meshes/visual/shoulder_link.stl"));
}

TEST(Packages, AFolderThatIsNotThereOrATildeIsNamedByCheck) {
  Params p = Defaults(BulletArm::Schema(), {{"urdf", kArm.string()}, {"package_dirs", Words({"/tmp/x/~/robots"})}});
  const auto problems = BulletArm::Preflight(p);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].param, "package_dirs");
  EXPECT_THAT(problems[0].message, HasSubstr("/tmp/x/~/robots: does not exist (a '~' is not expanded in a pipeline"));
}

TEST(Urdf, TheDefaultEndEffectorIsTheHandOrItsToolFrameNotAFinger) {
  EXPECT_EQ(MakeArm(kData / "two_fingers.urdf", {{"button", false}})->Info().end_effector, "hand");
  EXPECT_EQ(MakeArm(kData / "two_fingers_tcp.urdf", {{"button", false}})->Info().end_effector, "hand_tcp");
  EXPECT_EQ(MakeArm(kArm)->Info().end_effector, "tool");  // the default arm's, as before
  // A namespace before the name; and a <gazebo> block's $(find ...) is no xacro left in the URDF.
  EXPECT_EQ(MakeArm(kData / "two_fingers_ns.urdf", {{"button", false}})->Info().end_effector, "ur5e/tool0");
  EXPECT_EQ(MakeArm(kData / "two_fingers.urdf", {{"button", false}, {"end_effector", std::string("finger_left")}})
                ->Info().end_effector,
            "finger_left");
}

// Item 1: divergence is an error naming the joint, the time and what was seen.
TEST(Divergence, AJointAtTheVelocityCapFailsTheStep) {
  auto arm = MakeArm(kData / "runaway.urdf", {{"command", std::string("effort")}, {"button", false}});
  Status status = Status::Ok();
  int steps = 0;
  while (status.ok() && steps < 30) status = arm->Apply({1.0}), ++steps;
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("runaway.urdf diverged at t = 0.167 s: joint 'spin' moves at"));
  EXPECT_THAT(status.message(), HasSubstr("at Bullet's velocity cap (100)"));
  EXPECT_FALSE(arm->Apply({0.0}).ok());  // and stays failed until Reset
  arm->Reset(1);
  EXPECT_TRUE(arm->Apply({0.0}).ok());
}

// Issue 17: the velocity servo asks for no more than the joint's speed limit, and does not wind
// up while something holds the joint back (the gripper's roll, held by the table's friction and
// let go, was snapped to Bullet's velocity cap: 100 rad/s).
TEST(Servo, AReversedCommandNeverDrivesAJointPastItsSpeedLimit) {
  auto arm = MakeArm(kData / "lever.urdf", {{"table", false}, {"button", false}});
  const double limit = arm->Info().joints[0].max_velocity;  // 2 rad/s
  double peak = 0.0;
  for (int i = 0; i < 40; ++i) {  // full speed one way, then the other, every 0.1 s
    ASSERT_TRUE(arm->Apply({(i / 3) % 2 ? -1.0 : 1.0}).ok());
    peak = std::max(peak, std::fabs(arm->State().velocity[0]));
  }
  EXPECT_GT(peak, 0.9 * limit);
  EXPECT_LE(peak, 1.02 * limit);
}

TEST(Servo, AJointHeldBackAnswersTheNextCommandAtOnce) {
  auto arm = MakeArm(kData / "pusher.urdf", {{"button", false}});  // the plunger over the table
  Hold(*arm, {-1.0}, 60);  // 2 s down at 0.1 m/s: on the table after 0.9 s, then pressed into it
  const double blocked = arm->State().position[0];
  EXPECT_NEAR(blocked, -0.09, 0.005);  // its bottom on the table top (the plunger is 6 cm long)
  Hold(*arm, {1.0}, 6);  // 0.2 s up: 2 cm, less the 0.05 s the servo may lead by
  EXPECT_GT(arm->State().position[0] - blocked, 0.012);
}

// Issue 16 item 3: command kinds.
TEST(Command, APositionGoalIsReachedAtNoMoreThanTheSpeedLimit) {
  auto arm = MakeArm(kArm, {{"command", std::string("position")}, {"initial", std::vector<double>{0, 0.4, 0.8, 0, 0.5, 0}}});
  EXPECT_EQ(arm->Info().command, CommandKind::kPosition);
  const JointInfo yaw = arm->Info().joints[0];
  const double goal = CommandToJoint(yaw, CommandKind::kPosition, 0.5);  // 1.45 rad of [-2.9, 2.9]
  EXPECT_NEAR(goal, 1.45, 1e-12);
  std::vector<double> c = {0.5, JointToCommand(arm->Info().joints[1], CommandKind::kPosition, 0.4),
                           JointToCommand(arm->Info().joints[2], CommandKind::kPosition, 0.8), 0.0,
                           JointToCommand(arm->Info().joints[4], CommandKind::kPosition, 0.5), 0.0};
  Hold(*arm, c, 15);  // 0.5 s: at most 0.75 rad at 1.5 rad/s
  EXPECT_LE(arm->State().position[0], 1.5 * 0.5 + 0.02);
  EXPECT_GT(arm->State().position[0], 0.6);
  Hold(*arm, c, 45);
  EXPECT_NEAR(arm->State().position[0], goal, 0.01);
  EXPECT_NEAR(arm->State().position[1], 0.4, 0.01);  // held where its goal is, against gravity
  EXPECT_NEAR(arm->State().velocity[0], 0.0, 0.02);
}

TEST(Command, AnEffortMovesAJointAsTheTorqueSaysAndGravityActs) {
  auto lever = [](double c) {
    auto arm = MakeArm(kData / "lever.urdf", {{"command", std::string("effort")}, {"table", false}, {"button", false}});
    EXPECT_EQ(arm->Info().command, CommandKind::kEffort);
    EXPECT_DOUBLE_EQ(arm->Info().joints[0].max_effort, 5.0);
    Hold(*arm, {c}, 3);  // 0.1 s
    return arm->State().position[0];
  };
  // I about the axis = 0.001 + 1 * 0.2^2 = 0.041 kg m^2; gravity 1.962 N m lowers it (q > 0).
  const double inertia = 0.041, t = 0.1;
  const double fall = lever(0.0), lift = lever(-1.0);
  EXPECT_NEAR(fall, 0.5 * 1.962 / inertia * t * t, 0.03);
  EXPECT_NEAR(lift, 0.5 * (1.962 - 5.0) / inertia * t * t, 0.03);
  // Limits still hold: pushed down with 5 N m for 2 s, it stays at +1.
  auto arm = MakeArm(kData / "lever.urdf", {{"command", std::string("effort")}, {"table", false}, {"button", false}});
  Hold(*arm, {1.0}, 60);
  EXPECT_NEAR(arm->State().position[0], 1.0, 0.02);
  // Stop() holds it where it is.
  arm->Stop();
  const double stopped = arm->State().position[0];
  EXPECT_NEAR(stopped, 1.0, 0.02);
}

TEST(Hold, HoldTakesAMapOfJointsAsWellAsAList) {
  const std::vector<std::string> two = {"shoulder_yaw", "shoulder_pitch"};
  auto list = MakeArm(kArm, {{"joints", two}, {"hold", std::vector<double>{1.87, 0.0, 0.70, 0.0}}});
  auto named = MakeArm(kArm, {{"joints", two}, {"hold", DoubleMap{{"wrist_pitch", 0.70}, {"elbow", 1.87}}}});
  EXPECT_LT((list->EndEffectorPosition() - named->EndEffectorPosition()).norm(), 1e-12);
  EXPECT_THAT(ArmError(kArm, {{"joints", two}, {"hold", DoubleMap{{"elbw", 1.0}}}}),
              HasSubstr("parameter 'hold' names 'elbw', which the URDF does not have (joints that are not controlled: elbow, wrist_roll, wrist_pitch, tool_roll)"));
  EXPECT_THAT(ArmError(kArm, {{"joints", two}, {"hold", DoubleMap{{"shoulder_yaw", 1.0}}}}),
              HasSubstr("which is controlled"));
  EXPECT_THAT(ArmError(kArm, {{"joints", two}, {"hold", DoubleMap{{"elbow", 9.0}}}}),
              HasSubstr("parameter 'hold': 9.000000 for joint 'elbow' is outside its limits"));
}

// FNV-1a over the bytes of every joint position and velocity after each step.
uint64_t TrajectoryHash(BulletArm& arm, int steps, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  uint64_t h = 1469598103934665603ull;
  for (int i = 0; i < steps; ++i) {
    std::vector<double> c(arm.Info().joints.size());
    for (double& x : c) x = u(rng);
    EXPECT_TRUE(arm.Apply(c).ok());
    const JointState s = arm.State();
    for (const auto* v : {&s.position, &s.velocity}) {
      const auto* bytes = reinterpret_cast<const unsigned char*>(v->data());
      for (size_t b = 0; b < v->size() * sizeof(double); ++b) h = (h ^ bytes[b]) * 1099511628211ull;
    }
  }
  return h;
}

// The trajectories of configs/push_button.yaml's arm and of the six-joint default arm under seeded
// random velocity commands, hashed bit for bit: recorded before issue 19's changes, which did not
// move them; recorded again with issue 17's servo speed clamp (setRhsClamp), which does: a joint
// that lags its reference no longer catches up faster than its speed limit. The two-joint main
// job measured again with it: docs/RESULTS.md, issue 17.
TEST(Golden, VelocityCommandTrajectoriesAreUnchanged) {
  auto push = MakeArm(kArm, {{"joints", std::vector<std::string>{"shoulder_yaw", "shoulder_pitch"}},
                             {"hold", std::vector<double>{1.87, 0.0, 0.70, 0.0}},
                             {"tool_offset", std::vector<double>{0.0, 0.0, 0.01}},
                             {"initial", std::vector<double>{-0.78, -0.43}},
                             {"init_noise", 0.05}});
  auto six = MakeArm(kArm, {{"init_noise", 0.3}}, 5);
  EXPECT_EQ(TrajectoryHash(*push, 300, 7), 12761801887714260879ull);
  EXPECT_EQ(TrajectoryHash(*six, 300, 8), 13584484236244704127ull);
}
}  // namespace
}  // namespace mimic::sim
