// The camera parameters shared by sim_camera and human_demo, so both see the same view.
#pragma once

#include <random>

#include <mimic/params.h>
#include <opencv2/core.hpp>

#include "renderer.h"

namespace mimic::sim {

// Adds width, height, fov, eye, target, up, msaa, noise and background to `schema`.
void AddViewParams(ParamSchema& schema);

struct ViewSettings {
  View view;
  int samples = 4;
  double noise = 0.0;  // standard deviation of Gaussian pixel noise (0-255 scale)
  Eigen::Vector3f background;
};

ViewSettings ReadViewParams(const Params& params);

// Adds seeded Gaussian noise to an 8-bit image in place (no-op when sigma is 0).
void AddPixelNoise(cv::Mat& image, double sigma, std::mt19937_64& rng, cv::Mat& scratch);

}  // namespace mimic::sim
