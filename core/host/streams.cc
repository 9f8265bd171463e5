#include "host/streams.h"

#include <chrono>

namespace mimic {

StreamSink::~StreamSink() = default;
bool StreamSink::Wants(const StreamChannel&) const { return true; }
void StreamSink::Close() {}

StreamBus& StreamBus::Global() {
  static StreamBus bus;
  return bus;
}

const StreamChannel& StreamBus::Channel(const std::string& topic, const std::string& schema_name,
                                        const std::string& schema) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& c : channels_) {
    if (c->topic == topic) return *c;
  }
  auto c = std::make_unique<StreamChannel>();
  c->id = int(channels_.size()) + 1;
  c->topic = topic;
  c->schema_name = schema_name;
  c->schema = schema;
  channels_.push_back(std::move(c));
  for (const auto& s : sinks_) s->Advertise(*channels_.back());
  return *channels_.back();
}

bool StreamBus::Wants(const StreamChannel& channel) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& s : sinks_) {
    if (s->Wants(channel)) return true;
  }
  return false;
}

void StreamBus::Publish(const StreamChannel& channel, uint64_t log_time_ns, std::string_view data) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& s : sinks_) {
    if (s->Wants(channel)) s->Write(channel, log_time_ns, data);
  }
}

void StreamBus::Attach(std::shared_ptr<StreamSink> sink) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& c : channels_) sink->Advertise(*c);
  sinks_.push_back(std::move(sink));
  sinks_count_.store(int(sinks_.size()), std::memory_order_relaxed);
}

void StreamBus::CloseAll() {
  std::vector<std::shared_ptr<StreamSink>> sinks;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    sinks.swap(sinks_);
    sinks_count_.store(0, std::memory_order_relaxed);
  }
  for (const auto& s : sinks) s->Close();
}

void StreamBus::SetStage(const std::string& stage) {
  std::lock_guard<std::mutex> lock(mutex_);
  stage_ = stage;
}

std::string StreamBus::stage() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stage_;
}

uint64_t StreamBus::NowNs() {
  return uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count());
}

}  // namespace mimic
