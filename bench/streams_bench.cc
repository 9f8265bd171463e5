// What the stream bus's sinks cost the learning loop (issue 23's targets: the live view <= 5% of
// the loop's rate with a viewer subscribed to every stream, 0% with none; the MCAP recording
// <= 10%). The loop of bench/loop_bench.cc (sim_camera 64x64 -> imitation_cnn -> ddpg -> bullet
// arm, two joints as configs/push_button.yaml, no learning), one 150-step episode per
// iteration, with:
//   /0  no sink (the bus is idle: nothing is formatted)
//   /1  the live view with one viewer, in this process, subscribed to every channel and reading
//   /2  the MCAP recording (zstd) into a temporary file
// CPU time is the loop thread's (Google Benchmark's default): what the sinks cost the loop itself;
// the live view's own thread and the viewer are not in it. Run with LP_NUM_THREADS=0.
#include <benchmark/benchmark.h>

#include "bench_world.h"

#include <atomic>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <mimic/demonstration.h>
#include <nlohmann/json.hpp>

#include "host/pipeline.h"
#include "host/registry.h"
#include "host/runner.h"
#include "host/streams.h"
#include "host/validate.h"
#include "streams/foxglove_server.h"
#include "streams/mcap_writer.h"
#include "workflow/episode_loop.h"
#include "workflow/loop_streams.h"
#include "workflow/stages.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;
namespace beast = boost::beast;
namespace net = boost::asio;

using bench::World;

std::unique_ptr<World> MakeWorld() { return bench::MakeWorld("streams_bench", "joints: [shoulder_yaw, shoulder_pitch], hold: [1.87, 0.0, 0.70, 0.0], initial: [-0.78, -0.43]"); }

// A viewer on its own thread: connects, subscribes to every channel advertised, reads all.
class Viewer {
 public:
  explicit Viewer(int port) : thread_([this, port] { Run(port); }) {
    while (!ready_) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ~Viewer() {
    stop_ = true;
    thread_.join();
  }
  uint64_t messages() const { return messages_; }

 private:
  void Run(int port) {
    net::io_context ioc;
    beast::websocket::stream<net::ip::tcp::socket> ws(ioc);
    ws.next_layer().connect({net::ip::make_address("127.0.0.1"), uint16_t(port)});
    ws.set_option(beast::websocket::stream_base::decorator([](beast::websocket::request_type& r) {
      r.set(beast::http::field::sec_websocket_protocol, "foxglove.websocket.v1");
    }));
    ws.handshake("127.0.0.1", "/");
    beast::get_lowest_layer(ws).non_blocking(false);
    ready_ = true;
    beast::flat_buffer buffer;
    uint32_t next_id = 0;
    while (!stop_) {
      beast::error_code ec;
      // A read that blocks at most 100 ms, so that the viewer can stop.
      if (!beast::get_lowest_layer(ws).available(ec)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        continue;
      }
      ws.read(buffer, ec);
      if (ec) return;
      if (ws.got_text()) {
        const auto j = nlohmann::json::parse(beast::buffers_to_string(buffer.data()), nullptr, false);
        if (j.is_object() && j.value("op", "") == "advertise") {
          nlohmann::json subs = nlohmann::json::array();
          for (const auto& c : j["channels"]) subs.push_back({{"id", next_id++}, {"channelId", c["id"]}});
          ws.text(true);
          ws.write(net::buffer(nlohmann::json{{"op", "subscribe"}, {"subscriptions", subs}}.dump()));
        }
      } else {
        ++messages_;
      }
      buffer.consume(buffer.size());
    }
  }
  std::atomic<bool> ready_{false}, stop_{false};
  std::atomic<uint64_t> messages_{0};
  std::thread thread_;
};

void BM_LoopWithStreams(benchmark::State& state) {
  auto w = MakeWorld();
  LoopOptions options;
  options.learn = false;
  LoopComponents names{"imitate", "arm", "camera", "cnn", "ddpg", "heuristic"};
  EpisodeLoop loop(w->components, names, &w->demo, options);
  w->components.Get<Policy>("ddpg").Configure({loop.layout().ObservationSize(), 2, 1});
  StreamBus& bus = StreamBus::Global();
  std::shared_ptr<FoxgloveServer> server;
  std::unique_ptr<Viewer> viewer;
  const fs::path mcap = fs::temp_directory_path() / "mimic_streams_bench" / "bench.mcap";
  if (state.range(0) == 1) {
    FoxgloveServer::Options o;
    o.port = 0;
    server = std::make_shared<FoxgloveServer>(o);
    bus.Attach(server);
    viewer = std::make_unique<Viewer>(server->port());
  } else if (state.range(0) == 2) {
    bus.Attach(std::make_shared<McapSink>(mcap, McapSink::Options{}));
  }
  int64_t total = 0, steps = 0;
  uint64_t seed = 1;
  loop.Run(seed++, total, 1000);  // the channels are declared, the viewer subscribes
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (auto _ : state) steps += loop.Run(seed++, total, 100000).steps;
  state.counters["Hz"] = benchmark::Counter(double(steps), benchmark::Counter::kIsRate);
  if (server) {
    state.counters["sent"] = double(server->sent());
    state.counters["dropped"] = double(server->dropped());
  }
  bus.CloseAll();
  viewer.reset();
  if (state.range(0) == 2) state.counters["mcap_bytes_per_step"] = double(fs::file_size(mcap)) / double(total);
}

// What publishing one step costs the loop's thread, alone (the loop's own step is ~1.5 ms of
// CPU here): a 64x64 frame (JPEG-encoded when a sink takes it), the estimate, the overlay, joint
// states, actions, the observation and the reward terms of the imitate task's layout. Same
// sinks as above.
void BM_PublishOneStep(benchmark::State& state) {
  auto w = MakeWorld();
  LoopOptions options;
  options.learn = false;
  LoopComponents names{"imitate", "arm", "camera", "cnn", "ddpg", "heuristic"};
  EpisodeLoop loop(w->components, names, &w->demo, options);
  LoopStreams streams("/eval", loop.layout(), w->components.Get<Robot>("arm").Info(), "camera");
  Frame frame;
  w->components.Get<Camera>("camera").Reset(1);
  w->components.Get<Camera>("camera").Grab(frame);
  Estimate estimate;
  w->components.Get<PositionEstimator>("cnn").Locate(frame, estimate);
  JointState joints{{0.1, 0.2}, {0.0, 0.0}, 0.0};
  const std::vector<double> policy{0.1, -0.2}, action{0.15, -0.25};
  const std::vector<double> observation(size_t(loop.layout().ObservationSize()), 0.25);
  StepOutcome outcome;
  outcome.rewards.assign(loop.layout().reward_terms.size(), -0.1);
  StreamBus& bus = StreamBus::Global();
  std::shared_ptr<FoxgloveServer> server;
  std::unique_ptr<Viewer> viewer;
  const fs::path mcap = fs::temp_directory_path() / "mimic_streams_bench" / "step.mcap";
  LoopStreams::StepData d;
  d.frame = &frame;
  d.estimate = &estimate;
  d.target = ImagePoint{0.4, 0.6};
  d.joints = &joints;
  d.policy_action = &policy;
  d.action = &action;
  d.observation = &observation;
  d.outcome = &outcome;
  if (state.range(0) == 1) {
    FoxgloveServer::Options o;
    o.port = 0;
    server = std::make_shared<FoxgloveServer>(o);
    bus.Attach(server);
    viewer = std::make_unique<Viewer>(server->port());
    streams.Step(d);  // declares the channels: the viewer subscribes to each
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  } else if (state.range(0) == 2) {
    bus.Attach(std::make_shared<McapSink>(mcap, McapSink::Options{}));
  }
  int64_t t = 0;
  for (auto _ : state) {
    d.t = ++t;
    streams.Step(d);
  }
  if (server) {
    state.counters["sent"] = double(server->sent());
    state.counters["dropped"] = double(server->dropped());
  }
  bus.CloseAll();
  viewer.reset();
}

BENCHMARK(BM_PublishOneStep)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->MinTime(1.0)->Repetitions(5)->ReportAggregatesOnly(true);

BENCHMARK(BM_LoopWithStreams)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(6)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace
}  // namespace mimic

BENCHMARK_MAIN();
