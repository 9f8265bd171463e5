#include "watchdog.h"

#include <chrono>
#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include <mimic/stop.h>
#include <spdlog/spdlog.h>

namespace mimic {

namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::mutex g_hook_mutex;
std::function<void(const std::string&)> g_hook;

}  // namespace

Watchdog::Watchdog(double timeout_s, std::function<void(const std::string&, double)> on_stall)
    : timeout_s_(timeout_s), on_stall_(std::move(on_stall)), thread_([this] { Loop(); }) {}

Watchdog::~Watchdog() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void Watchdog::Enter(const std::string* what) {
  what_.store(what, std::memory_order_relaxed);
  since_ns_.store(NowNs(), std::memory_order_release);
}

void Watchdog::Leave() { since_ns_.store(0, std::memory_order_release); }

void Watchdog::Loop() {
  const auto tick = std::chrono::milliseconds(std::clamp<int64_t>(static_cast<int64_t>(timeout_s_ * 250), 5, 100));
  const int64_t tick_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(tick).count();
  std::unique_lock<std::mutex> lock(mutex_);
  int64_t last_ns = NowNs();
  while (!quit_) {
    wake_.wait_for(lock, tick, [this] { return quit_.load(); });
    // A tick a second or more late: this thread did not run, so neither did the process (Ctrl-Z
    // then fg, SIGSTOP then SIGCONT, a debugger's pause): that time is not the plugin's, and the
    // call's start moves forward by it. A stalled plugin never delays this thread's ticks.
    const int64_t now_ns = NowNs();
    const int64_t late_ns = now_ns - last_ns - tick_ns;
    last_ns = now_ns;
    int64_t since = since_ns_.load(std::memory_order_acquire);
    if (since == 0) continue;
    if (late_ns >= 1000000000) {
      const int64_t moved = std::min(since + late_ns, now_ns);
      if (since_ns_.compare_exchange_strong(since, moved)) since = moved;  // else: a new call, `since` reloaded
    }
    const double seconds = (now_ns - since) * 1e-9;
    if (seconds < timeout_s_) continue;
    const std::string* what = what_.load(std::memory_order_relaxed);
    const std::string name = what ? *what : std::string("a plugin call");
    lock.unlock();
    if (on_stall_) on_stall_(name, seconds);
    FatalExit(name + " has not returned for " + std::to_string(seconds).substr(0, 4) + " s (stall_timeout " +
              std::to_string(timeout_s_).substr(0, 4) + " s): the plugin is stalled; the robots were stopped");
  }
}

StartupStopGuard::StartupStopGuard(double grace_s, std::function<void()> on_stop)
    : thread_([this, grace_s, on_stop = std::move(on_stop)] {
        std::unique_lock<std::mutex> lock(mutex_);
        int64_t stop_seen_ns = 0;
        while (!done_) {
          wake_.wait_for(lock, std::chrono::milliseconds(20), [this] { return done_.load(); });
          if (done_ || !StopRequested()) continue;
          if (stop_seen_ns == 0) stop_seen_ns = NowNs();
          if ((NowNs() - stop_seen_ns) * 1e-9 < grace_s) continue;
          spdlog::warn("stopped while the components were being built; nothing had run yet");
          try {
            if (on_stop) on_stop();
          } catch (...) {
          }
          spdlog::default_logger()->flush();
          std::fflush(stderr);
          std::_Exit(130);  // kExitStopped
        }
      }) {}

StartupStopGuard::~StartupStopGuard() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void SetFatalHook(std::function<void(const std::string&)> hook) {
  std::lock_guard<std::mutex> lock(g_hook_mutex);
  g_hook = std::move(hook);
}

void FatalExit(const std::string& message) {
  spdlog::error("{}", message);
  {
    std::lock_guard<std::mutex> lock(g_hook_mutex);
    try {
      if (g_hook) g_hook(message);
    } catch (...) {
    }
  }
  spdlog::default_logger()->flush();
  std::fflush(stderr);
  std::_Exit(1);
}

}  // namespace mimic
