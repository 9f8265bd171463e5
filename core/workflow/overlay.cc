#include "workflow/overlay.h"

#include <pthread.h>
#include <sys/wait.h>

#include <csignal>

#include <cstdlib>

#include <algorithm>

#include <mimic/error.h>
#include <opencv2/imgproc.hpp>

namespace mimic {

cv::Mat Enlarge(const cv::Mat& frame, int min_side) {
  const int side = std::max(frame.cols, frame.rows);
  const int factor = side >= min_side ? 1 : (min_side + side - 1) / side;
  cv::Mat out;
  if (factor == 1) {
    out = frame.clone();
  } else {
    cv::resize(frame, out, cv::Size(), factor, factor, cv::INTER_NEAREST);
  }
  return out;
}

void DrawGrid(cv::Mat& image, int grid) {
  const cv::Scalar colour(0, 230, 255);  // yellow: apart from skin, sky and grey tables
  for (int i = 1; i < grid; ++i) {
    const int x = image.cols * i / grid;
    const int y = image.rows * i / grid;
    cv::line(image, {x, 0}, {x, image.rows - 1}, colour, 1);
    cv::line(image, {0, y}, {image.cols - 1, y}, colour, 1);
  }
}

void DrawEstimate(cv::Mat& image, const Estimate& e) {
  if (e.grid <= 0 || e.probs.size() != size_t(e.grid) * e.grid) return;
  cv::Mat shade = image.clone();
  for (int cell = 0; cell < e.grid * e.grid; ++cell) {
    const int col = cell % e.grid, row = cell / e.grid;
    const cv::Rect r(image.cols * col / e.grid, image.rows * row / e.grid,
                     image.cols * (col + 1) / e.grid - image.cols * col / e.grid,
                     image.rows * (row + 1) / e.grid - image.rows * row / e.grid);
    cv::rectangle(shade, r, cv::Scalar(255, 80, 0), cv::FILLED);
    cv::Mat roi_out = image(r), roi_shade = shade(r);
    const double alpha = 0.6 * std::clamp<double>(e.probs[cell], 0.0, 1.0);
    cv::addWeighted(roi_shade, alpha, roi_out, 1.0 - alpha, 0.0, roi_out);
    if (cell == e.cell) cv::rectangle(image, r, cv::Scalar(255, 80, 0), 2);
  }
  if (e.found()) {
    const cv::Point p(int(e.point.u * image.cols), int(e.point.v * image.rows));
    cv::drawMarker(image, p, cv::Scalar(255, 255, 0), cv::MARKER_CROSS,
                   std::max(8, image.cols / 20), 2);
  }
}

void DrawLabel(cv::Mat& image, const Label& label) {
  if (!label.visible) return;
  const cv::Scalar colour =
      label.kind == LabelKind::kHand ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 140, 255);
  const cv::Point p(int(label.point.u * image.cols), int(label.point.v * image.rows));
  cv::circle(image, p, std::max(5, image.cols / 30), colour, 2);
}

void DrawCaption(cv::Mat& image, const std::string& text) {
  const double scale = std::max(0.35, image.cols / 700.0);
  cv::putText(image, text, {4, int(16 * scale / 0.5)}, cv::FONT_HERSHEY_SIMPLEX, scale,
              cv::Scalar(0, 0, 0), 3);
  cv::putText(image, text, {4, int(16 * scale / 0.5)}, cv::FONT_HERSHEY_SIMPLEX, scale,
              cv::Scalar(255, 255, 255), 1);
}

cv::Mat ContactSheet(const std::vector<cv::Mat>& images, int columns) {
  if (images.empty()) return {};
  const int w = images[0].cols, h = images[0].rows;
  columns = std::max(1, std::min<int>(columns, images.size()));
  const int rows = (int(images.size()) + columns - 1) / columns;
  cv::Mat sheet(rows * h, columns * w, images[0].type(), cv::Scalar::all(40));
  for (size_t i = 0; i < images.size(); ++i) {
    images[i].copyTo(sheet(cv::Rect(int(i % columns) * w, int(i / columns) * h, w, h)));
  }
  return sheet;
}

namespace {

// The host blocks SIGINT and SIGTERM in its threads (core/cli/main.cc), and a child inherits the
// mask across exec: unblocked in this thread while it starts one, so that ffmpeg answers them
// as any process does (Ctrl-C on the terminal's process group, mpirun's or Slurm's SIGTERM).
class ChildSignals {
 public:
  ChildSignals() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    pthread_sigmask(SIG_UNBLOCK, &set_, &old_);
  }
  ~ChildSignals() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
  ChildSignals(const ChildSignals&) = delete;
  ChildSignals& operator=(const ChildSignals&) = delete;

 private:
  sigset_t set_, old_;
};

}  // namespace

VideoPipe::VideoPipe(const std::filesystem::path& path, int width, int height, double fps)
    : path_(path), width_(width), height_(height) {
  if (std::system("command -v ffmpeg > /dev/null 2>&1") != 0) {
    error_ = "no ffmpeg on the PATH (scripts/setup installs it: apt-get install ffmpeg)";
    return;
  }
  // -xerror: without it ffmpeg 5 exits 0 when the MP4's trailer (its index) cannot be written.
  const std::string cmd = "ffmpeg -y -xerror -loglevel error -f rawvideo -pix_fmt bgr24 -s " + std::to_string(width) + "x" +
                          std::to_string(height) + " -r " + std::to_string(fps) +
                          " -i - -pix_fmt yuv420p -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' '" + path.string() + "'";
  const ChildSignals child_signals;  // (not around std::system: it ignores SIGINT meanwhile)
  pipe_ = ::popen(cmd.c_str(), "w");
}

VideoPipe::~VideoPipe() { Close(); }

void VideoPipe::Write(const cv::Mat& frame) {
  if (!pipe_ || write_failed_ || frame.cols != width_ || frame.rows != height_ || frame.type() != CV_8UC3) return;
  const size_t row = size_t(frame.cols) * frame.elemSize();
  bool ok = true;
  if (frame.isContinuous()) {
    ok = std::fwrite(frame.data, 1, row * frame.rows, pipe_) == row * frame.rows;
  } else {
    for (int r = 0; r < frame.rows && ok; ++r) ok = std::fwrite(frame.ptr(r), 1, row, pipe_) == row;
  }
  // A short write: ffmpeg has exited (its error is on stderr); Close() says so.
  if (ok) ++frames_; else write_failed_ = true;
}

bool VideoPipe::Close() {
  if (!pipe_) {
    if (error_.empty()) error_ = "ffmpeg could not be started";
    return false;
  }
  const int rc = ::pclose(pipe_);
  pipe_ = nullptr;
  if (rc != 0 || write_failed_) {
    error_ = "ffmpeg failed" + std::string(WIFEXITED(rc) ? " (exit status " + std::to_string(WEXITSTATUS(rc)) + ")" : "") +
             (write_failed_ ? " after " + std::to_string(frames_) + " frames" : "");
    return false;
  }
  std::string why;
  const std::optional<int64_t> n = Mp4FrameCount(path_, why);
  if (!n) {
    error_ = why;
    return false;
  }
  if (*n != frames_) {
    error_ = "its index lists " + std::to_string(*n) + " frames, " + std::to_string(frames_) + " were written";
    return false;
  }
  return true;
}

namespace {

uint64_t BigEndian(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  return v;
}

struct Box {
  std::string type;
  size_t begin = 0, end = 0;  // the payload, in the buffer
};

// The boxes that tile buf[begin, end); false when one runs past `end`.
bool Children(const std::string& buf, size_t begin, size_t end, std::vector<Box>& out) {
  out.clear();
  const auto* p = reinterpret_cast<const unsigned char*>(buf.data());
  for (size_t at = begin; at < end;) {
    if (end - at < 8) return false;
    uint64_t size = BigEndian(p + at, 4);
    size_t header = 8;
    if (size == 1) {
      if (end - at < 16) return false;
      size = BigEndian(p + at + 8, 8);
      header = 16;
    } else if (size == 0) {
      size = end - at;
    }
    if (size < header || size > end - at) return false;
    out.push_back({buf.substr(at + 4, 4), at + header, at + size});
    at += size;
  }
  return true;
}

const Box* Find(const std::vector<Box>& boxes, const char* type) {
  for (const Box& b : boxes) {
    if (b.type == type) return &b;
  }
  return nullptr;
}

}  // namespace

std::optional<int64_t> Mp4FrameCount(const std::filesystem::path& path, std::string& why) {
  std::error_code ec;
  const uintmax_t file_size = std::filesystem::file_size(path, ec);
  if (ec || !std::filesystem::is_regular_file(path, ec)) {
    why = "it is not a regular file";
    return std::nullopt;
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    why = "it cannot be opened";
    return std::nullopt;
  }
  // The top-level boxes (ftyp, mdat, moov, ...) must tile the file exactly.
  uint64_t at = 0, moov_at = 0, moov_size = 0;
  bool moov = false;
  while (at < file_size) {
    unsigned char h[16];
    if (file_size - at < 8 || std::fseek(f, long(at), SEEK_SET) != 0 || std::fread(h, 1, 8, f) != 8) break;
    uint64_t size = BigEndian(h, 4);
    uint64_t header = 8;
    if (size == 1) {
      if (file_size - at < 16 || std::fread(h + 8, 1, 8, f) != 8) break;
      size = BigEndian(h + 8, 8);
      header = 16;
    } else if (size == 0) {
      size = file_size - at;
    }
    if (size < header || size > file_size - at) {
      why = "it is truncated: its '" + std::string(reinterpret_cast<char*>(h) + 4, 4) + "' box at byte " +
            std::to_string(at) + " needs " + std::to_string(size) + " bytes, " + std::to_string(file_size - at) +
            " are left";
      std::fclose(f);
      return std::nullopt;
    }
    if (std::string(reinterpret_cast<char*>(h) + 4, 4) == "moov") {
      moov = true;
      moov_at = at + header;
      moov_size = size - header;
    }
    at += size;
  }
  if (at < file_size) {
    why = "it is truncated after byte " + std::to_string(at) + " of " + std::to_string(file_size);
    std::fclose(f);
    return std::nullopt;
  }
  constexpr uint64_t kMaxIndex = uint64_t(256) << 20;
  if (!moov || moov_size > kMaxIndex) {
    why = moov ? "its index ('moov') is larger than 256 MiB" : "it has no index ('moov' box): the file was not finished";
    std::fclose(f);
    return std::nullopt;
  }
  std::string buf(moov_size, '\0');
  const bool read = std::fseek(f, long(moov_at), SEEK_SET) == 0 && std::fread(buf.data(), 1, buf.size(), f) == buf.size();
  std::fclose(f);
  std::vector<Box> tracks, level;
  if (!read || !Children(buf, 0, buf.size(), tracks)) {
    why = "its index ('moov') is damaged";
    return std::nullopt;
  }
  const auto* bytes = reinterpret_cast<const unsigned char*>(buf.data());
  for (const Box& trak : tracks) {
    if (trak.type != "trak") continue;
    // trak/mdia: the handler says 'vide', minf/stbl/stsz (or stz2) counts the samples.
    if (!Children(buf, trak.begin, trak.end, level)) continue;
    const Box* mdia = Find(level, "mdia");
    if (!mdia || !Children(buf, mdia->begin, mdia->end, level)) continue;
    const Box* hdlr = Find(level, "hdlr");
    const Box* minf = Find(level, "minf");
    if (!hdlr || hdlr->end - hdlr->begin < 12 || buf.compare(hdlr->begin + 8, 4, "vide") != 0 || !minf) continue;
    const Box minf_box = *minf;
    if (!Children(buf, minf_box.begin, minf_box.end, level)) continue;
    const Box* stbl = Find(level, "stbl");
    if (!stbl) continue;
    const Box stbl_box = *stbl;
    if (!Children(buf, stbl_box.begin, stbl_box.end, level)) continue;
    const Box* stsz = Find(level, "stsz");
    if (!stsz) stsz = Find(level, "stz2");
    if (!stsz || stsz->end - stsz->begin < 12) continue;
    return static_cast<int64_t>(BigEndian(bytes + stsz->begin + 8, 4));
  }
  why = "its index ('moov') has no video track";
  return std::nullopt;
}

}  // namespace mimic
