#include "streams/mcap_writer.h"

#include <zlib.h>
#include <zstd.h>

#include <cstring>

#include <mimic/error.h>
#include <spdlog/spdlog.h>

namespace mimic {

namespace {

constexpr char kMagic[] = "\x89MCAP0\r\n";
enum Op : uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
  kMessageIndex = 0x07, kChunkIndex = 0x08, kStatistics = 0x0B, kSummaryOffset = 0x0E, kDataEnd = 0x0F,
};

// Little-endian fields, as the spec's Serialization section says.
void U8(std::string& s, uint8_t v) { s.push_back(char(v)); }
void U16(std::string& s, uint16_t v) { for (int i = 0; i < 2; ++i) s.push_back(char((v >> (8 * i)) & 0xff)); }
void U32(std::string& s, uint32_t v) { for (int i = 0; i < 4; ++i) s.push_back(char((v >> (8 * i)) & 0xff)); }
void U64(std::string& s, uint64_t v) { for (int i = 0; i < 8; ++i) s.push_back(char((v >> (8 * i)) & 0xff)); }
void Str(std::string& s, std::string_view v) {
  U32(s, uint32_t(v.size()));
  s.append(v.data(), v.size());
}
// <opcode><uint64 length><content>
std::string Record(uint8_t op, const std::string& content) {
  std::string r;
  r.reserve(content.size() + 9);
  U8(r, op);
  U64(r, content.size());
  r += content;
  return r;
}

uint32_t Crc32(const std::string& bytes) {
  return uint32_t(crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(bytes.data()), uInt(bytes.size())));
}

}  // namespace

McapWriter::McapWriter(const std::filesystem::path& path, const Options& options) : path_(path), options_(options) {
  file_ = std::fopen(path.string().c_str(), "wb");
  if (file_ == nullptr) throw Error(path.string() + ": cannot create the MCAP recording: " + std::strerror(errno));
  if (options_.zstd_level > 0) zstd_ = ZSTD_createCCtx();
  Raw(std::string(kMagic, 8));
  std::string header;
  Str(header, "");  // no well-known profile: JSON messages with JSON schemas
  Str(header, options_.library);
  Raw(Record(kHeader, header));
  std::fflush(file_);
}

McapWriter::~McapWriter() {
  try {
    Close();
  } catch (const std::exception& e) {
    spdlog::warn("{}", e.what());
  }
}

void McapWriter::Raw(const std::string& bytes) {
  if (bytes.empty()) return;
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    throw Error(path_.string() + ": cannot write the MCAP recording: " + std::strerror(errno));
  }
  offset_ += bytes.size();
}

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding, const std::string& data) {
  const uint16_t id = uint16_t(schema_records_.size() + 1);
  std::string s;
  U16(s, id);
  Str(s, name);
  Str(s, encoding);
  Str(s, data);
  schema_records_.push_back(Record(kSchema, s));
  chunk_ += schema_records_.back();
  return id;
}

uint16_t McapWriter::AddChannel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding) {
  const uint16_t id = uint16_t(channel_records_.size() + 1);
  std::string c;
  U16(c, id);
  U16(c, schema_id);
  Str(c, topic);
  Str(c, message_encoding);
  U32(c, 0);  // metadata: an empty map
  channel_records_.push_back(Record(kChannel, c));
  chunk_ += channel_records_.back();
  channel_counts_[id] = 0;
  return id;
}

void McapWriter::Write(uint16_t channel_id, uint64_t log_time_ns, std::string_view data) {
  if (file_ == nullptr) return;
  if (!chunk_has_messages_) {
    chunk_start_ = chunk_end_ = log_time_ns;
    chunk_has_messages_ = true;
  }
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  U8(chunk_, kMessage);
  U64(chunk_, 2 + 4 + 8 + 8 + data.size());
  U16(chunk_, channel_id);
  U32(chunk_, sequence_[channel_id]++);
  U64(chunk_, log_time_ns);
  U64(chunk_, log_time_ns);  // publish time: the same
  chunk_.append(data.data(), data.size());
  if (message_count_ == 0) first_time_ = last_time_ = log_time_ns;
  first_time_ = std::min(first_time_, log_time_ns);
  last_time_ = std::max(last_time_, log_time_ns);
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_bytes ||
      double(chunk_end_ - chunk_start_) * 1e-9 >= options_.chunk_seconds) {
    FlushChunk();
  }
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) return;
  std::string compressed;
  const char* compression = "";
  if (zstd_ != nullptr) {
    compressed.resize(ZSTD_compressBound(chunk_.size()));
    const size_t n = ZSTD_compressCCtx(static_cast<ZSTD_CCtx*>(zstd_), compressed.data(), compressed.size(),
                                       chunk_.data(), chunk_.size(), options_.zstd_level);
    if (ZSTD_isError(n)) throw Error(path_.string() + ": zstd: " + ZSTD_getErrorName(n));
    compressed.resize(n);
    compression = "zstd";
  }
  const std::string& records = zstd_ != nullptr ? compressed : chunk_;
  std::string c;
  U64(c, chunk_has_messages_ ? chunk_start_ : 0);
  U64(c, chunk_has_messages_ ? chunk_end_ : 0);
  U64(c, chunk_.size());
  U32(c, Crc32(chunk_));
  Str(c, compression);
  U64(c, records.size());
  c += records;
  const uint64_t chunk_offset = offset_;
  const std::string chunk_record = Record(kChunk, c);
  Raw(chunk_record);
  // One message index per channel with messages in the chunk.
  std::string offsets;
  const uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string m;
    U16(m, channel);
    U32(m, uint32_t(entries.size() * 16));
    for (const auto& [time, at] : entries) {
      U64(m, time);
      U64(m, at);
    }
    U16(offsets, channel);
    U64(offsets, offset_);
    Raw(Record(kMessageIndex, m));
  }
  std::string ci;
  U64(ci, chunk_has_messages_ ? chunk_start_ : 0);
  U64(ci, chunk_has_messages_ ? chunk_end_ : 0);
  U64(ci, chunk_offset);
  U64(ci, chunk_record.size());
  U32(ci, uint32_t(offsets.size()));
  ci += offsets;
  U64(ci, offset_ - index_start);
  Str(ci, compression);
  U64(ci, records.size());
  U64(ci, chunk_.size());
  chunk_index_records_.push_back(Record(kChunkIndex, ci));
  ++chunk_count_;
  std::fflush(file_);
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
}

void McapWriter::Close() {
  if (file_ == nullptr) return;
  FlushChunk();
  std::string end;
  U32(end, 0);  // the data section's CRC: not computed (every chunk has its own)
  Raw(Record(kDataEnd, end));
  const uint64_t summary_start = offset_;
  std::vector<std::tuple<uint8_t, uint64_t, uint64_t>> groups;
  auto group = [&](uint8_t op, const std::vector<std::string>& records) {
    if (records.empty()) return;
    const uint64_t start = offset_;
    for (const std::string& r : records) Raw(r);
    groups.emplace_back(op, start, offset_ - start);
  };
  group(kSchema, schema_records_);
  group(kChannel, channel_records_);
  std::string st;
  U64(st, message_count_);
  U16(st, uint16_t(schema_records_.size()));
  U32(st, uint32_t(channel_records_.size()));
  U32(st, 0);  // attachments
  U32(st, 0);  // metadata
  U32(st, chunk_count_);
  U64(st, message_count_ ? first_time_ : 0);
  U64(st, message_count_ ? last_time_ : 0);
  U32(st, uint32_t(channel_counts_.size() * 10));
  for (const auto& [channel, count] : channel_counts_) {
    U16(st, channel);
    U64(st, count);
  }
  group(kStatistics, {Record(kStatistics, st)});
  group(kChunkIndex, chunk_index_records_);
  const uint64_t summary_offset_start = offset_;
  for (const auto& [op, start, length] : groups) {
    std::string so;
    U8(so, op);
    U64(so, start);
    U64(so, length);
    Raw(Record(kSummaryOffset, so));
  }
  std::string footer;
  U64(footer, summary_start);
  U64(footer, summary_offset_start);
  U32(footer, 0);  // summary CRC: not computed
  Raw(Record(kFooter, footer));
  Raw(std::string(kMagic, 8));
  std::fclose(file_);
  file_ = nullptr;
  if (zstd_ != nullptr) ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(zstd_));
  zstd_ = nullptr;
}

McapSink::McapSink(const std::filesystem::path& path, const Options& options)
    : path_(path), options_(options), writer_(path, options.writer) {}

void McapSink::Advertise(const StreamChannel& channel) {
  const std::string key = channel.schema_name + '\n' + channel.schema;
  auto it = schemas_.find(key);
  if (it == schemas_.end()) {
    it = schemas_.emplace(key, writer_.AddSchema(channel.schema_name, channel.schema_encoding, channel.schema)).first;
  }
  channels_[channel.id] = writer_.AddChannel(it->second, channel.topic, channel.encoding);
  if (image_.size() <= size_t(channel.id)) image_.resize(size_t(channel.id) + 1, false);
  image_[size_t(channel.id)] = channel.schema_name == "foxglove.CompressedImage";
}

void McapSink::Write(const StreamChannel& channel, uint64_t log_time_ns, std::string_view data) {
  const auto it = channels_.find(channel.id);
  if (it == channels_.end()) return;
  const uint64_t n = seen_[channel.id]++;
  if (image_[size_t(channel.id)] && options_.image_every > 1 && n % uint64_t(options_.image_every) != 0) return;
  writer_.Write(it->second, log_time_ns, data);
}

void McapSink::Close() {
  writer_.Close();
  spdlog::info("recording: {} ({} messages, {:.1f} MB)", path_.string(), writer_.messages(), double(writer_.bytes()) / 1e6);
}

}  // namespace mimic
