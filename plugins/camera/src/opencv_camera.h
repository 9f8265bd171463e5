// opencv_camera: frames from cv::VideoCapture (a device, a video file or a stream URL).
#pragma once

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

#include <mimic/camera.h>
#include <mimic/component.h>
#include <opencv2/videoio.hpp>

namespace mimic::camera {

class OpenCvCamera : public Camera {
 public:
  static ParamSchema Schema();
  explicit OpenCvCamera(const ComponentContext& ctx);
  ~OpenCvCamera() override;

  CameraInfo Info() const override;
  void Reset(uint64_t seed) override;
  Status Grab(Frame& out) override;

 private:
  void Open();
  void Close();
  void ReaderLoop();
  // Crop and resize a captured image into `out`.
  void Shape(const cv::Mat& in, cv::Mat& out) const;

  std::string source_;      // as given
  std::string open_what_;   // resolved: a path, a URL or a device index
  int device_ = -1;         // >= 0 for a device index
  bool live_ = false;       // threaded newest-frame reading
  bool pace_ = false;       // a file read in live mode is paced at its fps, like a camera
  bool loop_ = false;
  int api_ = cv::CAP_ANY;
  int req_width_ = 0, req_height_ = 0;
  double req_fps_ = 0.0;
  double crop_[4] = {0, 0, 1, 1};
  int out_width_ = 0, out_height_ = 0;
  double timeout_s_ = 2.0;
  int64_t max_frames_ = 0;

  cv::VideoCapture capture_;
  double fps_ = 30.0;
  int width_ = 0, height_ = 0;  // after crop and resize
  int64_t index_ = 0;
  int64_t stream_index_ = 0;  // frames read from the source since it opened (files)

  // Live mode: the reader thread keeps only the newest frame.
  std::thread reader_;
  std::mutex mutex_;
  std::condition_variable fresh_;
  std::atomic<bool> quit_{false};
  cv::Mat latest_;
  int64_t latest_seq_ = 0;   // frames the reader has delivered
  int64_t taken_seq_ = 0;    // the last one Grab returned
  double latest_stamp_ = 0.0;
  bool ended_ = false;       // end of a file read in live mode
  std::string failure_;      // the device stopped delivering
  double start_time_ = 0.0;
};

}  // namespace mimic::camera
