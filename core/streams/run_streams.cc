#include "streams/run_streams.h"

#include <chrono>
#include <thread>

#include <mimic/stop.h>
#include <spdlog/spdlog.h>

#include "host/streams.h"
#include "streams/foxglove_server.h"
#include "streams/mcap_writer.h"

namespace mimic {

RunStreams::RunStreams(const RunStreamOptions& options) : options_(options) {
  if (options.live_port < 0) return;
  FoxgloveServer::Options o;
  o.address = options.live_address;
  o.port = options.live_port;
  live_ = std::make_shared<FoxgloveServer>(o);
  spdlog::info("live view: ws://{}:{} (Foxglove: Open connection -> Foxglove WebSocket)", options.live_address,
               live_->port());
  StreamBus::Global().Attach(live_);
  if (options.live_wait_s > 0) {
    spdlog::info("live view: waiting up to {} s for a viewer", options.live_wait_s);
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(options.live_wait_s);
    while (live_->viewers() == 0 && !StopRequested() && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
}

RunStreams::~RunStreams() { Close(); }

void RunStreams::Open(const std::filesystem::path& run_dir) {
  if (!options_.record_mcap) return;
  std::filesystem::path path = run_dir / "streams.mcap";
  for (int k = 2; std::filesystem::exists(path); ++k) path = run_dir / ("streams-" + std::to_string(k) + ".mcap");
  McapSink::Options o;
  o.image_every = options_.image_every;
  StreamBus::Global().Attach(std::make_shared<McapSink>(path, o));
  spdlog::info("recording the streams into {}", path.string());
}

void RunStreams::Close() { StreamBus::Global().CloseAll(); }

}  // namespace mimic
