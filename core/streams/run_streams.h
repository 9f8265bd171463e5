// The sinks of one `mimic run`: the live view (--live PORT) and the MCAP recording
// (--record-mcap, or `record_mcap: true` in the pipeline), attached to StreamBus::Global().
#pragma once

#include <filesystem>
#include <memory>
#include <string>

namespace mimic {

class FoxgloveServer;

struct RunStreamOptions {
  int live_port = -1;                     // < 0: no live view; 0: any free port
  std::string live_address = "127.0.0.1";
  bool record_mcap = false;
  int image_every = 5;                    // camera frames kept in the recording: one in N
  double live_wait_s = 0;                 // > 0: wait (up to this) for a viewer before the first stage
};

class RunStreams {
 public:
  // Starts the live view (throws mimic::Error when its port cannot be had).
  explicit RunStreams(const RunStreamOptions& options);
  ~RunStreams();  // Close()
  // Once the run folder exists: the recording into <run_dir>/streams.mcap (streams-2.mcap, ...
  // when resuming a run that has one).
  void Open(const std::filesystem::path& run_dir);
  // Closes every sink: the recording is complete.
  void Close();

 private:
  RunStreamOptions options_;
  std::shared_ptr<FoxgloveServer> live_;
};

}  // namespace mimic
