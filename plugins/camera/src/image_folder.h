// image_folder: the images of a folder in name order, as a camera (replays a recording or a
// dataset, with its labels and time stamps when the folder has them).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <mimic/camera.h>
#include <mimic/component.h>

namespace mimic::camera {

class ImageFolderCamera : public Camera {
 public:
  static ParamSchema Schema();
  explicit ImageFolderCamera(const ComponentContext& ctx);

  CameraInfo Info() const override;
  void Reset(uint64_t seed) override;
  Status Grab(Frame& out) override;

  // The files image_folder would play, in its order: names compared as text, except that runs
  // of digits compare as numbers (frame2 before frame10).
  static std::vector<std::filesystem::path> List(const std::filesystem::path& folder,
                                                 const std::vector<std::string>& extensions);

 private:
  struct Item {
    std::filesystem::path path;
    double stamp_s = -1.0;  // from frames.csv; < 0: index / fps
    std::vector<Label> labels;
  };
  std::filesystem::path folder_;
  std::vector<Item> items_;
  double fps_ = 30.0;
  bool loop_ = false;
  int out_width_ = 0, out_height_ = 0;
  int width_ = 0, height_ = 0;
  size_t next_ = 0;
  int64_t index_ = 0;
};

}  // namespace mimic::camera
