#include "color_marker.h"

#include <opencv2/imgproc.hpp>

namespace mimic::vision {

ParamSchema ColorMarker::Schema() {
  ParamSchema s;
  s.Int("grid", 5, "cells per side of the position grid").Range(1, 64);
  s.Int("hue_min", 5, "lowest hue kept (OpenCV scale 0-179); hue_min > hue_max wraps past red")
      .Range(0, 179);
  s.Int("hue_max", 25, "highest hue kept").Range(0, 179);
  s.Int("sat_min", 120, "lowest saturation kept").Range(0, 255);
  s.Int("val_min", 120, "lowest value (brightness) kept").Range(0, 255);
  s.Double("min_area", 0.001, "smallest blob, as a fraction of the image area").Range(0, 1);
  return s;
}

ColorMarker::ColorMarker(const ComponentContext& ctx) {
  const Params& p = ctx.params();
  grid_ = static_cast<int>(p.GetInt("grid"));
  hue_min_ = static_cast<int>(p.GetInt("hue_min"));
  hue_max_ = static_cast<int>(p.GetInt("hue_max"));
  sat_min_ = static_cast<int>(p.GetInt("sat_min"));
  val_min_ = static_cast<int>(p.GetInt("val_min"));
  min_area_ = p.GetDouble("min_area");
}

Status ColorMarker::Locate(const Frame& frame, Estimate& out) {
  if (frame.image.empty() || frame.image.type() != CV_8UC3) {
    return Status::Failure("color_marker needs an 8-bit BGR image");
  }
  cv::cvtColor(frame.image, hsv_, cv::COLOR_BGR2HSV);
  if (hue_min_ <= hue_max_) {
    cv::inRange(hsv_, cv::Scalar(hue_min_, sat_min_, val_min_), cv::Scalar(hue_max_, 255, 255),
                mask_);
  } else {
    cv::inRange(hsv_, cv::Scalar(hue_min_, sat_min_, val_min_), cv::Scalar(179, 255, 255), mask_);
    cv::inRange(hsv_, cv::Scalar(0, sat_min_, val_min_), cv::Scalar(hue_max_, 255, 255), mask2_);
    mask_ |= mask2_;
  }
  const int n = cv::connectedComponentsWithStats(mask_, labels_, stats_, centroids_, 8, CV_32S);
  out.grid = grid_;
  out.probs.assign(static_cast<size_t>(grid_) * grid_, 0.0f);
  int best = 0, best_area = 0, total = 0;
  for (int i = 1; i < n; ++i) {
    const int area = stats_.at<int>(i, cv::CC_STAT_AREA);
    total += area;
    if (area > best_area) best_area = area, best = i;
  }
  const double image_area = double(frame.image.cols) * frame.image.rows;
  if (best == 0 || best_area < min_area_ * image_area) {
    out.cell = -1;
    out.confidence = 0.0;
    std::fill(out.probs.begin(), out.probs.end(), 1.0f / (grid_ * grid_));
    return Status::Ok();
  }
  for (int y = 0; y < labels_.rows; ++y) {
    const int* row = labels_.ptr<int>(y);
    const int cell_row = y * grid_ / labels_.rows;
    for (int x = 0; x < labels_.cols; ++x) {
      if (row[x] == best) out.probs[cell_row * grid_ + x * grid_ / labels_.cols] += 1.0f;
    }
  }
  CompleteEstimate(out);
  // The blob's centroid (pixel centres at +0.5) is a finer position than the cell centres' mean.
  out.point = {(centroids_.at<double>(best, 0) + 0.5) / frame.image.cols,
               (centroids_.at<double>(best, 1) + 0.5) / frame.image.rows};
  out.cell = CellOf(out.point.u, out.point.v, grid_);
  out.confidence = double(best_area) / total;
  return Status::Ok();
}

}  // namespace mimic::vision
