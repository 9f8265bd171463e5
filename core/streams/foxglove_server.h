// The live view: the stream bus served over the Foxglove WebSocket protocol
// (subprotocol foxglove.websocket.v1, github.com/foxglove/ws-protocol docs/spec.md), for Foxglove
// (Open connection -> Foxglove WebSocket -> ws://127.0.0.1:PORT) or any client of the protocol.
// Boost.Beast (Debian's Boost) on one thread of its own.
//
// On connection a viewer gets serverInfo and an advertise of every channel (new channels are
// advertised as they appear); it subscribes and unsubscribes by channel; each message it takes
// is a binary Message Data frame (opcode 0x01, subscription id, receive time in ns, the JSON).
// A slow or vanished viewer never slows the run: each has a bounded queue (max_messages,
// max_bytes); what does not fit is dropped and counted. Nothing is encoded for a channel no
// viewer subscribes to.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "host/streams.h"

namespace mimic {

class FoxgloveServer : public StreamSink {
 public:
  struct Options {
    std::string address = "127.0.0.1";  // loopback: only this machine's viewers
    int port = 8765;                    // 0: any free port (see port())
    size_t max_messages = 1024;         // per viewer, queued and not yet sent
    size_t max_bytes = 16 << 20;
  };
  // Listens at once; throws mimic::Error naming the address and port when it cannot.
  explicit FoxgloveServer(const Options& options);
  ~FoxgloveServer() override;

  int port() const { return port_; }
  void Advertise(const StreamChannel& channel) override;
  bool Wants(const StreamChannel& channel) const override;
  void Write(const StreamChannel& channel, uint64_t log_time_ns, std::string_view data) override;
  void Close() override;

  uint64_t sent() const { return sent_.load(); }        // message frames handed to viewers' queues
  uint64_t dropped() const { return dropped_.load(); }  // frames a full queue refused
  uint64_t viewers() const { return viewers_.load(); }  // connections so far
  uint64_t subscriptions() const { return subscriptions_.load(); }  // subscriptions made so far

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  int port_ = 0;
  static constexpr int kMaxChannels = 4096;
  std::array<std::atomic<int>, kMaxChannels> subscribers_{};  // by channel id
  std::atomic<uint64_t> sent_{0}, dropped_{0}, viewers_{0}, subscriptions_{0};
  bool closed_ = false;
  friend struct FoxgloveSession;
};

}  // namespace mimic
