// MCAP files (https://mcap.dev/spec): the format Foxglove, Rerun and rosbag2 read. McapWriter
// writes one: magic, header, zstd-compressed chunks of schema, channel and message records, each
// chunk followed by its message indexes, then the summary (schemas, channels, statistics, chunk
// indexes), summary offsets and the footer. CRC32 of every chunk's records (zlib).
//
// Crash safety: each chunk is written and flushed to the file when it fills up (chunk_bytes of
// records, uncompressed) or is older than chunk_seconds; a process killed mid-run leaves every
// finished chunk readable by a streaming reader (`mcap recover` rebuilds the index), only the
// summary and the last chunk are missing.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "host/streams.h"

namespace mimic {

class McapWriter {
 public:
  struct Options {
    size_t chunk_bytes = 1 << 20;  // records per chunk, uncompressed
    double chunk_seconds = 2.0;    // of log time: a chunk is written at least this often
    int zstd_level = 3;            // 0: no compression
    std::string library = "mimic";
  };
  // Creates (replaces) `path` and writes its header; throws mimic::Error naming the file.
  McapWriter(const std::filesystem::path& path, const Options& options);
  ~McapWriter();  // Close()
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  uint16_t AddChannel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding);
  void Write(uint16_t channel_id, uint64_t log_time_ns, std::string_view data);
  // Writes the last chunk, the summary and the footer; the file is complete. Idempotent.
  void Close();

  uint64_t messages() const { return message_count_; }
  uint64_t bytes() const { return offset_; }

 private:
  void FlushChunk();
  void Raw(const std::string& bytes);

  std::filesystem::path path_;
  Options options_;
  std::FILE* file_ = nullptr;
  uint64_t offset_ = 0;  // bytes written so far
  // The open chunk.
  std::string chunk_;
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_;  // channel -> (time, offset)
  // For the summary.
  std::vector<std::string> schema_records_, channel_records_, chunk_index_records_;
  std::map<uint16_t, uint64_t> channel_counts_;
  uint64_t message_count_ = 0, first_time_ = 0, last_time_ = 0;
  uint32_t chunk_count_ = 0;
  std::map<uint16_t, uint32_t> sequence_;
  void* zstd_ = nullptr;
};

// The bus's streams into an MCAP file (the run folder's streams.mcap). Camera images are kept
// one in `image_every` per channel (the numeric streams all): a main job's every frame would
// take ~100 MB.
class McapSink : public StreamSink {
 public:
  struct Options {
    int image_every = 5;
    McapWriter::Options writer;
  };
  McapSink(const std::filesystem::path& path, const Options& options);
  void Advertise(const StreamChannel& channel) override;
  void Write(const StreamChannel& channel, uint64_t log_time_ns, std::string_view data) override;
  void Close() override;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  Options options_;
  McapWriter writer_;
  std::map<std::string, uint16_t> schemas_;  // by name + schema text
  std::map<int, uint16_t> channels_;         // bus id -> MCAP id
  std::map<int, uint64_t> seen_;             // bus id -> messages offered
  std::vector<bool> image_;                  // by bus id
};

}  // namespace mimic
