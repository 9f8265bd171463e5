// pattern_camera: a synthetic source, mimic's videotestsrc. A coloured marker moves over a
// background along a scripted path (the paper's demonstration: up to down, left to right), a
// circle, or to random places, and every frame carries the marker's true position. For trying a
// pipeline, testing estimators and benchmarking, with no device and no simulator.
#pragma once

#include <random>

#include <mimic/camera.h>

namespace mimic::camera {

class PatternCamera : public Camera {
 public:
  explicit PatternCamera(const ComponentContext& context);
  static ParamSchema Schema();

  CameraInfo Info() const override;
  void Reset(uint64_t seed) override;
  Status Grab(Frame& out) override;

  // Where the marker is at time t (s) for the scripted motions, normalised.
  ImagePoint PathPoint(double t) const;

 private:
  int width_, height_;
  double fps_;
  std::string motion_;
  int64_t frames_;
  double period_s_;
  double radius_;  // fraction of the image width
  cv::Scalar colour_;
  std::string background_;
  double noise_;
  LabelKind kind_;
  cv::Mat background_image_;
  std::mt19937_64 rng_;
  int64_t index_ = 0;
};

}  // namespace mimic::camera
