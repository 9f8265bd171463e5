#include "image_folder.h"

#include <algorithm>
#include <cctype>

#include <mimic/dataset.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mimic::camera {

namespace fs = std::filesystem;

namespace {

// "frame2" < "frame10": digit runs compare by value, everything else by character.
bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit(static_cast<unsigned char>(a[i2]))) ++i2;
      while (j2 < b.size() && std::isdigit(static_cast<unsigned char>(b[j2]))) ++j2;
      std::string da = a.substr(i, i2 - i), db = b.substr(j, j2 - j);
      da.erase(0, std::min(da.find_first_not_of('0'), da.size()));
      db.erase(0, std::min(db.find_first_not_of('0'), db.size()));
      if (da.size() != db.size()) return da.size() < db.size();
      if (da != db) return da < db;
      i = i2;
      j = j2;
      continue;
    }
    if (a[i] != b[j]) return a[i] < b[j];
    ++i;
    ++j;
  }
  return a.size() - i < b.size() - j;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

ParamSchema ImageFolderCamera::Schema() {
  ParamSchema s;
  s.Path("folder",
         "a folder of images, or a mimic dataset/recording folder (then its frames.csv order, "
         "time stamps and labels are used)");
  s.StringList("extensions", {"png", "jpg", "jpeg", "bmp", "tif", "tiff", "webp"},
               "file name endings played (case does not matter)");
  s.Double("fps", 30.0, "frame i is stamped i / fps when the folder has no time stamps").Range(0.1, 1000).Unit("Hz");
  s.Bool("loop", false, "start again after the last image instead of ending the stream");
  s.Int("output_width", 0, "resize every image to this width; 0 = keep").Range(0, 8192).Unit("px");
  s.Int("output_height", 0, "resize every image to this height; 0 = keep").Range(0, 8192).Unit("px");
  return s;
}

std::vector<fs::path> ImageFolderCamera::List(const fs::path& folder, const std::vector<std::string>& extensions) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (!entry.is_regular_file()) continue;
    std::string ext = Lower(entry.path().extension().string());
    if (!ext.empty()) ext.erase(0, 1);
    for (const std::string& want : extensions) {
      if (ext == Lower(want)) {
        files.push_back(entry.path());
        break;
      }
    }
  }
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return NaturalLess(a.filename().string(), b.filename().string()); });
  return files;
}

ImageFolderCamera::ImageFolderCamera(const ComponentContext& ctx) {
  const Params& p = ctx.params();
  folder_ = p.GetPath("folder");
  fps_ = p.GetDouble("fps");
  loop_ = p.GetBool("loop");
  out_width_ = static_cast<int>(p.GetInt("output_width"));
  out_height_ = static_cast<int>(p.GetInt("output_height"));
  if ((out_width_ == 0) != (out_height_ == 0)) {
    throw Error("parameters 'output_width' and 'output_height' must both be set or both be 0");
  }
  if (!fs::is_directory(folder_)) throw Error("parameter 'folder': " + folder_.string() + " is not a folder");
  if (fs::exists(folder_ / "manifest.json")) {
    const Dataset dataset = Dataset::Load(folder_);
    std::map<std::string, size_t> at;
    for (const DatasetFrame& f : dataset.frames()) {
      at[f.file] = items_.size();
      items_.push_back({folder_ / f.file, fs::exists(folder_ / "frames.csv") ? f.stamp_s : -1.0, {}});
    }
    for (const DatasetItem& item : dataset.items()) {
      auto it = at.find(item.file);
      if (it != at.end()) items_[it->second].labels.push_back({item.kind, item.point, true});
    }
  } else {
    for (const fs::path& f : List(folder_, p.GetStrings("extensions"))) items_.push_back({f, -1.0, {}});
  }
  if (items_.empty()) throw Error("parameter 'folder': " + folder_.string() + " holds no images");
  const cv::Mat first = cv::imread(items_.front().path.string(), cv::IMREAD_COLOR);
  if (first.empty()) throw Error(items_.front().path.string() + ": not an image OpenCV can read");
  width_ = out_width_ > 0 ? out_width_ : first.cols;
  height_ = out_height_ > 0 ? out_height_ : first.rows;
}

CameraInfo ImageFolderCamera::Info() const { return {width_, height_, fps_, false}; }

void ImageFolderCamera::Reset(uint64_t) {
  next_ = 0;
  index_ = 0;
}

Status ImageFolderCamera::Grab(Frame& out) {
  if (next_ >= items_.size()) {
    if (!loop_) return Status::EndOfStream("end of " + folder_.string());
    next_ = 0;
  }
  const Item& item = items_[next_++];
  cv::Mat image = cv::imread(item.path.string(), cv::IMREAD_COLOR);
  if (image.empty()) return Status::Failure(item.path.string() + ": not an image OpenCV can read");
  if (out_width_ > 0) {
    cv::resize(image, out.image, cv::Size(out_width_, out_height_), 0, 0, cv::INTER_AREA);
  } else if (image.cols != width_ || image.rows != height_) {
    return Status::Failure(item.path.string() + ": " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                           " px, but the folder's first image is " + std::to_string(width_) + "x" +
                           std::to_string(height_) + " (set output_width/output_height to resize)");
  } else {
    out.image = image;
  }
  out.index = index_;
  out.stamp_s = item.stamp_s >= 0 && !loop_ ? item.stamp_s : index_ / fps_;
  out.labels = item.labels;
  ++index_;
  return Status::Ok();
}

}  // namespace mimic::camera
