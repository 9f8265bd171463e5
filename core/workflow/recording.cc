#include "workflow/recording.h"

#include <cmath>
#include <memory>

#include <mimic/dataset.h>
#include <mimic/error.h>
#include <mimic/progress.h>
#include <mimic/stop.h>
#include <spdlog/spdlog.h>

#include "workflow/overlay.h"

namespace mimic {

RecordResult Record(Camera& camera, const std::string& camera_name, const RecordOptions& options) {
  if (options.every < 1) throw Error("record: 'every' must be >= 1, got " + std::to_string(options.every));
  if (options.frames < 0) throw Error("record: 'frames' must be >= 0 (0: no limit), got " + std::to_string(options.frames));
  if (!(options.seconds >= 0) || !std::isfinite(options.seconds)) {
    throw Error("record: 'seconds' must be a number >= 0 (0: no limit), got " + std::to_string(options.seconds));
  }
  if (options.skip < 0) throw Error("record: 'skip' must be >= 0");
  if (options.source.find_first_of(",\n\r") != std::string::npos) {
    throw Error("record: the camera name '" + options.source + "' must not contain a comma");
  }
  DatasetWriter writer(options.out, options.grid, "record");
  if (writer.frames() > 0) spdlog::info("record: appending to {} ({} frames)", options.out.string(), writer.frames());
  const CameraInfo info = camera.Info();
  RecordResult result;
  std::unique_ptr<VideoPipe> video;
  Progress progress("record", options.frames > 0 ? options.frames : 0);
  Frame frame;
  int64_t grabbed = 0;
  constexpr int kMaxTimeouts = 10;
  int timeouts_in_a_row = 0;
  for (int64_t i = 0; i < options.skip && !StopRequested(); ++i) {
    const Status s = camera.Grab(frame);
    if (s.code() == Status::Code::kEndOfStream) break;
    if (!s.ok()) throw Error("camera '" + camera_name + "': " + s.message());
  }
  while (!StopRequested()) {
    if (options.frames > 0 && result.written >= options.frames) break;
    const Status s = camera.Grab(frame);
    if (s.code() == Status::Code::kEndOfStream) {
      result.ended = true;
      break;
    }
    if (s.code() == Status::Code::kTimeout) {
      ++result.timeouts;
      if (++timeouts_in_a_row >= kMaxTimeouts) {
        throw Error("camera '" + camera_name + "': " + std::to_string(kMaxTimeouts) + " timeouts in a row: " + s.message());
      }
      spdlog::warn("camera '{}': {}", camera_name, s.message());
      continue;
    }
    if (!s.ok()) throw Error("camera '" + camera_name + "': " + s.message());
    timeouts_in_a_row = 0;
    if (frame.image.empty() || frame.image.type() != CV_8UC3) {
      throw Error("camera '" + camera_name + "' returned an image that is not 8-bit BGR");
    }
    if (options.seconds > 0 && frame.stamp_s > options.seconds) break;
    if (grabbed++ % options.every != 0) continue;
    writer.AddFrame(frame.image, frame.labels, options.source, frame.index, frame.stamp_s);
    ++result.written;
    if (!options.video.empty()) {
      if (!video) {
        video = std::make_unique<VideoPipe>(options.video, frame.image.cols, frame.image.rows,
                                            info.fps / static_cast<double>(options.every));
        if (!video->open()) spdlog::warn("record: ffmpeg is not installed; no video written");
      }
      video->Write(frame.image);
    }
    if (options.preview != nullptr) {
      cv::Mat view = Enlarge(frame.image, 480);
      DrawCaption(view, "REC " + std::to_string(writer.frames()) + " frames   q: stop");
      options.preview->Show(view);
      const ui::UiEvent e = options.preview->Wait(1);
      if (e.type == ui::UiEvent::Type::kClosed ||
          (e.type == ui::UiEvent::Type::kKey && (e.key == 'q' || e.key == 27))) {
        result.stopped = true;
        break;
      }
    }
    progress.Update(result.written, std::to_string(writer.frames()) + " in folder");
  }
  progress.Finish();
  if (StopRequested()) result.stopped = true;
  writer.WriteManifest();
  result.total = static_cast<int64_t>(writer.frames());
  if (video && video->open()) {
    result.video = video->Close();
    if (!result.video) {
      // The frames are safe (each PNG and its row are on disk); the video is not: an MP4 without
      // its index does not play, so none is left behind.
      std::error_code ec;
      const bool file = std::filesystem::is_regular_file(std::filesystem::symlink_status(options.video, ec));
      if (file) std::filesystem::remove(options.video, ec);
      throw Error("record: the video " + options.video.string() + " could not be written: " + video->error() +
                  " (a full disk or a file size limit? ffmpeg's message is above)" +
                  std::string(file ? "; it is removed" : "") + "; the " +
                  std::to_string(result.total) + " frames are kept in " + options.out.string() +
                  " (free some space and record the video again)");
    }
  }
  return result;
}

}  // namespace mimic
