// PNG files for frames, datasets and pictures, through libpng.
//
// Not OpenCV's imgcodecs: on Debian it drags in GDAL and ~120 other libraries and adds about
// 100 ms to the start of every process that links it (measured: bench/host_start.cc), which the
// host and every plugin would pay on each `mimic` command.
#pragma once

#include <filesystem>

#include <opencv2/core/mat.hpp>

namespace mimic {

// Writes an 8-bit image (CV_8UC1 grey, CV_8UC3 BGR or CV_8UC4 BGRA) as PNG, through a temporary
// file and a rename: a crash never leaves a truncated PNG. Throws mimic::Error naming the path.
void WritePng(const std::filesystem::path& path, const cv::Mat& image);

// Reads a PNG as CV_8UC3 BGR (grey and alpha are converted). Throws mimic::Error naming the path
// on a missing, truncated or corrupt file.
cv::Mat ReadPng(const std::filesystem::path& path);

}  // namespace mimic
