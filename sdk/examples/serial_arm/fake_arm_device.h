// FakeArmDevice: the device end of the MARM1 protocol, for trying the serial_arm driver without
// an arm (fake_arm.cc serves it on a pseudo-terminal or a TCP port) and for its tests. Joints move
// toward their targets at a fixed top speed; faults can be switched on to see the driver cope.
#pragma once

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

namespace serial_arm {

class FakeArmDevice {
 public:
  struct Faults {
    int reply_delay_ms = 0;       // answer every command this late
    int hang_up_after = -1;       // close the connection after this many MOVE commands (-1: never)
    bool mute = false;            // read commands, never answer
    bool frozen = false;          // answer, but never move (a blocked or unpowered arm)
  };

  explicit FakeArmDevice(size_t joints, double max_speed = 2.0) : q_(joints, 0.0), target_(joints, 0.0), max_speed_(max_speed) {}

  void set_faults(const Faults& f) {
    std::lock_guard<std::mutex> lock(mutex_);
    faults_ = f;
  }
  // Every line received, in order (what the driver sent).
  std::vector<std::string> received() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_;
  }
  std::vector<double> positions() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return q_;
  }
  int moves() const { return moves_; }
  int stops() const { return stops_; }

  // Serves one connection on `fd` (read and write) until the peer closes it, a hang-up fault, or
  // `quit` becomes true. Returns true if it hung up on purpose.
  bool Serve(int fd, const std::atomic<bool>& quit) {
    std::string buffer;
    double last = Now();
    while (!quit) {
      pollfd p{fd, POLLIN, 0};
      const int rc = ::poll(&p, 1, 20);
      if (rc < 0) return false;
      if (rc == 0) continue;
      char buf[512];
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n <= 0) return false;
      buffer.append(buf, static_cast<size_t>(n));
      size_t nl;
      while ((nl = buffer.find('\n')) != std::string::npos) {
        std::string line = buffer.substr(0, nl);
        buffer.erase(0, nl + 1);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        Faults f;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          received_.push_back(line);
          f = faults_;
        }
        const double now = Now();
        if (!f.frozen) Advance(now - last);
        last = now;
        if (line.rfind("MOVE", 0) == 0 && f.hang_up_after >= 0 && moves_ >= f.hang_up_after) {
          std::lock_guard<std::mutex> lock(mutex_);
          faults_.hang_up_after = -1;  // once
          return true;
        }
        const std::string reply = Handle(line);
        if (f.mute) continue;
        if (f.reply_delay_ms > 0) ::usleep(static_cast<useconds_t>(f.reply_delay_ms) * 1000);
        const std::string out = reply + "\n";
        if (::write(fd, out.data(), out.size()) != static_cast<ssize_t>(out.size())) return false;
      }
    }
    return false;
  }

 private:
  static double Now() {
    timespec ts{};
    ::clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
  }

  void Advance(double dt) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (size_t i = 0; i < q_.size(); ++i) {
      const double step = std::clamp(target_[i] - q_[i], -max_speed_ * dt, max_speed_ * dt);
      q_[i] += step;
    }
  }

  std::string State() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string s = "STATE";
    char buf[32];
    for (double q : q_) s += (std::snprintf(buf, sizeof buf, " %.6f", q), buf);
    for (size_t i = 0; i < q_.size(); ++i) {
      const double v = std::clamp((target_[i] - q_[i]) * 30.0, -max_speed_, max_speed_);
      s += (std::snprintf(buf, sizeof buf, " %.6f", v), buf);
    }
    return s;
  }

  std::string Handle(const std::string& line) {
    std::istringstream in(line);
    std::string verb;
    in >> verb;
    if (verb == "HELLO") return "OK MARM1 " + std::to_string(q_.size());
    if (verb == "READ") return State();
    if (verb == "STOP") {
      ++stops_;
      std::lock_guard<std::mutex> lock(mutex_);
      target_ = q_;
      return "OK STOPPED";
    }
    if (verb == "MOVE") {
      std::vector<double> t;
      double v;
      while (in >> v) t.push_back(v);
      if (t.size() != q_.size()) return "ERR MOVE needs " + std::to_string(q_.size()) + " targets";
      ++moves_;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        target_ = t;
      }
      return State();
    }
    return "ERR unknown command '" + verb + "'";
  }

  mutable std::mutex mutex_;
  std::vector<double> q_, target_;
  double max_speed_;
  Faults faults_;
  std::vector<std::string> received_;
  std::atomic<int> moves_{0}, stops_{0};
};

}  // namespace serial_arm
