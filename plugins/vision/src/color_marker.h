// color_marker: finds the largest blob of a colour (HSV threshold), with no training. A baseline
// for the imitation CNN, and a way to pre-label real frames of a coloured glove or marker.
#pragma once

#include <mimic/position_estimator.h>
#include <opencv2/core.hpp>

namespace mimic::vision {

class ColorMarker : public PositionEstimator {
 public:
  explicit ColorMarker(const ComponentContext& context);
  static ParamSchema Schema();

  int grid() const override { return grid_; }
  // Estimate.probs: the blob's pixel mass per cell; point: the blob's centroid; confidence: the
  // blob's share of the thresholded pixels. No blob of min_area: cell = -1.
  Status Locate(const Frame& frame, Estimate& out) override;

 private:
  int grid_;
  int hue_min_, hue_max_, sat_min_, val_min_;
  double min_area_;
  // Workspace, reused between frames.
  cv::Mat hsv_, mask_, mask2_, labels_, stats_, centroids_;
};

}  // namespace mimic::vision
