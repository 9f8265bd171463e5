#include "servo_arm.h"

#include <mimic/params.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

namespace mimic::servo {

namespace {

std::string Format(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

const ArmPreset& So101Preset() {
  static const ArmPreset p{
      &Feetech(),
      {"shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper"},
      {1, 2, 3, 4, 5, 6},
      std::vector<std::string>(6, "sts3215"),
      {-1.9, -1.7, -1.7, -1.7, -2.7, -0.2},
      {1.9, 1.7, 1.7, 1.7, 2.7, 1.5}};
  return p;
}

const ArmPreset& KochPreset() {
  static const ArmPreset p{
      &Dynamixel(),
      {"shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper"},
      {1, 2, 3, 4, 5, 6},
      {"xl430-w250", "xl430-w250", "xl330-m288", "xl330-m288", "xl330-m288", "xl330-m288"},
      {-1.9, -1.7, -1.7, -1.7, -2.7, -0.2},
      {1.9, 1.7, 1.7, 1.7, 2.7, 1.5}};
  return p;
}

ParamSchema ServoArmSchema(const ArmPreset& preset) {
  const Family& f = *preset.family;
  ParamSchema s;
  s.String("port", "", "the bus adapter: /dev/serial/by-id/usb-... (stable) or /dev/ttyACM0");
  s.Int("baud", 1000000, "bus speed; every servo must be set to it")
      .Range(9600, 4500000)
      .Unit("baud");
  s.DoubleList("ids", preset.ids, "servo id per joint").Range(0, f.max_id);
  s.StringList("models", preset.models,
               std::string("servo model per joint, checked against what each servo reports (") +
                   f.ModelList() + ")");
  s.StringList("joints", preset.joints, "joint names, in command order");
  s.String("gripper", "gripper", "the joint that is the gripper (\"\": none)");
  s.Path("calibration",
         "calibration file written by `mimic_servo calibrate` (empty: nominal, "
         "2048 ticks = 0 rad, lower/upper below)")
      .Optional();
  s.DoubleList("lower", preset.lower, "lowest position per joint without a calibration file")
      .Unit("rad");
  s.DoubleList("upper", preset.upper, "highest position per joint without a calibration file")
      .Unit("rad");
  s.Double("max_velocity", 1.5, "fastest a goal may move; faster commands are ramped")
      .Range(0.01, 20)
      .Unit("rad/s");
  s.Double("control_period", 0.02, "how long one Apply() holds; calls are paced to it")
      .Range(0.002, 1)
      .Unit("s");
  s.Double("timeout", 0.02, "deadline for each servo's reply").Range(0.001, 2).Unit("s");
  s.Int("max_errors", 3, "late, corrupted or misaddressed replies in a row before failing")
      .Range(1, 100);
  s.Int("reconnect_attempts", 3, "reopenings of a port that went away, before failing")
      .Range(0, 100);
  s.Double("reconnect_delay", 0.5,
           "wait before each reopening (an adapter takes ~0.3 s to reappear)")
      .Range(0, 10)
      .Unit("s");
  s.DoubleList("start_pose", {}, "where Reset() moves, slowly (empty: the middle of each range)")
      .Unit("rad");
  s.Double("start_speed", 0.3, "speed of the move to the start pose").Range(0.01, 5).Unit("rad/s");
  s.String("on_stop", "release",
           "what Stop() does: release (torque off: the arm goes limp) or "
           "hold (stay stiff where it is)")
      .Choices({"release", "hold"});
  s.String("end_effector", "gripper", "the tool link's name, for the record");
  return s;
}

ServoArm::ServoArm(const ComponentContext& ctx, const Family& family)
    : family_(family),
      bus_(family, ctx.params().GetString("port"), static_cast<int>(ctx.params().GetInt("baud")),
           std::chrono::microseconds(std::llround(ctx.params().GetDouble("timeout") * 1e6))) {
  const Params& p = ctx.params();
  const std::string& port = p.GetString("port");
  if (port.empty()) {
    throw Error(
        "parameter 'port' is empty: give the adapter, e.g. /dev/ttyACM0 or "
        "/dev/serial/by-id/... (or a fake bus: mimic_fake_servos)");
  }
  if (family_.BaudValue(static_cast<int>(p.GetInt("baud"))) < 0) {
    std::string list;
    for (const auto& [v, bps] : family_.bauds)
      list += (list.empty() ? "" : ", ") + std::to_string(bps);
    throw Error("parameter 'baud': " + std::to_string(p.GetInt("baud")) + " is not a " +
                family_.name + " baud rate (" + list + ")");
  }
  layout_.joints = p.GetStrings("joints");
  layout_.models = p.GetStrings("models");
  layout_.gripper = p.GetString("gripper");
  const auto& ids = p.GetDoubles("ids");
  const auto& lower = p.GetDoubles("lower");
  const auto& upper = p.GetDoubles("upper");
  const size_t n = layout_.joints.size();
  if (n == 0) throw Error("parameter 'joints' is empty");
  for (const auto& [key, size] : {std::pair{"ids", ids.size()},
                                  {"models", layout_.models.size()},
                                  {"lower", lower.size()},
                                  {"upper", upper.size()}}) {
    if (size != n) {
      throw Error("parameter '" + std::string(key) + "' has " + std::to_string(size) +
                  " values; 'joints' names " + std::to_string(n));
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (ids[i] != std::floor(ids[i]))
      throw Error("parameter 'ids': " + Format(ids[i]) + " is not a whole number");
    layout_.ids.push_back(static_cast<uint8_t>(ids[i]));
    for (size_t k = 0; k < i; ++k) {
      if (layout_.ids[k] == layout_.ids[i]) {
        throw Error("parameter 'ids': servo " + std::to_string(layout_.ids[i]) + " is named twice");
      }
    }
    if (family_.FindModel(layout_.models[i]) == nullptr) {
      throw Error("parameter 'models': '" + layout_.models[i] + "' is not a " + family_.name +
                  " model this driver knows (" + family_.ModelList() + ")");
    }
  }
  if (!layout_.gripper.empty() && std::find(layout_.joints.begin(), layout_.joints.end(),
                                            layout_.gripper) == layout_.joints.end()) {
    throw Error("parameter 'gripper': '" + layout_.gripper + "' is not one of 'joints'");
  }
  start_pose_ = p.GetDoubles("start_pose");
  if (!start_pose_.empty() && start_pose_.size() != n) {
    throw Error("parameter 'start_pose' has " + std::to_string(start_pose_.size()) +
                " values; 'joints' names " + std::to_string(n));
  }
  start_speed_ = p.GetDouble("start_speed");
  hold_on_stop_ = p.GetString("on_stop") == "hold";
  max_errors_ = static_cast<int>(p.GetInt("max_errors"));
  reconnect_attempts_ = static_cast<int>(p.GetInt("reconnect_attempts"));
  reconnect_delay_ = p.GetDouble("reconnect_delay");
  info_.control_period_s = p.GetDouble("control_period");
  info_.end_effector = p.GetString("end_effector");
  info_.command = CommandKind::kPosition;

  bus_.Open();  // mimic::Error naming the port
  const std::vector<uint16_t> models = CheckServos();
  const std::filesystem::path calibration = p.GetString("calibration");
  if (!calibration.empty()) {
    Calibration c = LoadCalibration(calibration);
    CheckCalibration(c, calibration, family_, layout_, models);
    joints_ = c.joints;
  } else {
    for (size_t i = 0; i < n; ++i) {
      if (!(lower[i] < upper[i]))
        throw Error("joint '" + layout_.joints[i] + "': lower must be below upper");
      JointCalibration j;
      j.name = layout_.joints[i];
      j.id = layout_.ids[i];
      j.model = layout_.models[i];
      j.model_number = models[i];
      j.zero = family_.ticks_per_turn / 2;
      j.min = static_cast<int32_t>(std::ceil(RadToTicks(j, lower[i], family_.ticks_per_turn)));
      j.max = static_cast<int32_t>(std::floor(RadToTicks(j, upper[i], family_.ticks_per_turn)));
      if (j.min < 0 || j.max >= family_.ticks_per_turn) {
        throw Error("joint '" + j.name + "': [lower, upper] = [" + Format(lower[i]) + ", " +
                    Format(upper[i]) + "] rad leaves the servo's one turn (0..4095 ticks)");
      }
      j.gripper = j.name == layout_.gripper;
      joints_.push_back(j);
    }
  }
  const double max_velocity = p.GetDouble("max_velocity");
  for (const JointCalibration& j : joints_) {
    double a = TicksToRad(j, j.min, family_.ticks_per_turn);
    double b = TicksToRad(j, j.max, family_.ticks_per_turn);
    if (a > b) std::swap(a, b);
    info_.joints.push_back({j.name, JointType::kRevolute, a, b, max_velocity, 0.0});
  }
  for (size_t i = 0; i < start_pose_.size(); ++i) {
    const JointInfo& j = info_.joints[i];
    if (start_pose_[i] < j.lower || start_pose_[i] > j.upper) {
      throw Error("parameter 'start_pose': joint '" + j.name + "' at " + Format(start_pose_[i]) +
                  " rad is outside its range [" + Format(j.lower) + ", " + Format(j.upper) + "]");
    }
  }
  EnsurePositionMode();
  state_.position.assign(n, 0.0);
  state_.velocity.assign(n, 0.0);
  if (const Status s = ReadState(); !s.ok()) throw Error("cannot read the servos: " + s.message());
  goal_ = state_.position;
  LogBusNotes();
}

void ServoArm::LogBusNotes() {
  for (const std::string& note : bus_.TakeNotes()) spdlog::info("{}", note);
}

ServoArm::~ServoArm() {
  if (torque_on_) Stop();
  bus_.Close();
}

std::vector<uint16_t> ServoArm::CheckServos() {
  std::vector<uint16_t> models(layout_.ids.size());
  for (size_t i = 0; i < layout_.ids.size(); ++i) {
    const uint8_t id = layout_.ids[i];
    const BusResult r = bus_.Ping(id, &models[i]);
    if (r.code == BusResult::Code::kAlarm) {
      throw Error(FromBus(r).message() + " (fix the cause, then power the servos off and on)");
    }
    if (!r.ok()) {
      throw Error(r.message + " (joint '" + layout_.joints[i] +
                  "'; find the ids with: mimic_servo scan --family " + family_.name + " --port " +
                  bus_.port() + ")");
    }
    const Model* want = family_.FindModel(layout_.models[i]);
    if (models[i] != want->number) {
      throw Error(bus_.port() + ": servo " + std::to_string(id) + ", " +
                  family_.RegisterName(family_.model_number.address) + ": reports " +
                  family_.ModelName(models[i]) + ", but joint '" + layout_.joints[i] +
                  "' is configured as " + want->name + " (" + std::to_string(want->number) +
                  "): another model, voltage variant or arm? Fix 'models' or the wiring");
    }
  }
  return models;
}

void ServoArm::EnsurePositionMode() {
  for (uint8_t id : layout_.ids) {
    Bytes mode;
    BusResult r = bus_.Read(id, family_.operating_mode, &mode);
    if (!r.ok()) throw Error(FromBus(r).message());
    if (mode[0] == family_.position_mode) continue;
    // The operating mode lives in EEPROM: torque off first (and Feetech's lock opened).
    r = bus_.Write(id, family_.torque_enable, {0});
    if (r.ok() && family_.lock.size > 0) r = bus_.Write(id, family_.lock, {0});
    if (r.ok()) r = bus_.Write(id, family_.operating_mode, {family_.position_mode});
    if (r.ok() && family_.lock.size > 0) r = bus_.Write(id, family_.lock, {1});
    if (!r.ok()) throw Error("cannot set position mode: " + FromBus(r).message());
  }
}

Status ServoArm::FromBus(const BusResult& r) const {
  using C = BusResult::Code;
  switch (r.code) {
    case C::kOk:
      return Status::Ok();
    case C::kClosed:
      lost_ = true;
      return Status::Timeout(r.message);
    case C::kAlarm: {
      std::string text = r.message;
      if (family_.hardware_error.size > 0 && (r.error & 0x80)) {
        // Dynamixel: the alert bit says "look at Hardware Error Status".
        Bytes bits;
        const BusResult h = bus_.Read(static_cast<uint8_t>(r.id), family_.hardware_error, &bits);
        if (bits.size() == 1) {
          text += "; " + family_.RegisterName(family_.hardware_error.address) + " = 0x" +
                  Hex(bits) + ": " + DynamixelCodec::DescribeHardwareError(bits[0]);
        } else {
          text += "; reading " + family_.RegisterName(family_.hardware_error.address) +
                  " failed: " + h.message;
        }
        text += " (reboot the servo or cycle its power once the cause is fixed)";
      }
      errors_ = 0;
      return Status::Failure(text);
    }
    default:
      if (++errors_ >= max_errors_) {
        return Status::Failure(r.message + "; " + std::to_string(errors_) +
                               " bad replies in a row: servo " + std::to_string(r.id) +
                               " stopped answering");
      }
      return Status::Timeout(r.message);
  }
}

Status ServoArm::ReadState() const {
  std::vector<Bytes> data;
  const BusResult r = bus_.SyncRead(layout_.ids, family_.state, &data);
  if (!r.ok()) return FromBus(r);
  errors_ = 0;
  const double rad_per_tick = 2.0 * M_PI / family_.ticks_per_turn;
  for (size_t i = 0; i < data.size(); ++i) {
    const JointCalibration& j = joints_[i];
    // A Dynamixel with torque off counts on past one turn; in position mode it holds the
    // position within the turn (Family::OneTurn).
    const int32_t ticks = family_.OneTurn(
        family_.Decode(data[i].data() + family_.position_offset, family_.present_position.size));
    const int32_t speed =
        family_.Decode(data[i].data() + family_.velocity_offset, family_.present_velocity.size);
    state_.position[i] = TicksToRad(j, ticks, family_.ticks_per_turn);
    state_.velocity[i] = j.direction * speed * family_.ticks_per_s_per_velocity * rad_per_tick;
  }
  state_.stamp_s = std::chrono::duration<double>(Clock::now() - start_).count();
  return Status::Ok();
}

Status ServoArm::SendGoals(const std::vector<double>& goal_rad) {
  std::vector<Bytes> data;
  for (size_t i = 0; i < goal_rad.size(); ++i) {
    const JointCalibration& j = joints_[i];
    const int32_t ticks =
        static_cast<int32_t>(std::lround(RadToTicks(j, goal_rad[i], family_.ticks_per_turn)));
    if (ticks < j.min || ticks > j.max) {
      return Status::Failure(bus_.port() + ": servo " + std::to_string(j.id) + ", " +
                             family_.RegisterName(family_.goal_position.address) + ": goal " +
                             std::to_string(ticks) + " ticks of joint '" + j.name +
                             "' is outside its calibrated [" + std::to_string(j.min) + ", " +
                             std::to_string(j.max) + "]; nothing sent");
    }
    data.push_back(family_.Encode(ticks, family_.goal_position.size));
  }
  const BusResult r = bus_.SyncWrite(layout_.ids, family_.goal_position, data);
  if (!r.ok()) return FromBus(r);
  goal_ = goal_rad;
  return Status::Ok();
}

Status ServoArm::TorqueOn() {
  // Goals first, at the present positions: a servo switched on holds where it is instead of
  // jumping to an old goal.
  if (Status s = ReadState(); !s.ok()) return s;
  std::vector<double> here = state_.position;
  for (size_t i = 0; i < here.size(); ++i) {
    here[i] = std::clamp(here[i], info_.joints[i].lower, info_.joints[i].upper);
  }
  if (Status s = SendGoals(here); !s.ok()) return s;
  for (uint8_t id : layout_.ids) {
    const BusResult r = bus_.Write(id, family_.torque_enable, {1});
    if (!r.ok()) return FromBus(r);
  }
  LogBusNotes();
  torque_on_ = true;
  return Status::Ok();
}

void ServoArm::Reset(uint64_t) {
  failed_ = Status::Ok();
  pending_ = Status::Ok();
  errors_ = 0;
  if (lost_ || !bus_.is_open()) {
    if (const Status s = Reconnect(); s.code() == Status::Code::kError) throw Error(s.message());
  }
  if (const Status s = TorqueOn(); !s.ok()) throw Error("cannot switch torque on: " + s.message());
  start_ = Clock::now();
  const size_t n = info_.joints.size();
  std::vector<double> start = start_pose_;
  if (start.empty()) {
    for (const JointInfo& j : info_.joints)
      start.push_back(CommandToJoint(j, CommandKind::kPosition, 0.0));
  }
  const double period = info_.control_period_s;
  // Ramp the goals to the start pose at start_speed, then wait for the servos to get there. A
  // loop lasts a control period, or longer on a slow bus (a low baud, many servos, return
  // delays): each step is start_speed times the loop's own time, so the ramp keeps its speed.
  auto last = Clock::now();
  double worst_distance = 0;
  for (size_t i = 0; i < n; ++i)
    worst_distance = std::max(worst_distance, std::fabs(start[i] - goal_[i]));
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(worst_distance / start_speed_ + 3.0));
  auto tick = Clock::now();
  for (;;) {
    bool at_goal = true, arrived = true;
    std::vector<double> next = goal_;
    const auto now = Clock::now();
    const double dt = std::clamp(std::chrono::duration<double>(now - last).count(), period, std::max(period, 0.1));
    last = now;
    const double step = start_speed_ * dt;
    for (size_t i = 0; i < n; ++i) {
      next[i] += std::clamp(start[i] - goal_[i], -step, step);
      at_goal = at_goal && next[i] == start[i];
    }
    if (Status s = SendGoals(next); !s.ok())
      throw Error("moving to the start pose: " + s.message());
    tick += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period));
    std::this_thread::sleep_until(tick);
    if (Status s = ReadState(); !s.ok()) throw Error("moving to the start pose: " + s.message());
    size_t late = 0;
    for (size_t i = 0; i < n; ++i) {
      if (std::fabs(state_.position[i] - start[i]) > 0.05) arrived = false, late = i;
    }
    if (at_goal && arrived) break;
    if (Clock::now() > deadline) {
      Stop();
      throw Error(bus_.port() + ": servo " + std::to_string(layout_.ids[late]) + ", " +
                  family_.RegisterName(family_.present_position.address) + ": joint '" +
                  info_.joints[late].name + "' did not reach the start pose (at " +
                  Format(state_.position[late]) + " rad, goal " + Format(start[late]) +
                  " rad): blocked, too weak, or unpowered? The arm was stopped");
    }
  }
  next_tick_ = Clock::now();
}

Status ServoArm::Apply(const std::vector<double>& command) {
  if (!failed_.ok()) return failed_;
  const size_t n = info_.joints.size();
  if (command.size() != n) {
    return Status::Failure("command has " + std::to_string(command.size()) +
                           " values; the arm has " + std::to_string(n) + " joints; nothing sent");
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(command[i]) || command[i] < -1.0 || command[i] > 1.0) {
      return Status::Failure("joint '" + info_.joints[i].name + "': command " + Format(command[i]) +
                             " is not in [-1, 1]; nothing sent");
    }
  }
  if (lost_) return Reconnect();
  if (!pending_.ok()) {
    Status s = pending_;
    pending_ = Status::Ok();
    if (s.code() == Status::Code::kError) {
      Stop();
      failed_ = Status::Failure(s.message() + "; the arm was stopped");
      return failed_;
    }
    return s;
  }
  if (!torque_on_) {  // after a Stop() that released the arm
    if (Status s = TorqueOn(); !s.ok()) return s;
  }
  const double period = info_.control_period_s;
  std::vector<double> goal(n);
  for (size_t i = 0; i < n; ++i) {
    const JointInfo& j = info_.joints[i];
    const double target =
        std::clamp(CommandToJoint(j, CommandKind::kPosition, command[i]), j.lower, j.upper);
    const double step = j.max_velocity * period;
    goal[i] = goal_[i] + std::clamp(target - goal_[i], -step, step);
  }
  std::this_thread::sleep_until(next_tick_);
  next_tick_ = std::max(next_tick_ + std::chrono::duration_cast<Clock::duration>(
                                         std::chrono::duration<double>(period)),
                        Clock::now());
  Status s = SendGoals(goal);
  if (lost_) return Reconnect();
  if (s.code() == Status::Code::kError) {
    Stop();
    failed_ = Status::Failure(s.message() + "; the arm was stopped");
    return failed_;
  }
  return s;
}

JointState ServoArm::State() const {
  if (bus_.is_open() && !lost_) {
    const Status s = ReadState();
    if (!s.ok() && pending_.ok()) pending_ = s;
  }
  return state_;
}

void ServoArm::Stop() {
  if (!bus_.is_open() || lost_) return;
  const size_t n = layout_.ids.size();
  if (hold_on_stop_) {
    std::vector<Bytes> data;
    if (bus_.SyncRead(layout_.ids, family_.present_position, &data).ok()) {
      std::vector<Bytes> goals;
      std::vector<int32_t> ticks;
      for (const Bytes& d : data) {
        ticks.push_back(family_.OneTurn(family_.Decode(d.data(), family_.present_position.size)));
        goals.push_back(family_.Encode(ticks.back(), family_.goal_position.size));
      }
      bus_.SyncWrite(layout_.ids, family_.goal_position, goals);
      for (size_t i = 0; i < n; ++i) goal_[i] = TicksToRad(joints_[i], ticks[i], family_.ticks_per_turn);
    }
    return;
  }
  bus_.SyncWrite(layout_.ids, family_.torque_enable, std::vector<Bytes>(n, Bytes{0}));
  torque_on_ = false;
}

Status ServoArm::Reconnect() {
  const bool torque_was_on = torque_on_;
  std::string last = "the port is gone";
  for (int attempt = 1; attempt <= reconnect_attempts_; ++attempt) {
    bus_.Close();
    std::this_thread::sleep_for(std::chrono::duration<double>(reconnect_delay_));
    try {
      bus_.Open();
      CheckServos();
    } catch (const std::exception& e) {
      last = e.what();
      continue;
    }
    lost_ = false;
    errors_ = 0;
    pending_ = Status::Ok();
    Status s = torque_was_on ? TorqueOn() : ReadState();
    if (!s.ok()) {
      last = s.message();
      continue;
    }
    if (!torque_was_on) goal_ = state_.position;
    next_tick_ = Clock::now();
    return Status::Timeout(bus_.port() + ": the port was lost and reopened (attempt " +
                           std::to_string(attempt) +
                           "); the servos answer again, the state was re-read and the command "
                           "in flight dropped");
  }
  lost_ = true;
  failed_ =
      Status::Failure(bus_.port() + ": the port was lost; " + std::to_string(reconnect_attempts_) +
                      " reopenings failed (last: " + last + ")");
  return failed_;
}

}  // namespace mimic::servo
