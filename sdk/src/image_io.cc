#include "mimic/image_io.h"

#include <png.h>
#include <unistd.h>

#include <cstdio>
#include <cerrno>
#include <cstring>
#include <system_error>

#include "mimic/error.h"

namespace mimic {

namespace fs = std::filesystem;

void WritePng(const fs::path& path, const cv::Mat& image) {
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.cols);
  png.height = static_cast<png_uint_32>(image.rows);
  switch (image.type()) {
    case CV_8UC1: png.format = PNG_FORMAT_GRAY; break;
    case CV_8UC3: png.format = PNG_FORMAT_BGR; break;
    case CV_8UC4: png.format = PNG_FORMAT_BGRA; break;
    default:
      throw Error(path.string() + ": cannot write an image of OpenCV type " +
                  std::to_string(image.type()) + " as PNG (8-bit grey, BGR or BGRA only)");
  }
  if (image.empty()) throw Error(path.string() + ": cannot write an empty image");
  const fs::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  errno = 0;
  const int ok = png_image_write_to_file(&png, tmp.c_str(), 0, image.data,
                                         static_cast<png_int_32>(image.step[0]), nullptr);
  if (!ok) {
    // libpng says "Write Error"; the system's reason (a full disk) is in errno.
    const int err = errno;
    std::string why = png.message;
    if (err != 0 && why.find(std::strerror(err)) == std::string::npos) why += std::string(": ") + std::strerror(err);
    std::remove(tmp.c_str());
    throw Error(path.string() + ": cannot write PNG: " + why);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw Error(path.string() + ": cannot write PNG: " + ec.message());
  }
}

cv::Mat ReadPng(const fs::path& path) {
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, path.c_str())) {
    throw Error(path.string() + ": cannot read PNG: " + png.message);
  }
  png.format = PNG_FORMAT_BGR;
  cv::Mat image(static_cast<int>(png.height), static_cast<int>(png.width), CV_8UC3);
  if (!png_image_finish_read(&png, nullptr, image.data, static_cast<png_int_32>(image.step[0]),
                             nullptr)) {
    const std::string why = png.message;
    png_image_free(&png);
    throw Error(path.string() + ": cannot read PNG: " + why);
  }
  return image;
}

}  // namespace mimic
