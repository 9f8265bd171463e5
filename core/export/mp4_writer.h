// MP4 video through libavcodec and libavformat (Debian's FFmpeg libraries): H.264 (libx264),
// yuv420p, a keyframe every `gop` frames (LeRobot decodes frames by time stamp and seeks often),
// frame n at n / fps exactly. The encoder lives in a module loaded on first use
// (lib/mimic/libmimic_video.so; MIMIC_VIDEO_MODULE names another), so that no other command of
// `mimic` pays for FFmpeg at start-up.
#pragma once

#include <filesystem>
#include <memory>

#include <opencv2/core/mat.hpp>

namespace mimic {

// What the module implements. Errors are mimic::Error naming the file.
class VideoEncoder {
 public:
  virtual ~VideoEncoder() = default;
  virtual void Write(const cv::Mat& bgr) = 0;
  virtual void Close() = 0;
  virtual int width() const = 0;
  virtual int height() const = 0;
};

class Mp4Writer {
 public:
  // Throws mimic::Error naming the file when the module, the encoder or the file cannot be
  // opened. Odd widths and heights lose their last column or row (yuv420p needs even ones).
  Mp4Writer(const std::filesystem::path& path, int width, int height, int fps, int gop = 2, int crf = 23);
  ~Mp4Writer();
  void Write(const cv::Mat& bgr);  // CV_8UC3, at least width x height
  void Close();                    // flushes the encoder and writes the index; idempotent
  int64_t frames() const { return frames_; }
  int width() const { return encoder_->width(); }
  int height() const { return encoder_->height(); }

 private:
  std::unique_ptr<VideoEncoder> encoder_;
  int64_t frames_ = 0;
};

}  // namespace mimic
