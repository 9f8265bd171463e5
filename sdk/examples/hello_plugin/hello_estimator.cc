// hello_estimator: the smallest useful position estimator. It finds the pixels brighter than a
// threshold and reports how they spread over the grid's cells.
#include <mimic/plugin.h>
#include <opencv2/imgproc.hpp>

namespace hello {

class HelloEstimator : public mimic::PositionEstimator {
 public:
  // Parameters arrive validated, with defaults filled in: no checks needed here.
  explicit HelloEstimator(const mimic::ComponentContext& ctx)
      : grid_(static_cast<int>(ctx.params().GetInt("grid"))),
        threshold_(static_cast<int>(ctx.params().GetInt("threshold"))) {}

  static mimic::ParamSchema Schema() {
    mimic::ParamSchema s;
    s.Int("grid", 5, "cells per side of the position grid").Range(1, 32);
    s.Int("threshold", 200, "grey level above which a pixel counts").Range(0, 255);
    return s;
  }

  int grid() const override { return grid_; }

  // Runs in the control loop: no throwing, and no allocation once gray_ has its size.
  mimic::Status Locate(const mimic::Frame& frame, mimic::Estimate& out) override {
    if (frame.image.type() != CV_8UC3) return mimic::Status::Failure("needs an 8-bit BGR image");
    cv::cvtColor(frame.image, gray_, cv::COLOR_BGR2GRAY);
    out.grid = grid_;
    out.probs.assign(static_cast<size_t>(grid_) * grid_, 0.0f);
    for (int y = 0; y < gray_.rows; ++y) {
      const uchar* row = gray_.ptr<uchar>(y);
      for (int x = 0; x < gray_.cols; ++x) {
        if (row[x] > threshold_) out.probs[(y * grid_ / gray_.rows) * grid_ + x * grid_ / gray_.cols] += 1;
      }
    }
    mimic::CompleteEstimate(out);  // cell, soft-argmax point, confidence; cell = -1 if none
    return mimic::Status::Ok();
  }

 private:
  int grid_;
  int threshold_;
  cv::Mat gray_;
};

}  // namespace hello

MIMIC_PLUGIN("hello_plugin", "1.0.0") {
  registrar.Add<hello::HelloEstimator>("hello_estimator", "bright pixels per cell (threshold)",
                                       hello::HelloEstimator::Schema());
}
