// The stream bus: named channels, each with a schema, that the run publishes to while it runs
// (the learning loop's camera frames, joint states, actions, reward terms, episode metrics) and
// that sinks take in: the MCAP recording of the run folder and the Foxglove live view
// (core/streams). The host knows channels and bytes, never what a task or a plugin means by them.
//
// Cost: nothing when no sink is attached (publishers test active() before they format anything).
// With sinks, Publish hands the bytes to each sink in turn on the publisher's thread; a sink must
// not block (a live view queues, bounded, and drops and counts what a slow viewer cannot take).
// Threads: channels are declared and messages published from one thread at a time (the run's);
// sinks are attached and detached between stages.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace mimic {

struct StreamChannel {
  int id = 0;                  // 1, 2, ... in order of declaration
  std::string topic;           // "/train/joint_states"
  std::string encoding = "json";               // how each message is encoded
  std::string schema_name;     // "foxglove.CompressedImage", "mimic.JointState"
  std::string schema_encoding = "jsonschema";  // how `schema` is written
  std::string schema;          // the JSON schema of every message
};

// What takes the streams in. Lifecycle: attached -> Advertise(channel)* and Write(...)* in
// publication order (every channel declared before the sink was attached is advertised first)
// -> Close() -> detached.
class StreamSink {
 public:
  virtual ~StreamSink();
  virtual void Advertise(const StreamChannel& channel) = 0;
  // Whether this sink takes messages of `channel` now (a viewer subscribed to it); the
  // publisher may skip encoding a message nobody takes. Default: every channel.
  virtual bool Wants(const StreamChannel& channel) const;
  // `log_time_ns`: nanoseconds since the Unix epoch. Must not block.
  virtual void Write(const StreamChannel& channel, uint64_t log_time_ns, std::string_view data) = 0;
  virtual void Close();
};

class StreamBus {
 public:
  // The bus of this process (the run's).
  static StreamBus& Global();

  // True when a sink is attached: publishers format and publish only then.
  bool active() const { return sinks_count_.load(std::memory_order_relaxed) > 0; }
  // The channel of `topic`, declared on first use (the later schema arguments are ignored).
  const StreamChannel& Channel(const std::string& topic, const std::string& schema_name, const std::string& schema);
  // Whether any sink takes `channel` now.
  bool Wants(const StreamChannel& channel) const;
  void Publish(const StreamChannel& channel, uint64_t log_time_ns, std::string_view data);

  void Attach(std::shared_ptr<StreamSink> sink);
  // Closes and detaches every sink.
  void CloseAll();

  // What the run is doing now ("train_policy"), for publishers that name it in their messages.
  void SetStage(const std::string& stage);
  std::string stage() const;

  // Nanoseconds since the Unix epoch, now.
  static uint64_t NowNs();

 private:
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<StreamChannel>> channels_;
  std::vector<std::shared_ptr<StreamSink>> sinks_;
  std::atomic<int> sinks_count_{0};
  std::string stage_;
};

}  // namespace mimic
