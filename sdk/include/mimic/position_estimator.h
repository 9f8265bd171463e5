// PositionEstimator: where is the hand (or the gripper) in a frame, over a grid of image cells.
#pragma once

#include <filesystem>

#include "mimic/component.h"
#include "mimic/status.h"
#include "mimic/types.h"

namespace mimic {

// Lifecycle: constructed -> Locate()* -> destroyed. Locate() runs in the control loop: it must
// not allocate in the steady state for a fixed image size, and returns a Status rather than
// throwing. An estimator that learns (the imitation CNN) also implements the training calls
// documented with the train_estimator stage; the others keep the defaults.
class PositionEstimator : public Component {
 public:
  static constexpr Interface kInterface = Interface::kEstimator;
  ~PositionEstimator() override;

  // The grid size of every Estimate it returns (5 in the paper).
  virtual int grid() const = 0;
  // Control loop: fill `out` for `frame`. Nothing found is not an error: out.cell = -1.
  virtual Status Locate(const Frame& frame, Estimate& out) = 0;
};

}  // namespace mimic
