// MP4 video through libavcodec and libavformat (Debian's FFmpeg libraries): H.264 (libx264),
// yuv420p, a keyframe every `gop` frames (LeRobot decodes frames by time stamp and seeks often),
// frame n at n / fps exactly.
#pragma once

#include <filesystem>
#include <memory>

#include <opencv2/core/mat.hpp>

namespace mimic {

class Mp4Writer {
 public:
  // Throws mimic::Error naming the file when the encoder or the file cannot be opened. Odd
  // widths and heights lose their last column or row (yuv420p needs even ones).
  Mp4Writer(const std::filesystem::path& path, int width, int height, int fps, int gop = 2, int crf = 23);
  ~Mp4Writer();
  void Write(const cv::Mat& bgr);  // CV_8UC3, width x height
  void Close();                    // flushes the encoder and writes the index; idempotent
  int64_t frames() const { return frames_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const char* codec() const { return "h264"; }

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  std::filesystem::path path_;
  int width_, height_;
  int64_t frames_ = 0;
};

}  // namespace mimic
