// Pictures for people: the grid, estimates and ground truth drawn on frames, and contact sheets.
#pragma once

#include <cstdio>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <mimic/image_io.h>
#include <mimic/types.h>
#include <opencv2/core.hpp>

namespace mimic {

// `frame` scaled by an integer factor so that its longer side is at least `min_side` px
// (nearest-neighbour, so pixels stay visible).
cv::Mat Enlarge(const cv::Mat& frame, int min_side);

// Draws the grid's lines on `image`.
void DrawGrid(cv::Mat& image, int grid);
// Shades the estimate's cell probabilities, marks its arg-max cell and its soft-argmax point.
void DrawEstimate(cv::Mat& image, const Estimate& estimate);
// A ring where a label says the thing is (green for the hand, orange for the robot).
void DrawLabel(cv::Mat& image, const Label& label);
// A line of text at the top-left corner.
void DrawCaption(cv::Mat& image, const std::string& text);

// Tiles images (all the same size) into a sheet `columns` wide.
cv::Mat ContactSheet(const std::vector<cv::Mat>& images, int columns);

// Writes BGR frames of one size into an MP4 (H.264, yuv420p) through ffmpeg's standard input.
// open() is false when ffmpeg is not installed: callers then skip the video, never fail.
// Close() checks the finished file, since ffmpeg 5 exits 0 when it cannot write the MP4's index
// (a full disk: "Error writing trailer"): ffmpeg runs with -xerror, and the file must be whole
// MP4 boxes with a 'moov' index listing every frame written.
class VideoPipe {
 public:
  VideoPipe(const std::filesystem::path& path, int width, int height, double fps);
  ~VideoPipe();
  VideoPipe(const VideoPipe&) = delete;
  VideoPipe& operator=(const VideoPipe&) = delete;
  bool open() const { return pipe_ != nullptr; }
  void Write(const cv::Mat& frame);  // must be width x height, CV_8UC3
  bool Close();                      // true if ffmpeg finished and the file holds every frame
  const std::string& error() const { return error_; }  // why Close() was false
  int64_t frames() const { return frames_; }            // frames handed to ffmpeg

 private:
  FILE* pipe_ = nullptr;
  std::filesystem::path path_;
  int width_, height_;
  int64_t frames_ = 0;
  bool write_failed_ = false;
  std::string error_;
};

// The number of video samples (frames) an MP4 file's index lists (moov/trak/.../stsz), or an
// empty optional with `why` set when the file is not whole MP4 boxes (truncated, no 'moov').
std::optional<int64_t> Mp4FrameCount(const std::filesystem::path& path, std::string& why);

}  // namespace mimic
