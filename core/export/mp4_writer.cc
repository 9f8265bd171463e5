#include "export/mp4_writer.h"

#include <dlfcn.h>

#include <cstdlib>

#include <mimic/error.h>

namespace mimic {

namespace fs = std::filesystem;

namespace {

fs::path ModulePath() {
  if (const char* env = std::getenv("MIMIC_VIDEO_MODULE"); env != nullptr && *env != '\0') return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  // <prefix>/bin/mimic -> <prefix>/lib/mimic/libmimic_video.so (the plugins' parent folder)
  return (exe.parent_path() / MIMIC_PLUGIN_DIR_FROM_BIN).parent_path() / "libmimic_video.so";
}

}  // namespace

Mp4Writer::Mp4Writer(const fs::path& path, int width, int height, int fps, int gop, int crf) {
  const fs::path module = ModulePath();
  void* handle = ::dlopen(module.c_str(), RTLD_NOW | RTLD_LOCAL);  // kept for the process
  if (handle == nullptr) {
    const char* why = ::dlerror();
    throw Error(path.string() + ": cannot load the video module " + module.string() + ": " + (why ? why : "unknown error"));
  }
  using Create = VideoEncoder* (*)(const char*, int, int, int, int, int);
  auto create = reinterpret_cast<Create>(::dlsym(handle, "mimic_video_mp4_create"));
  if (create == nullptr) throw Error(module.string() + ": has no mimic_video_mp4_create");
  encoder_.reset(create(path.c_str(), width, height, fps, gop, crf));
}

Mp4Writer::~Mp4Writer() = default;

void Mp4Writer::Write(const cv::Mat& bgr) {
  encoder_->Write(bgr);
  ++frames_;
}

void Mp4Writer::Close() { encoder_->Close(); }

}  // namespace mimic
