// The ensemble estimator: the mean of its members' estimates, and the list-of-components
// parameter it is built from (the host builds the members first and checks their interface).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "estimators.h"

namespace mimic {
namespace {

using ::testing::HasSubstr;

class EnsembleTest : public test::EstimatorsTest {
 protected:
  EnsembleTest() : EstimatorsTest("mimic_ensemble") {}
};

// Two imitation CNNs of different seeds (their names) trained apart, and their ensemble
// (declared first: the host orders by reference): its probabilities and point are the means.
TEST_F(EnsembleTest, IsTheMeanOfItsMembers) {
  Build("  both: {interface: estimator, plugin: ensemble, params: {members: [a, b]}}\n"
        "  a: {interface: estimator, plugin: imitation_cnn, params: {input: 32, subcells: 2}}\n"
        "  b: {interface: estimator, plugin: imitation_cnn, params: {input: 32, subcells: 2}}\n");
  std::mt19937_64 rng_a(1), rng_b(2);
  TrainOnSquares(Trainable("a"), rng_a, 30);
  TrainOnSquares(Trainable("b"), rng_b, 30);
  auto& both = Estimator("both");
  EXPECT_EQ(both.grid(), 5);
  double differ = 0;
  for (int i = 0; i < 5; ++i) {
    Frame frame;
    frame.image = SquareFrame(32, 32, 5 * i, 22 - 4 * i);
    Estimate a, b, e;
    ASSERT_TRUE(Estimator("a").Locate(frame, a).ok());
    ASSERT_TRUE(Estimator("b").Locate(frame, b).ok());
    ASSERT_TRUE(both.Locate(frame, e).ok());
    ASSERT_EQ(e.probs.size(), 25u);
    int best = 0;
    for (size_t c = 0; c < 25; ++c) {
      EXPECT_NEAR(e.probs[c], (a.probs[c] + b.probs[c]) / 2, 1e-6) << "frame " << i << " cell " << c;
      if (e.probs[c] > e.probs[size_t(best)]) best = int(c);
      differ += std::abs(a.probs[c] - b.probs[c]);
    }
    EXPECT_EQ(e.cell, best);
    EXPECT_NEAR(e.confidence, e.probs[size_t(best)], 1e-6);
    EXPECT_NEAR(e.point.u, (a.point.u + b.point.u) / 2, 1e-9);
    EXPECT_NEAR(e.point.v, (a.point.v + b.point.v) / 2, 1e-9);
  }
  EXPECT_GT(differ, 0.1) << "the members were the same network: the test would not see a wrong mean";
}

// A member that finds nothing is left out; when none finds anything, neither does the ensemble.
TEST_F(EnsembleTest, LeavesOutMembersThatFindNothing) {
  Build("  both: {interface: estimator, plugin: ensemble, params: {members: [red, green]}}\n"
        "  red: {interface: estimator, plugin: color_marker, params: {hue_min: 0, hue_max: 10, min_area: 0.005}}\n"
        "  green: {interface: estimator, plugin: color_marker, params: {hue_min: 50, hue_max: 70, min_area: 0.005}}\n");
  Frame frame;
  frame.image = cv::Mat(40, 40, CV_8UC3, cv::Scalar(30, 30, 30));
  cv::rectangle(frame.image, cv::Rect(4, 24, 6, 6), cv::Scalar(0, 0, 230), cv::FILLED);  // red, BGR
  Estimate red, e;
  ASSERT_TRUE(Estimator("red").Locate(frame, red).ok());
  ASSERT_TRUE(red.found());
  ASSERT_TRUE(Estimator("both").Locate(frame, e).ok());
  EXPECT_EQ(e.cell, red.cell);
  EXPECT_NEAR(e.point.u, red.point.u, 1e-9);
  EXPECT_NEAR(e.point.v, red.point.v, 1e-9);
  frame.image = cv::Mat(40, 40, CV_8UC3, cv::Scalar(30, 30, 30));
  ASSERT_TRUE(Estimator("both").Locate(frame, e).ok());
  EXPECT_FALSE(e.found());
}

TEST_F(EnsembleTest, BadMembersAreNamed) {
  EXPECT_THAT(BuildError("  both: {interface: estimator, plugin: ensemble, params: {members: [a]}}\n"
                         "  a: {interface: estimator, plugin: color_marker}\n"),
              HasSubstr("'members' needs at least two estimators, got 1"));
  EXPECT_THAT(BuildError("  both: {interface: estimator, plugin: ensemble, params: {members: [a, nope]}}\n"
                         "  a: {interface: estimator, plugin: color_marker}\n"),
              HasSubstr("parameter 'members' names component 'nope', which is not declared"));
  EXPECT_THAT(BuildError("  both: {interface: estimator, plugin: ensemble, params: {members: [a, cam]}}\n"
                         "  a: {interface: estimator, plugin: color_marker}\n"),
              HasSubstr("parameter 'members' needs an estimator, but 'cam' is a camera"));
  EXPECT_THAT(BuildError("  both: {interface: estimator, plugin: ensemble, params: {members: [a, b]}}\n"
                         "  a: {interface: estimator, plugin: color_marker, params: {grid: 5}}\n"
                         "  b: {interface: estimator, plugin: color_marker, params: {grid: 4}}\n"),
              HasSubstr("'b' has a 4x4 grid, 'a' a 5x5 one"));
}

}  // namespace
}  // namespace mimic
