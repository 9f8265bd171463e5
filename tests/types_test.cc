#include <gtest/gtest.h>

#include <mimic/error.h>
#include <mimic/types.h>

namespace mimic {
namespace {

TEST(Grid, CellsAreRowMajorFromTheTopLeft) {
  EXPECT_EQ(CellOf(0.0, 0.0, 5), 0);
  EXPECT_EQ(CellOf(0.99, 0.0, 5), 4);
  EXPECT_EQ(CellOf(0.0, 0.21, 5), 5);
  EXPECT_EQ(CellOf(1.0, 1.0, 5), 24);  // the far edge belongs to the last cell
  EXPECT_EQ(CellOf(-0.1, 1.5, 5), 20);  // outside points are clamped
}

TEST(Grid, CellCentreRoundTrips) {
  for (int cell = 0; cell < 25; ++cell) {
    const ImagePoint c = CellCenter(cell, 5);
    EXPECT_EQ(CellOf(c.u, c.v, 5), cell);
  }
  EXPECT_DOUBLE_EQ(CellCenter(7, 5).u, 0.5);
  EXPECT_DOUBLE_EQ(CellCenter(7, 5).v, 0.3);
}

TEST(Estimate, SoftArgmaxIsTheProbabilityWeightedMeanOfCentres) {
  Estimate e;
  e.grid = 5;
  e.probs.assign(25, 0.0f);
  e.probs[12] = 3.0f;  // centre (0.5, 0.5)
  e.probs[13] = 1.0f;  // right neighbour (0.7, 0.5)
  CompleteEstimate(e);
  EXPECT_EQ(e.cell, 12);
  EXPECT_NEAR(e.confidence, 0.75, 1e-6);
  EXPECT_NEAR(e.point.u, 0.75 * 0.5 + 0.25 * 0.7, 1e-6);
  EXPECT_NEAR(e.point.v, 0.5, 1e-6);
  float sum = 0;
  for (float p : e.probs) sum += p;
  EXPECT_NEAR(sum, 1.0f, 1e-6);
}

TEST(Estimate, AllZeroMeansNothingFound) {
  Estimate e;
  e.probs.assign(25, 0.0f);
  CompleteEstimate(e);
  EXPECT_FALSE(e.found());
}

TEST(Estimate, WrongSizeThrows) {
  Estimate e;
  e.probs.assign(24, 1.0f);
  EXPECT_THROW(CompleteEstimate(e), Error);
}

}  // namespace
}  // namespace mimic
