// ensemble: the mean of other estimators' estimates (a deep ensemble when the members are
// networks trained from different seeds). Each member locates the frame; the cell probabilities
// and the points are averaged (for heat maps the mean of the points is the point of the mean
// map); the cell is the arg-max of the mean. Members found nothing: left out; none: not found.
#pragma once

#include <vector>

#include <mimic/position_estimator.h>

namespace mimic::vision {

class Ensemble : public PositionEstimator {
 public:
  explicit Ensemble(const ComponentContext& context);
  static ParamSchema Schema();

  int grid() const override { return grid_; }
  Status Locate(const Frame& frame, Estimate& out) override;

 private:
  std::vector<PositionEstimator*> members_;
  std::vector<std::string> names_;
  int grid_ = 5;
  Estimate one_;  // workspace
};

}  // namespace mimic::vision
