// The H.264 encoder behind Mp4Writer, in a module of its own (lib/mimic/libmimic_video.so) that
// `mimic export` loads when it writes a video: FFmpeg's libraries would add ~300 ms and 200
// libraries to every start of `mimic` if the host linked them.
#include "export/mp4_writer.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <mimic/error.h>

namespace mimic {

namespace {
std::string AvError(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buf, sizeof buf);
  return buf;
}
}  // namespace

struct Impl {
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;
  bool open = false;

  void Drain(const std::string& where) {
    while (true) {
      const int r = avcodec_receive_packet(codec, packet);
      if (r == AVERROR(EAGAIN) || r == AVERROR_EOF) return;
      if (r < 0) throw Error(where + ": encoding: " + AvError(r));
      av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
      packet->stream_index = stream->index;
      const int w = av_interleaved_write_frame(format, packet);
      if (w < 0) throw Error(where + ": writing: " + AvError(w));
    }
  }
  ~Impl() {
    if (sws) sws_freeContext(sws);
    av_packet_free(&packet);
    av_frame_free(&frame);
    avcodec_free_context(&codec);
    if (format) {
      if (format->pb) avio_closep(&format->pb);
      avformat_free_context(format);
    }
  }
};

class LibavEncoder : public VideoEncoder {
 public:
  LibavEncoder(const std::filesystem::path& path, int width, int height, int fps, int gop, int crf);
  ~LibavEncoder() override {
    try {
      Close();
    } catch (...) {
    }
  }
  void Write(const cv::Mat& bgr) override;
  void Close() override;
  int width() const override { return width_; }
  int height() const override { return height_; }

 private:
  std::unique_ptr<Impl> impl_;
  std::filesystem::path path_;
  int width_, height_;
  int64_t frames_ = 0;
};

LibavEncoder::LibavEncoder(const std::filesystem::path& path, int width, int height, int fps, int gop, int crf)
    : impl_(std::make_unique<Impl>()), path_(path), width_(width & ~1), height_(height & ~1) {
  const std::string where = path.string();
  if (width_ < 2 || height_ < 2 || fps <= 0) throw Error(where + ": cannot encode " + std::to_string(width) + "x" + std::to_string(height) + " at " + std::to_string(fps) + " fps");
  Impl& m = *impl_;
  av_log_set_level(AV_LOG_ERROR);  // not libx264's statistics on every export
  int r = avformat_alloc_output_context2(&m.format, nullptr, "mp4", where.c_str());
  if (r < 0 || !m.format) throw Error(where + ": no MP4 muxer: " + AvError(r));
  const AVCodec* codec = avcodec_find_encoder_by_name("libx264");
  if (!codec) codec = avcodec_find_encoder(AV_CODEC_ID_H264);
  if (!codec) throw Error(where + ": libavcodec has no H.264 encoder (Debian's libavcodec59 has libx264)");
  m.stream = avformat_new_stream(m.format, nullptr);
  m.codec = avcodec_alloc_context3(codec);
  m.codec->width = width_;
  m.codec->height = height_;
  m.codec->time_base = AVRational{1, fps};
  m.codec->framerate = AVRational{fps, 1};
  m.codec->pix_fmt = AV_PIX_FMT_YUV420P;
  m.codec->gop_size = gop;
  m.codec->max_b_frames = 0;
  m.codec->thread_count = 1;  // the same bytes on every machine
  if (m.format->oformat->flags & AVFMT_GLOBALHEADER) m.codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  av_opt_set(m.codec->priv_data, "preset", "veryfast", 0);
  av_opt_set(m.codec->priv_data, "crf", std::to_string(crf).c_str(), 0);
  if ((r = avcodec_open2(m.codec, codec, nullptr)) < 0) throw Error(where + ": cannot open the H.264 encoder: " + AvError(r));
  avcodec_parameters_from_context(m.stream->codecpar, m.codec);
  m.stream->time_base = m.codec->time_base;
  m.stream->avg_frame_rate = m.codec->framerate;
  if ((r = avio_open(&m.format->pb, where.c_str(), AVIO_FLAG_WRITE)) < 0) throw Error(where + ": cannot create: " + AvError(r));
  if ((r = avformat_write_header(m.format, nullptr)) < 0) throw Error(where + ": MP4 header: " + AvError(r));
  m.frame = av_frame_alloc();
  m.frame->format = AV_PIX_FMT_YUV420P;
  m.frame->width = width_;
  m.frame->height = height_;
  if (av_frame_get_buffer(m.frame, 0) < 0) throw Error(where + ": out of memory");
  m.packet = av_packet_alloc();
  m.sws = sws_getContext(width_, height_, AV_PIX_FMT_BGR24, width_, height_, AV_PIX_FMT_YUV420P, SWS_BICUBIC, nullptr,
                         nullptr, nullptr);
  m.open = true;
}

void LibavEncoder::Write(const cv::Mat& bgr) {
  Impl& m = *impl_;
  if (!m.open) throw Error(path_.string() + ": written after Close");
  if (bgr.type() != CV_8UC3 || bgr.cols < width_ || bgr.rows < height_) {
    throw Error(path_.string() + ": a frame of " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                ", the video is " + std::to_string(width_) + "x" + std::to_string(height_));
  }
  av_frame_make_writable(m.frame);
  const uint8_t* src[1] = {bgr.data};
  const int stride[1] = {int(bgr.step[0])};
  sws_scale(m.sws, src, stride, 0, height_, m.frame->data, m.frame->linesize);
  m.frame->pts = frames_++;
  const int r = avcodec_send_frame(m.codec, m.frame);
  if (r < 0) throw Error(path_.string() + ": encoding: " + AvError(r));
  m.Drain(path_.string());
}

void LibavEncoder::Close() {
  Impl& m = *impl_;
  if (!m.open) return;
  m.open = false;
  avcodec_send_frame(m.codec, nullptr);
  m.Drain(path_.string());
  const int r = av_write_trailer(m.format);
  avio_closep(&m.format->pb);
  if (r < 0) throw Error(path_.string() + ": MP4 trailer: " + AvError(r));
}

}  // namespace mimic

extern "C" __attribute__((visibility("default"))) mimic::VideoEncoder* mimic_video_mp4_create(
    const char* path, int width, int height, int fps, int gop, int crf) {
  return new mimic::LibavEncoder(path, width, height, fps, gop, crf);
}
