#include "view_params.h"

#include <mimic/error.h>

namespace mimic::sim {

void AddViewParams(ParamSchema& s) {
  s.Int("width", 64, "image width").Range(8, 4096).Unit("px");
  s.Int("height", 64, "image height").Range(8, 4096).Unit("px");
  s.Double("fov", 45.0, "vertical field of view").Range(1, 170).Unit("deg");
  s.DoubleList("eye", {0.72, 0.0, 0.46}, "camera position in the world").Size(3).Unit("m");
  s.DoubleList("target", {0.17, 0.0, 0.13}, "the point the camera looks at").Size(3).Unit("m");
  s.DoubleList("up", {0, 0, 1}, "the world direction that is up in the image").Size(3);
  s.Int("msaa", 0, "multisample anti-aliasing samples (4 for videos); 0 = off").Range(0, 16);
  s.Double("noise", 0.0, "Gaussian pixel noise, standard deviation").Range(0, 128);
  s.DoubleList("background", {0.78, 0.82, 0.86}, "background colour, R G B").Size(3).Range(0, 1);
}

ViewSettings ReadViewParams(const Params& p) {
  ViewSettings v;
  v.view.width = static_cast<int>(p.GetInt("width"));
  v.view.height = static_cast<int>(p.GetInt("height"));
  v.view.fov_y_deg = p.GetDouble("fov");
  const auto vec = [&](const char* name) {
    const auto& d = p.GetDoubles(name);
    return Eigen::Vector3d(d[0], d[1], d[2]);
  };
  v.view.eye = vec("eye");
  v.view.target = vec("target");
  v.view.up = vec("up");
  if ((v.view.target - v.view.eye).norm() < 1e-9) throw mimic::Error("parameters 'eye' and 'target' are the same point");
  if ((v.view.target - v.view.eye).normalized().cross(v.view.up.normalized()).norm() < 1e-6) {
    throw mimic::Error("parameter 'up' is parallel to the viewing direction (eye -> target)");
  }
  v.samples = static_cast<int>(p.GetInt("msaa"));
  v.noise = p.GetDouble("noise");
  v.background = vec("background").cast<float>();
  return v;
}

void AddPixelNoise(cv::Mat& image, double sigma, std::mt19937_64& rng, cv::Mat& scratch) {
  if (sigma <= 0) return;
  cv::RNG cv_rng(rng());
  scratch.create(image.size(), CV_16SC3);
  cv_rng.fill(scratch, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(sigma));
  cv::add(image, scratch, image, cv::noArray(), CV_8UC3);
}

}  // namespace mimic::sim
