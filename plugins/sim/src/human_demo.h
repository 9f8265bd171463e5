// human_demo: the synthetic human. A hand-like body (palm, four fingers, a thumb; skin tones,
// some variation in size and shade) rendered in the same view as sim_camera, moving along a
// scripted demonstration (the paper's "up to down and left to right", ending on the button) or,
// for building the CNN's training set, to a random place every frame. Every frame carries the
// hand's true image position (a label of kind hand): the index fingertip, the point that
// touches the button.
#pragma once

#include <memory>
#include <random>
#include <vector>

#include <mimic/camera.h>

#include "bullet_arm.h"
#include "renderer.h"
#include "view_params.h"

namespace mimic::sim {

class HumanDemo : public Camera {
 public:
  explicit HumanDemo(const ComponentContext& context);
  static ParamSchema Schema();

  CameraInfo Info() const override;
  void Reset(uint64_t seed) override;
  Status Grab(Frame& out) override;

  // The fingertip's world position at time t (s) of the scripted demonstration.
  Eigen::Vector3d PathPoint(double t) const;
  double duration_s() const { return duration_s_; }

 private:
  void DrawPerson();
  void Pose(const Eigen::Vector3d& tip, double yaw);

  BulletArm* scene_;  // may be null: the hand over a plain background
  bool show_robot_;
  ViewSettings settings_;
  std::unique_ptr<Renderer> renderer_;
  std::string mode_;
  std::vector<Eigen::Vector3d> waypoints_;
  std::vector<double> arc_;  // cumulative path length at each waypoint
  double hold_s_ = 0.0;
  double duration_s_, fps_, jitter_, tremor_;
  Eigen::Vector3d box_lo_, box_hi_;
  bool loop_;

  // Per episode (Reset): size and skin tone; the time warp of the jittered timing.
  double scale_ = 1.0;
  Eigen::Vector4f skin_;
  std::vector<double> warp_;
  std::mt19937_64 rng_;
  int64_t index_ = 0;
  int64_t person_frames_ = 30;  // random mode: a new person every this many frames (0: never)

  Shape palm_, finger_, thumb_, marker_;
  Eigen::Vector4f marker_colour_ = Eigen::Vector4f::Zero();  // alpha 0: no marker
  std::vector<Visual> hand_, visuals_;
  cv::Mat scratch_;
};

}  // namespace mimic::sim
