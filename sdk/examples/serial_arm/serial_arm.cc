// serial_arm: a mimic Robot for a real arm that speaks a line protocol over a serial port or TCP,
// the kind hobby arms and their microcontroller firmware use. README.md gives the protocol; a
// device that speaks it (fake_arm.cc) comes with the example.
//
// Safety rules this driver keeps, in order:
//  1. Nothing is sent that was not checked first: the command's size, that every value is finite
//     and in [-1, 1], and that the joint targets it leads to lie within the joint limits (refused,
//     or clamped if `on_limit: clamp`).
//  2. Every exchange has a deadline (`timeout`); too many late replies in a row are an error.
//  3. A lost connection is re-opened a few times (`reconnect_attempts`); the command is not
//     replayed blindly: after reconnecting the driver reads the arm's state again first.
//  4. Stop() sends STOP; the host calls it on Ctrl-C, on any error and before destruction, and
//     the destructor sends it if nobody has since the last move.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <thread>

#include <mimic/plugin.h>
#include <mimic/robot.h>

#include "line_link.h"

namespace serial_arm {

using namespace mimic;
using Clock = std::chrono::steady_clock;

class SerialArm : public Robot {
 public:
  static ParamSchema Schema() {
    ParamSchema s;
    s.String("port", "", "the device: a serial port (/dev/ttyUSB0, /dev/ttyACM0) or tcp://HOST:PORT");
    s.Int("baud", 115200, "serial speed (ignored for TCP)").Range(9600, 1000000).Unit("baud");
    s.StringList("joints", {"j0", "j1", "j2", "j3", "j4", "j5"}, "joint names, in the device's order");
    s.DoubleList("lower", {-2.6, -1.5, -2.5, -2.6, -1.7, -3.0}, "lowest position per joint").Unit("rad");
    s.DoubleList("upper", {2.6, 1.5, 2.5, 2.6, 1.7, 3.0}, "highest position per joint").Unit("rad");
    s.DoubleList("max_velocity", {1.0, 1.0, 1.0, 1.5, 1.5, 2.0}, "the speed a command of 1 asks for, per joint")
        .Min(0)
        .Unit("rad/s");
    s.Double("control_period", 1.0 / 30.0, "how long one Apply() holds; calls are paced to it").Range(0.002, 1).Unit("s");
    s.Double("timeout", 0.2, "deadline for each reply of the device").Range(0.001, 60).Unit("s");
    s.Int("max_timeouts", 3, "late replies in a row before the driver gives up").Range(1, 1000);
    s.Int("reconnect_attempts", 3, "how often a lost connection is re-opened before failing").Range(0, 100);
    s.Double("reconnect_delay", 0.2, "wait before each reconnection").Range(0, 60).Unit("s");
    s.String("on_limit", "refuse", "a command that would take a joint past its limit: refuse it (nothing is sent) or clamp the target")
        .Choices({"refuse", "clamp"});
    s.Double("max_following_error", 0.25, "how far the arm may trail its setpoint before the driver stops it (blocked, or not following)")
        .Range(0.001, 10)
        .Unit("rad");
    s.DoubleList("home", {}, "joint positions Reset() drives to, slowly (empty: stay where the arm is)").Unit("rad");
    s.Double("home_speed", 0.25, "fraction of max_velocity used to drive home").Range(0.01, 1);
    s.String("end_effector", "tool0", "the tool link's name, for the record");
    return s;
  }

  explicit SerialArm(const ComponentContext& ctx) : link_(ctx.params().GetString("port"), static_cast<int>(ctx.params().GetInt("baud"))) {
    const Params& p = ctx.params();
    if (p.GetString("port").empty()) throw Error("parameter 'port' is empty: give /dev/ttyUSB0 or tcp://HOST:PORT");
    const auto& names = p.GetStrings("joints");
    const auto& lower = p.GetDoubles("lower");
    const auto& upper = p.GetDoubles("upper");
    const auto& vmax = p.GetDoubles("max_velocity");
    const size_t n = names.size();
    if (n == 0) throw Error("parameter 'joints' is empty");
    for (const auto& [key, size] : {std::pair{"lower", lower.size()}, {"upper", upper.size()}, {"max_velocity", vmax.size()}}) {
      if (size != n) {
        throw Error("parameter '" + std::string(key) + "' has " + std::to_string(size) + " values; 'joints' names " +
                    std::to_string(n));
      }
    }
    for (size_t i = 0; i < n; ++i) {
      if (!(lower[i] < upper[i])) throw Error("joint '" + names[i] + "': lower must be below upper");
      info_.joints.push_back({names[i], JointType::kRevolute, lower[i], upper[i], vmax[i], 0.0, ""});
    }
    info_.control_period_s = p.GetDouble("control_period");
    info_.end_effector = p.GetString("end_effector");
    timeout_ = std::chrono::milliseconds(std::max<int64_t>(1, std::llround(p.GetDouble("timeout") * 1000)));
    max_timeouts_ = static_cast<int>(p.GetInt("max_timeouts"));
    reconnect_attempts_ = static_cast<int>(p.GetInt("reconnect_attempts"));
    reconnect_delay_ = p.GetDouble("reconnect_delay");
    clamp_ = p.GetString("on_limit") == "clamp";
    home_ = p.GetDoubles("home");
    if (!home_.empty() && home_.size() != n) {
      throw Error("parameter 'home' has " + std::to_string(home_.size()) + " values; 'joints' names " + std::to_string(n));
    }
    for (size_t i = 0; i < home_.size(); ++i) {
      if (home_[i] < lower[i] || home_[i] > upper[i]) throw Error("parameter 'home': joint '" + names[i] + "' is outside its limits");
    }
    home_speed_ = p.GetDouble("home_speed");
    max_following_error_ = p.GetDouble("max_following_error");
    state_.position.assign(n, 0.0);
    state_.velocity.assign(n, 0.0);
    setpoint_.assign(n, 0.0);
    try {
      Connect();
    } catch (const std::exception& e) {
      throw Error(std::string("cannot start the arm: ") + e.what());
    }
  }

  ~SerialArm() override {
    if (!stopped_) Stop();  // the host has usually stopped the arm already
  }

  RobotInfo Info() const override { return info_; }

  void Reset(uint64_t) override {
    if (!link_.is_open()) Connect();
    const Status s = Exchange("READ");
    if (!s.ok()) throw Error("cannot read the arm's state: " + s.message());
    setpoint_ = state_.position;
    start_ = Clock::now();
    next_tick_ = start_;
    if (home_.empty()) return;
    // Drive home in small steps at home_speed, checking every target like any command.
    for (int step = 0; step < 100000; ++step) {
      double worst = 0;
      std::vector<double> command(home_.size());
      for (size_t i = 0; i < home_.size(); ++i) {
        const double err = home_[i] - setpoint_[i];
        worst = std::max({worst, 100 * std::fabs(err), std::fabs(home_[i] - state_.position[i])});
        const double per_step = info_.joints[i].max_velocity * info_.control_period_s;
        command[i] = per_step > 0 ? std::clamp(err / per_step, -home_speed_, home_speed_) : 0.0;
      }
      if (worst < 0.01) return;
      const Status s2 = Apply(command);
      if (!s2.ok()) throw Error("driving home: " + s2.message());
    }
    throw Error("driving home: the arm did not get there");
  }

  Status Apply(const std::vector<double>& command) override {
    const size_t n = info_.joints.size();
    if (command.size() != n) {
      return Status::Failure("command has " + std::to_string(command.size()) + " values; the arm has " + std::to_string(n) + " joints");
    }
    std::vector<double> target(n);
    for (size_t i = 0; i < n; ++i) {
      const JointInfo& j = info_.joints[i];
      if (!std::isfinite(command[i]) || command[i] < -1.0 || command[i] > 1.0) {
        return Status::Failure("joint '" + j.name + "': command " + Format(command[i]) + " is not in [-1, 1]; nothing sent");
      }
      // The setpoint integrates the commanded velocity; integrating from the measured position
      // instead would slow the arm by its own lag (each reply trails the command it answers).
      if (std::fabs(setpoint_[i] - state_.position[i]) > max_following_error_) {
        Stop();
        return Status::Failure("joint '" + j.name + "': trails its setpoint by " +
                               Format(std::fabs(setpoint_[i] - state_.position[i])) + " rad (max_following_error " +
                               Format(max_following_error_) + "): blocked or not following; the arm was told to stop");
      }
      target[i] = setpoint_[i] + command[i] * j.max_velocity * info_.control_period_s;
      if (target[i] < j.lower || target[i] > j.upper) {
        // Moving back inside, from a position already past the limit, is allowed.
        const bool inward = (target[i] < j.lower && command[i] > 0) || (target[i] > j.upper && command[i] < 0);
        if (!clamp_ && !inward) {
          return Status::Failure("joint '" + j.name + "': target " + Format(target[i]) + " rad is outside [" +
                                 Format(j.lower) + ", " + Format(j.upper) + "]; nothing sent");
        }
        if (!inward) target[i] = std::clamp(target[i], j.lower, j.upper);
      }
    }
    // Real time: one command per control period.
    std::this_thread::sleep_until(next_tick_);
    next_tick_ = std::max(next_tick_ + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(info_.control_period_s)),
                          Clock::now());
    std::ostringstream line;
    stopped_ = false;
    line << "MOVE";
    char buf[32];
    for (double t : target) {
      std::snprintf(buf, sizeof buf, " %.6f", t);
      line << buf;
    }
    const Status sent = Exchange(line.str());
    if (sent.ok()) setpoint_ = target;
    return sent;
  }

  JointState State() const override { return state_; }

  void Stop() override {
    stopped_ = true;
    if (!link_.is_open()) return;
    link_.DiscardInput();
    if (link_.WriteLine("STOP") != LineLink::Result::kOk) return;
    std::string reply;
    link_.ReadLine(reply, timeout_);  // best effort: the arm stops whether or not it answers in time
  }

 private:
  static std::string Format(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v);
    return buf;
  }

  void Connect() {
    link_.Open();
    link_.WriteLine("HELLO");
    std::string reply;
    const auto r = link_.ReadLine(reply, timeout_ * 5);
    if (r != LineLink::Result::kOk) {
      link_.Close();
      throw std::runtime_error(link_.address() + ": no answer to HELLO (is it the arm, and is it powered?)");
    }
    std::istringstream in(reply);
    std::string ok, version;
    size_t joints = 0;
    if (!(in >> ok >> version >> joints) || ok != "OK" || version != "MARM1") {
      link_.Close();
      throw std::runtime_error(link_.address() + ": answered HELLO with '" + reply + "', not 'OK MARM1 <joints>'");
    }
    if (joints != info_.joints.size()) {
      link_.Close();
      throw std::runtime_error(link_.address() + ": the arm has " + std::to_string(joints) + " joints; 'joints' names " +
                               std::to_string(info_.joints.size()));
    }
  }

  // Sends `line`, reads the STATE reply; reconnects when the link is lost.
  Status Exchange(const std::string& line) {
    for (int attempt = 0;; ++attempt) {
      if (link_.is_open()) {
        link_.DiscardInput();  // a reply that came too late for the last command
        std::string reply;
        LineLink::Result r = link_.WriteLine(line);
        if (r == LineLink::Result::kOk) r = link_.ReadLine(reply, timeout_);
        if (r == LineLink::Result::kOk) {
          timeouts_ = 0;
          return ParseState(reply);
        }
        if (r == LineLink::Result::kTimeout) {
          if (++timeouts_ >= max_timeouts_) {
            Stop();
            return Status::Failure(link_.address() + ": " + std::to_string(timeouts_) + " replies in a row later than " +
                                   std::to_string(timeout_.count()) + " ms; the arm was told to stop");
          }
          return Status::Timeout(link_.address() + ": no reply within " + std::to_string(timeout_.count()) + " ms");
        }
        link_.Close();  // kClosed: the device went away
      }
      if (attempt >= reconnect_attempts_) {
        return Status::Failure(link_.address() + ": connection lost; " + std::to_string(reconnect_attempts_) +
                               " reconnection attempts failed");
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(reconnect_delay_));
      try {
        Connect();
      } catch (const std::exception&) {
        continue;
      }
      // Re-read the state before anything else: the arm may have moved or stopped meanwhile.
      if (line.rfind("MOVE", 0) == 0) {
        const Status s = Exchange("READ");
        setpoint_ = state_.position;
        // Retryable: the caller sends its next command from the fresh state.
        return s.ok() ? Status::Timeout(link_.address() + ": reconnected; the command was dropped, the state re-read") : s;
      }
    }
  }

  Status ParseState(const std::string& reply) {
    std::istringstream in(reply);
    std::string word;
    in >> word;
    if (word == "ERR") return Status::Failure("the arm reports: " + reply.substr(std::min<size_t>(4, reply.size())));
    if (word != "STATE") return Status::Failure("unexpected reply '" + reply + "' (wanted STATE ...)");
    const size_t n = info_.joints.size();
    std::vector<double> values;
    double v;
    while (in >> v) values.push_back(v);
    if (values.size() != 2 * n) {
      return Status::Failure("STATE has " + std::to_string(values.size()) + " numbers, wanted " + std::to_string(2 * n));
    }
    for (double x : values) {
      if (!std::isfinite(x)) return Status::Failure("STATE holds a value that is not finite: '" + reply + "'");
    }
    state_.position.assign(values.begin(), values.begin() + n);
    state_.velocity.assign(values.begin() + n, values.end());
    state_.stamp_s = std::chrono::duration<double>(Clock::now() - start_).count();
    return Status::Ok();
  }

  LineLink link_;
  RobotInfo info_;
  JointState state_;
  std::chrono::milliseconds timeout_{200};
  int max_timeouts_ = 3, timeouts_ = 0;
  int reconnect_attempts_ = 3;
  double reconnect_delay_ = 0.2;
  bool clamp_ = false;
  bool stopped_ = false;  // STOP sent, and no MOVE since
  std::vector<double> home_;
  double home_speed_ = 0.25;
  double max_following_error_ = 0.25;
  std::vector<double> setpoint_;  // where the arm is asked to be (the last target sent)
  Clock::time_point start_ = Clock::now(), next_tick_ = Clock::now();
};

}  // namespace serial_arm

MIMIC_PLUGIN("serial_arm", "0.1.0") {
  registrar.Add<serial_arm::SerialArm>("serial_arm",
                                       "a real arm over a serial port or TCP (line protocol MARM1; example driver)",
                                       serial_arm::SerialArm::Schema());
}
