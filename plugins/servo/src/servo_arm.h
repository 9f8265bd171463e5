// ServoArm: a mimic Robot on a half-duplex servo bus, for either family; feetech_arm (SO-100,
// SO-101) and dynamixel_arm (Koch, OpenMANIPULATOR-X, WidowX) are it with their own defaults.
//
// Commands are position goals (CommandKind::kPosition): c in [-1, 1] over each joint's
// [lower, upper], from the calibration file or, without one, the nominal `lower`/`upper`.
// Safety rules, in order:
//  1. Nothing is sent that was not checked first: size, finite, in [-1, 1], the goal inside the
//     joint's calibrated ticks. A goal moves at most max_velocity * control_period per period
//     (a jump in the command becomes a ramp).
//  2. Every reply has a deadline (`timeout`); `max_errors` bad replies in a row (late, corrupted,
//     from another id) are a failure; an alarm bit (overload, overheating, voltage) is one at once.
//     Each names the port, the servo id and the register. After a failure the arm is stopped.
//  3. Torque on in Reset(): goals set to where the servos are first, then a slow move to the
//     start pose. Stop() (Ctrl-C, errors, the destructor) turns torque off or holds the present
//     position (`on_stop`).
//  4. A port that vanishes (adapter unplugged) is reopened; the servos are checked again, the
//     state re-read, the goals set to where the servos are; the command in flight is dropped.
// In the control loop: Apply() sends one sync write of the goals; State() does one sync read of
// present position and velocity; a failure in State() is returned by the next Apply().
#pragma once

#include <mimic/component.h>
#include <mimic/robot.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "calibration.h"
#include "family.h"
#include "servo_bus.h"

namespace mimic::servo {

// The defaults of one arm (the parameters' defaults).
struct ArmPreset {
  const Family* family;
  std::vector<std::string> joints;
  std::vector<double> ids;
  std::vector<std::string> models;
  std::vector<double> lower, upper;  // rad, nominal (no calibration file)
};
const ArmPreset& So101Preset();  // feetech_arm
const ArmPreset& KochPreset();   // dynamixel_arm

ParamSchema ServoArmSchema(const ArmPreset& preset);

class ServoArm : public Robot {
 public:
  ServoArm(const ComponentContext& ctx, const Family& family);
  ~ServoArm() override;

  RobotInfo Info() const override { return info_; }
  void Reset(uint64_t seed) override;
  Status Apply(const std::vector<double>& command) override;
  JointState State() const override;
  void Stop() override;

 private:
  using Clock = std::chrono::steady_clock;
  // Pings every servo and checks its model; throws mimic::Error.
  std::vector<uint16_t> CheckServos();
  void EnsurePositionMode();
  // One sync read into state_; a failure becomes a Status (alarm details read for Dynamixel).
  Status ReadState() const;
  Status FromBus(const BusResult& r) const;
  // Goals := present positions, then torque on, each servo answering.
  Status TorqueOn();
  Status SendGoals(const std::vector<double>& goal_rad);
  Status Reconnect();
  void LogBusNotes();  // what the bus learnt of the servos' status return levels
  std::vector<uint8_t> Ids() const { return layout_.ids; }

  const Family& family_;
  mutable ServoBus bus_;
  ArmLayout layout_;
  std::vector<JointCalibration> joints_;
  RobotInfo info_;
  mutable JointState state_;
  std::vector<double> goal_;  // rad, the goals last sent
  std::vector<double> start_pose_;
  double start_speed_ = 0.3;
  bool hold_on_stop_ = false;
  int max_errors_ = 3, reconnect_attempts_ = 3;
  double reconnect_delay_ = 0.5;
  mutable int errors_ = 0;     // bad exchanges in a row
  mutable Status pending_;     // a failure of State(), returned by the next Apply()
  mutable bool lost_ = false;  // the port went away
  Status failed_;              // a failure after which the arm stays stopped
  bool torque_on_ = false;
  Clock::time_point start_ = Clock::now(), next_tick_ = Clock::now();
};

class FeetechArm : public ServoArm {
 public:
  static ParamSchema Schema() { return ServoArmSchema(So101Preset()); }
  explicit FeetechArm(const ComponentContext& ctx) : ServoArm(ctx, Feetech()) {}
};

class DynamixelArm : public ServoArm {
 public:
  static ParamSchema Schema() { return ServoArmSchema(KochPreset()); }
  explicit DynamixelArm(const ComponentContext& ctx) : ServoArm(ctx, Dynamixel()) {}
};

}  // namespace mimic::servo
