// JPEG encoding in memory through libjpeg-turbo (Debian's libjpeg-dev), for the camera streams:
// OpenCV's imgcodecs would add ~100 ms to every `mimic` process start (docs/DEPENDENCIES.md).
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

namespace mimic {

// `bgr`: CV_8UC3. Returns the JPEG file's bytes.
std::string EncodeJpeg(const cv::Mat& bgr, int quality = 90);

}  // namespace mimic
