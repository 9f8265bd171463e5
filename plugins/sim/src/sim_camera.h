// sim_camera: renders a bullet_arm's world headless; every frame carries the end effector's
// true image position (a label of kind robot).
#pragma once

#include <memory>
#include <random>

#include <mimic/camera.h>

#include "bullet_arm.h"
#include "renderer.h"
#include "view_params.h"

namespace mimic::sim {

class SimCamera : public Camera {
 public:
  explicit SimCamera(const ComponentContext& context);
  static ParamSchema Schema();

  CameraInfo Info() const override;
  void Reset(uint64_t seed) override;
  Status Grab(Frame& out) override;

  const View& view() const { return settings_.view; }

 private:
  BulletArm& arm_;
  ViewSettings settings_;
  std::unique_ptr<Renderer> renderer_;
  std::mt19937_64 rng_;
  std::vector<Visual> visuals_;
  cv::Mat scratch_;
  int64_t index_ = 0;
};

}  // namespace mimic::sim
