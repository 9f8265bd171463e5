#include "pattern_camera.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace mimic::camera {

ParamSchema PatternCamera::Schema() {
  ParamSchema s;
  s.Int("width", 64, "image width").Range(8, 4096).Unit("px");
  s.Int("height", 64, "image height").Range(8, 4096).Unit("px");
  s.Double("fps", 30.0, "frame rate; frame i is stamped i / fps").Range(0.1, 1000).Unit("Hz");
  s.String("motion", "sweep",
           "sweep: rows from top to bottom, each left to right (the paper's demonstration); "
           "circle: round the image centre; random: a new random place every frame")
      .Choices({"sweep", "circle", "random"});
  s.Int("frames", 0, "frames before end of stream; 0 = endless").Min(0);
  s.Double("period", 10.0, "time for one pass of the sweep or one turn of the circle")
      .Range(0.1, 3600)
      .Unit("s");
  s.Double("radius", 0.06, "marker radius as a fraction of the image width").Range(0.005, 0.5);
  s.DoubleList("color", {0, 128, 255}, "marker colour, B G R").Size(3).Range(0, 255);
  s.String("background", "checker", "what lies behind the marker")
      .Choices({"plain", "checker", "noise"});
  s.Double("noise", 4.0, "standard deviation of per-pixel Gaussian noise").Range(0, 128);
  s.String("label", "hand", "what the ground-truth label calls the marker")
      .Choices({"hand", "robot"});
  return s;
}

PatternCamera::PatternCamera(const ComponentContext& ctx) {
  const Params& p = ctx.params();
  width_ = static_cast<int>(p.GetInt("width"));
  height_ = static_cast<int>(p.GetInt("height"));
  fps_ = p.GetDouble("fps");
  motion_ = p.GetString("motion");
  frames_ = p.GetInt("frames");
  period_s_ = p.GetDouble("period");
  radius_ = p.GetDouble("radius");
  const auto& c = p.GetDoubles("color");
  colour_ = cv::Scalar(c[0], c[1], c[2]);
  background_ = p.GetString("background");
  noise_ = p.GetDouble("noise");
  kind_ = p.GetString("label") == "robot" ? LabelKind::kRobot : LabelKind::kHand;
  Reset(ctx.seed());
}

CameraInfo PatternCamera::Info() const { return {width_, height_, fps_, false}; }

void PatternCamera::Reset(uint64_t seed) {
  rng_.seed(seed);
  index_ = 0;
  background_image_ = cv::Mat(height_, width_, CV_8UC3, cv::Scalar(90, 110, 120));
  if (background_ == "checker") {
    const int square = std::max(2, width_ / 16);
    for (int y = 0; y < height_; ++y) {
      for (int x = 0; x < width_; ++x) {
        if (((x / square) + (y / square)) % 2) {
          background_image_.at<cv::Vec3b>(y, x) = cv::Vec3b(130, 140, 150);
        }
      }
    }
  } else if (background_ == "noise") {
    cv::Mat n(height_, width_, CV_8UC3);
    std::uniform_int_distribution<int> d(60, 160);
    for (int y = 0; y < height_; ++y) {
      for (int x = 0; x < width_; ++x) {
        const uchar g = static_cast<uchar>(d(rng_));
        n.at<cv::Vec3b>(y, x) = cv::Vec3b(g, g, g);
      }
    }
    background_image_ = n;
  }
}

ImagePoint PatternCamera::PathPoint(double t) const {
  const double phase = std::fmod(t / period_s_, 1.0);
  if (motion_ == "circle") {
    const double a = 2.0 * M_PI * phase;
    return {0.5 + 0.3 * std::cos(a), 0.5 + 0.3 * std::sin(a)};
  }
  // Sweep: five rows from v = 0.1 to 0.9, each crossed from u = 0.1 to 0.9 and joined by a
  // diagonal back to the left (a raster: the paper's "up to down and left to right").
  std::vector<ImagePoint> way;
  for (int r = 0; r < 5; ++r) {
    way.push_back({0.1, 0.1 + 0.2 * r});
    way.push_back({0.9, 0.1 + 0.2 * r});
  }
  std::vector<double> length(way.size(), 0.0);
  for (size_t i = 1; i < way.size(); ++i) {
    length[i] = length[i - 1] + std::hypot(way[i].u - way[i - 1].u, way[i].v - way[i - 1].v);
  }
  const double s = phase * length.back();
  size_t i = 1;
  while (i + 1 < way.size() && length[i] < s) ++i;
  const double a = (s - length[i - 1]) / (length[i] - length[i - 1]);
  return {way[i - 1].u + a * (way[i].u - way[i - 1].u), way[i - 1].v + a * (way[i].v - way[i - 1].v)};
}

Status PatternCamera::Grab(Frame& out) {
  if (frames_ > 0 && index_ >= frames_) return Status::EndOfStream();
  const double t = index_ / fps_;
  ImagePoint p;
  if (motion_ == "random") {
    std::uniform_real_distribution<double> d(0.05, 0.95);
    p.u = d(rng_);
    p.v = d(rng_);
  } else {
    p = PathPoint(t);
  }
  background_image_.copyTo(out.image);
  const cv::Point2d centre(p.u * width_, p.v * height_);
  const int shift = 4;  // sub-pixel drawing: coordinates in 1/16 px
  cv::circle(out.image, cv::Point(int(std::lround(centre.x * 16 - 8)), int(std::lround(centre.y * 16 - 8))),
             std::max(1, int(std::lround(radius_ * width_ * 16))), colour_, cv::FILLED, cv::LINE_AA,
             shift);
  if (noise_ > 0) {
    cv::Mat n(height_, width_, CV_16SC3);
    cv::theRNG().state = rng_();
    cv::randn(n, cv::Scalar::all(0), cv::Scalar::all(noise_));
    cv::Mat img16;
    out.image.convertTo(img16, CV_16SC3);
    img16 += n;
    img16.convertTo(out.image, CV_8UC3);
  }
  out.index = index_;
  out.stamp_s = t;
  out.labels.assign(1, Label{kind_, p, true});
  ++index_;
  return Status::Ok();
}

}  // namespace mimic::camera
