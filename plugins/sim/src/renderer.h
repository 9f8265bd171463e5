// Renderer: draws Visuals headless with OpenGL 3.3 core through EGL's surfaceless platform
// (Mesa llvmpipe on a machine without GPU or X server; a GPU driver where there is one).
// Lit, depth-tested, optionally multisampled. Not thread-safe: one Renderer per thread.
#pragma once

#include <map>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <mimic/types.h>
#include <opencv2/core.hpp>

#include "bullet_world.h"

namespace mimic::sim {

// A pinhole camera looking from `eye` at `target`. Image: u right, v down, in [0, 1].
struct View {
  int width = 64;
  int height = 64;
  double fov_y_deg = 45.0;
  Eigen::Vector3d eye = Eigen::Vector3d(0.72, 0.0, 0.46);
  Eigen::Vector3d target = Eigen::Vector3d(0.17, 0.0, 0.13);
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  double near_m = 0.02, far_m = 10.0;

  Eigen::Matrix4f ViewMatrix() const;
  Eigen::Matrix4f ProjectionMatrix() const;
  // Where a world point appears; false if behind the camera or outside the image.
  bool Project(const Eigen::Vector3d& world, ImagePoint& out) const;
  // Distance of a world point from the camera along its viewing axis, m.
  double DepthOf(const Eigen::Vector3d& world) const;
};

class Renderer {
 public:
  // Throws mimic::Error if no EGL display or OpenGL 3.3 context can be had.
  Renderer(int width, int height, int samples);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Draws `visuals` seen from `view` over `background` (RGB in [0, 1]) into `out` (CV_8UC3, BGR,
  // row 0 at the top; reallocated only if its size changes).
  void Render(const std::vector<Visual>& visuals, const View& view,
              const Eigen::Vector3f& background, cv::Mat& out);
  // After Render: the depth (m along the viewing axis) of the nearest surface drawn at the image
  // point p; infinity where nothing was drawn.
  double DepthAt(const ImagePoint& p, const View& view);

 private:
  struct Gpu;
  std::unique_ptr<Gpu> gpu_;
};

}  // namespace mimic::sim
