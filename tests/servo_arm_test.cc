// feetech_arm and dynamixel_arm as the host builds them (real shared library), on the fake servo
// chains: set-up checks, torque on and the slow move to the start pose, position goals, limits
// checked before anything is sent, Stop (release or hold), each fault of issue 18 ending in an
// error that names the port, the servo and the register, reconnection after an unplug, the guided
// calibration with scripted motion, and the bring-up configs with only `port:` changed.
#include "servo_arm.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <mimic/files.h>
#include <mimic/robot.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <regex>
#include <thread>

#include "calibration.h"
#include "fake_servo_bus.h"
#include "run_yaml.h"

namespace mimic {
namespace {

using servo::FakeServoBus;
using servo::Family;
using ::testing::AllOf;
using ::testing::HasSubstr;

std::vector<FakeServoBus::Servo> Chain(const Family& f) {
  const servo::ArmPreset& p = &f == &servo::Feetech() ? servo::So101Preset() : servo::KochPreset();
  std::vector<FakeServoBus::Servo> out;
  for (size_t i = 0; i < p.ids.size(); ++i) {
    out.push_back({static_cast<uint8_t>(p.ids[i]), f.FindModel(p.models[i])->number,
                   static_cast<int32_t>(1900 + 40 * i)});
  }
  return out;
}

class ServoArmTest : public test::ComponentsTest,
                     public ::testing::WithParamInterface<const char*> {
 protected:
  ServoArmTest()
      : ComponentsTest("mimic_servo", MIMIC_BUILTIN_PLUGIN_DIR),
        family_(*servo::FindFamily(GetParam())),
        fake_(family_, Chain(family_), Options()) {
    fake_.Start();
  }
  FakeServoBus::Options Options() {
    FakeServoBus::Options o;
    o.speed = 6000;
    std::string name = std::string("mimic_servo_link_") + GetParam() + "_" +
                       ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" + std::to_string(::getpid());
    std::replace(name.begin(), name.end(), '/', '_');  // parameterised test names hold one
    o.link = (std::filesystem::temp_directory_path() / name).string();
    return o;
  }
  std::string plugin() const { return std::string(GetParam()) + "_arm"; }
  const servo::ArmPreset& Preset() const {
    return &family_ == &servo::Feetech() ? servo::So101Preset() : servo::KochPreset();
  }
  // The preset arm's six servos, and a bus open on the fake, as mimic_servo calibrate has them.
  servo::ArmLayout Layout() const { return {Preset().joints, {1, 2, 3, 4, 5, 6}, Preset().models, "gripper"}; }
  std::unique_ptr<servo::ServoBus> OpenBus() const {
    auto bus = std::make_unique<servo::ServoBus>(family_, fake_.port(), 1000000, std::chrono::milliseconds(1000));
    bus->Open();
    return bus;
  }
  Robot& Build(const std::string& params = "", const std::string& port = "") {
    ComponentsTest::Build("  arm:\n    interface: robot\n    plugin: " + plugin() +
                              "\n    params: {port: '" + (port.empty() ? fake_.port() : port) +
                              "', control_period: 0.005, start_speed: 2.0, timeout: 1.0" +
                              (params.empty() ? "" : ", " + params) +
                              "}\n  cam: {interface: camera, plugin: pattern_camera}\n",
                          "cam", {"arm"});
    return Get<Robot>("arm");
  }
  std::string BuildError(const std::string& params = "", const std::string& port = "") {
    return ErrorOf([&] { Build(params, port); });
  }
  // What the fake holds (registers), and what it received once it handled all sent so far.
  int Torque(uint8_t id) const { return fake_.Register(id, family_.torque_enable.address, 1); }
  int32_t Goal(uint8_t id) const {
    return fake_.Register(id, family_.goal_position.address, family_.goal_position.size);
  }
  // True once `f` holds, checked for up to 3 s: a packet without a reply lands in the fake when
  // the kernel and the scheduler get to it, later on a busy machine.
  template <class F>
  static bool Eventually(F f) {
    for (int i = 0; i < 1500; ++i) {
      if (f()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return f();
  }
  int Count(uint8_t instruction) const {
    fake_.WaitQuiet();
    return fake_.Count(instruction);
  }
  std::vector<servo::Bytes> Received() const {
    fake_.WaitQuiet();
    return fake_.received();
  }
  std::string Where(int id, const servo::Register& reg) const {
    return fake_.port() + ": servo " + std::to_string(id) + ", " + reg.name + " (" +
           std::to_string(reg.address) + ")";
  }

  const Family& family_;
  FakeServoBus fake_;
};

std::vector<double> Zeros(size_t n = 6) { return std::vector<double>(n, 0.0); }

TEST_P(ServoArmTest, ResetTurnsTorqueOnAndMovesSlowlyToTheStartPose) {
  Robot& arm = Build();
  const RobotInfo info = arm.Info();
  EXPECT_EQ(info.command, CommandKind::kPosition);
  ASSERT_EQ(info.joints.size(), 6u);
  EXPECT_EQ(info.joints[0].name, "shoulder_pan");
  EXPECT_NEAR(info.joints[0].lower, -1.9, 0.002);
  for (int id = 1; id <= 6; ++id) EXPECT_EQ(Torque(id), 0) << id;  // not before Reset
  fake_.ClearReceived();
  arm.Reset(0);
  for (int id = 1; id <= 6; ++id) EXPECT_TRUE(Eventually([&] { return Torque(id) == 1; })) << id;
  // Start pose: the middle of each range (command 0); from 1900 + 40 i ticks at 2 rad/s.
  const JointState s = arm.State();
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_NEAR(s.position[i], CommandToJoint(info.joints[i], CommandKind::kPosition, 0.0), 0.05)
        << i;
  }
  EXPECT_GT(Count(servo::kSyncWrite), 5);  // ramped, not one jump
  EXPECT_GT(Count(servo::kSyncRead), 5);
}

TEST_P(ServoArmTest, ApplySendsOneSyncWriteOfGoalsAndStateOneSyncRead) {
  Robot& arm = Build("max_velocity: 20");
  arm.Reset(0);
  const RobotInfo info = arm.Info();
  fake_.ClearReceived();
  std::vector<double> c = Zeros();
  c[0] = 0.5;
  ASSERT_TRUE(arm.Apply(c).ok());
  EXPECT_TRUE(Eventually([&] { return fake_.Count(servo::kSyncWrite) == 1; }));
  EXPECT_EQ(Received().size(), 1u);  // nothing else on the wire
  const double goal = CommandToJoint(info.joints[0], CommandKind::kPosition, 0.5);
  JointState s;
  for (int i = 0; i < 60; ++i) {
    ASSERT_TRUE(arm.Apply(c).ok());
    s = arm.State();
  }
  servo::JointCalibration nominal;  // no calibration file: 2048 ticks = 0 rad
  const long want = std::lround(servo::RadToTicks(nominal, goal, 4096));
  EXPECT_TRUE(Eventually([&] { return Goal(1) == want; })) << Goal(1) << " " << want;
  EXPECT_EQ(Count(servo::kSyncRead), 60);
  EXPECT_NEAR(s.position[0], goal, 0.01);
  EXPECT_NEAR(s.velocity[0], 0.0, 0.5);
}

TEST_P(ServoArmTest, GoalsAreRampedToMaxVelocity) {
  Robot& arm = Build("max_velocity: 1.0");
  arm.Reset(0);
  const int32_t before = Goal(2);
  std::vector<double> c = Zeros();
  c[1] = 1.0;  // the top of the range: far away
  ASSERT_TRUE(arm.Apply(c).ok());
  // One period's worth at 1 rad/s: 0.005 rad = 3.3 ticks.
  EXPECT_TRUE(Eventually([&] { return Goal(2) != before; }));
  EXPECT_NEAR(Goal(2) - before, 0.005 * 4096 / (2 * M_PI), 0.6);
}

TEST_P(ServoArmTest, BadCommandsAreRefusedBeforeAnythingIsSent) {
  Robot& arm = Build();
  arm.Reset(0);
  fake_.ClearReceived();
  std::vector<double> c = Zeros();
  c[2] = 1.5;
  Status s = arm.Apply(c);
  EXPECT_EQ(s.code(), Status::Code::kError);
  EXPECT_THAT(s.message(),
              HasSubstr("joint 'elbow_flex': command 1.5 is not in [-1, 1]; nothing sent"));
  c[2] = std::nan("");
  EXPECT_THAT(arm.Apply(c).message(), HasSubstr("command nan is not in [-1, 1]"));
  EXPECT_THAT(arm.Apply(Zeros(5)).message(),
              HasSubstr("command has 5 values; the arm has 6 joints"));
  EXPECT_TRUE(Received().empty());
}

TEST_P(ServoArmTest, StopReleasesTorqueOrHolds) {
  {
    Robot& arm = Build();
    arm.Reset(0);
    arm.Stop();
    for (int id = 1; id <= 6; ++id) EXPECT_TRUE(Eventually([&] { return Torque(id) == 0; })) << id;
    ASSERT_TRUE(arm.Apply(Zeros()).ok());  // the next command switches it on again
    EXPECT_TRUE(Eventually([&] { return Torque(1) == 1; }));
    components_.reset();  // the destructor releases it too
    for (int id = 1; id <= 6; ++id) EXPECT_TRUE(Eventually([&] { return Torque(id) == 0; })) << id;
  }
  Robot& arm = Build("on_stop: hold");
  arm.Reset(0);
  arm.Stop();
  for (int id = 1; id <= 6; ++id) {
    EXPECT_EQ(Torque(id), 1) << id;
    EXPECT_TRUE(Eventually([&] { return Goal(id) == fake_.Position(id); })) << id;  // holding
  }
}

TEST_P(ServoArmTest, SetUpErrorsNameThePortTheServoAndWhatToDo) {
  EXPECT_THAT(BuildError("ids: [1, 2, 3, 4, 5, 9]"),
              AllOf(HasSubstr(fake_.port() + ": servo 9, ping: no reply within 1000 ms"),
                    HasSubstr("joint 'gripper'"), HasSubstr("mimic_servo scan")));
  EXPECT_THAT(BuildError("ids: [1, 2, 3, 4, 5, 5]"), HasSubstr("servo 5 is named twice"));
  EXPECT_THAT(BuildError("baud: 12345"),
              HasSubstr("12345 is not a " + std::string(GetParam()) + " baud rate"));
  EXPECT_THAT(BuildError("models: [a, b, c, d, e, f]"),
              HasSubstr("'a' is not a " + std::string(GetParam()) + " model"));
  EXPECT_THAT(BuildError("", "/dev/no_such_adapter"),
              HasSubstr("/dev/no_such_adapter: cannot open"));
}

TEST_P(ServoArmTest, AWrongModelNumberIsRefused) {
  // Servo 3 is not what the config says: another model (or voltage variant).
  const servo::ArmPreset& preset = Preset();
  std::string other;
  for (const servo::Model& m : family_.models) {
    if (other.empty() && m.name != preset.models[2]) other = m.name;
  }
  std::string models = "models: [";
  for (int i = 0; i < 6; ++i) models += (i ? ", " : "") + (i == 2 ? other : preset.models[i]);
  models += "]";
  EXPECT_THAT(BuildError(models),
              AllOf(HasSubstr(Where(3, family_.model_number) + ": reports"),
                    HasSubstr("but joint 'elbow_flex' is configured as " + other)));
}

TEST_P(ServoArmTest, ACorruptedReplyAMissingOneAndOneFromTheWrongIdAreNamed) {
  Robot& arm = Build();
  arm.Reset(0);
  const std::string where = fake_.port() + ": servo 1, " + family_.state.name;
  FakeServoBus::Faults f;
  f.corrupt_replies = 1;
  fake_.set_faults(f);
  arm.State();
  Status s = arm.Apply(Zeros());
  EXPECT_EQ(s.code(), Status::Code::kTimeout);
  EXPECT_THAT(s.message(), AllOf(HasSubstr(where), HasSubstr("corrupted reply")));
  EXPECT_THAT(s.message(), HasSubstr(family_.codec == servo::Feetech().codec ? "checksum" : "CRC"));
  arm.State();  // a good exchange: the count of bad ones in a row starts again
  ASSERT_TRUE(arm.Apply(Zeros()).ok());
  f = {};
  f.drop_replies = 1;
  fake_.set_faults(f);
  arm.State();
  s = arm.Apply(Zeros());
  EXPECT_EQ(s.code(), Status::Code::kTimeout);
  EXPECT_THAT(s.message(), AllOf(HasSubstr(where), HasSubstr("no reply")));
  EXPECT_THAT(s.message(), HasSubstr("servo 2 answered in its turn"));
  arm.State();
  ASSERT_TRUE(arm.Apply(Zeros()).ok());
  f = {};
  f.wrong_id_replies = 1;
  f.wrong_id_from = 6;  // the last servo answers as 7
  fake_.set_faults(f);
  arm.State();
  s = arm.Apply(Zeros());
  EXPECT_THAT(s.message(), AllOf(HasSubstr(fake_.port() + ": servo 6, " + family_.state.name),
                                 HasSubstr("the reply came from servo 7")));
  arm.State();
  EXPECT_TRUE(arm.Apply(Zeros()).ok());  // single glitches: the loop may go on
}

TEST_P(ServoArmTest, AServoThatStopsAnsweringStopsTheArm) {
  Robot& arm = Build("max_errors: 3");
  arm.Reset(0);
  FakeServoBus::Faults f;
  f.silent_id = 4;
  fake_.set_faults(f);
  Status s;
  int calls = 0;
  do {
    arm.State();
    s = arm.Apply(Zeros());
  } while (s.code() == Status::Code::kTimeout && ++calls < 10);
  EXPECT_EQ(calls, 2);
  EXPECT_EQ(s.code(), Status::Code::kError);
  EXPECT_THAT(s.message(), AllOf(HasSubstr(fake_.port() + ": servo 4, " + family_.state.name),
                                 HasSubstr("3 bad replies in a row: servo 4 stopped answering"),
                                 HasSubstr("the arm was stopped")));
  for (int id = 1; id <= 6; ++id)
    EXPECT_TRUE(Eventually([&] { return Torque(id) == 0; })) << id;  // released
  EXPECT_EQ(arm.Apply(Zeros()).code(), Status::Code::kError);        // and stays stopped
}

TEST_P(ServoArmTest, AnAlarmBitStopsTheArmAndSaysWhatItMeans) {
  Robot& arm = Build();
  arm.Reset(0);
  FakeServoBus::Faults f;
  f.alarm_id = 2;
  f.alarm_bits = 0x24;  // overheating and overload (both families use these bits)
  fake_.set_faults(f);
  arm.State();
  const Status s = arm.Apply(Zeros());
  EXPECT_EQ(s.code(), Status::Code::kError);
  EXPECT_THAT(s.message(),
              AllOf(HasSubstr(fake_.port() + ": servo 2, " + family_.state.name),
                    HasSubstr("overheating, overload"), HasSubstr("the arm was stopped")));
  if (family_.hardware_error.size > 0) {
    EXPECT_THAT(s.message(),
                AllOf(HasSubstr("hardware alert"), HasSubstr("hardware_error_status (70) = 0x24")));
  }
  for (int id = 1; id <= 6; ++id) EXPECT_TRUE(Eventually([&] { return Torque(id) == 0; })) << id;
}

TEST_P(ServoArmTest, AnUnpluggedAdapterIsReopenedWithTheStateRereadAndNoStaleCommand) {
  Robot& arm = Build("reconnect_delay: 0.01, max_velocity: 20");
  arm.Reset(0);
  std::vector<double> c = Zeros();
  c[0] = 0.8;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(arm.Apply(c).ok());
  fake_.Unplug();
  arm.State();  // sees the port gone
  // Meanwhile someone pushes joint 0 (torque is on in the fake's servos, so move its goal too).
  fake_.Replug();
  Status s = arm.Apply(Zeros());
  EXPECT_EQ(s.code(), Status::Code::kTimeout);
  EXPECT_THAT(s.message(),
              AllOf(HasSubstr(fake_.port() + ": the port was lost and reopened"),
                    HasSubstr("the state was re-read and the command in flight dropped")));
  // Goals were set to where the servos are, not to the dropped command or an older one.
  for (int id = 1; id <= 6; ++id) {
    EXPECT_TRUE(Eventually([&] { return Goal(id) == fake_.Position(id); })) << id;
  }
  EXPECT_EQ(Torque(1), 1);
  EXPECT_TRUE(arm.Apply(Zeros()).ok());
  // Gone for good: a clear failure after the reopenings.
  fake_.Unplug();
  arm.State();
  s = arm.Apply(Zeros());
  EXPECT_EQ(s.code(), Status::Code::kError);
  EXPECT_THAT(s.message(),
              AllOf(HasSubstr(fake_.port() + ": the port was lost; 3 reopenings failed"),
                    HasSubstr("cannot open")));
}

// The person at the arm, scripted: the middle pose, each joint to both limits, the gripper shut.
class ScriptedHand : public servo::CalibrationUi {
 public:
  ScriptedHand(FakeServoBus& fake, std::vector<int32_t> lo, std::vector<int32_t> mid,
               std::vector<int32_t> hi, int32_t closed)
      : fake_(fake),
        lo_(std::move(lo)),
        mid_(std::move(mid)),
        hi_(std::move(hi)),
        closed_(closed) {}
  void Say(const std::string& text) override { said.push_back(text); }
  bool WaitForUser(const std::function<void()>& sample) override {
    const int step = steps_++;
    if (step == 0) {
      for (size_t i = 0; i < mid_.size(); ++i)
        fake_.MoveByHand(static_cast<uint8_t>(i + 1), mid_[i]);
    } else if (step == 1) {
      for (size_t i = 0; i < mid_.size(); ++i) {  // one joint after the other, in small steps
        const auto id = static_cast<uint8_t>(i + 1);
        for (int32_t t = mid_[i]; t >= lo_[i]; t -= 100) fake_.MoveByHand(id, t), sample();
        fake_.MoveByHand(id, lo_[i]), sample();
        for (int32_t t = lo_[i]; t <= hi_[i]; t += 100) fake_.MoveByHand(id, t), sample();
        fake_.MoveByHand(id, hi_[i]), sample();
        fake_.MoveByHand(id, mid_[i]), sample();
      }
    } else {
      fake_.MoveByHand(static_cast<uint8_t>(mid_.size()), closed_);
    }
    sample();
    return true;
  }
  std::vector<std::string> said;

 private:
  FakeServoBus& fake_;
  std::vector<int32_t> lo_, mid_, hi_;
  int32_t closed_;
  int steps_ = 0;
};

TEST_P(ServoArmTest, GuidedCalibrationWritesAFileTheArmUsesAndRefusesForOtherServos) {
  const servo::ArmLayout layout = Layout();
  const auto bus = OpenBus();
  ScriptedHand hand(fake_, {800, 900, 1000, 1100, 200, 1500}, {2000, 2100, 2050, 1950, 2048, 1600},
                    {3300, 3200, 3100, 3000, 3900, 2900}, 1500);
  const servo::Calibration c = servo::RunCalibration(*bus, layout, hand);
  ASSERT_EQ(c.joints.size(), 6u);
  EXPECT_EQ(c.joints[0].min, 800);
  EXPECT_EQ(c.joints[0].max, 3300);
  EXPECT_EQ(c.joints[0].zero, 2000);
  EXPECT_TRUE(c.joints[5].gripper);
  EXPECT_EQ(c.joints[5].zero, 1500);    // closed
  EXPECT_EQ(c.joints[5].direction, 1);  // open is positive
  EXPECT_THAT(hand.said[1], HasSubstr("both of its limits"));
  const std::filesystem::path file = dir_ / "calibration.yaml";
  servo::SaveCalibration(file, c);
  bus->Close();

  Robot& arm = Build("calibration: '" + file.string() + "'");
  const RobotInfo info = arm.Info();
  EXPECT_NEAR(info.joints[0].lower, (800 - 2000) * 2 * M_PI / 4096, 1e-9);
  EXPECT_NEAR(info.joints[0].upper, (3300 - 2000) * 2 * M_PI / 4096, 1e-9);
  EXPECT_NEAR(info.joints[5].lower, 0.0, 1e-9);  // closed
  arm.Reset(0);
  std::vector<double> c1 = Zeros();
  c1[0] = -1.0;
  for (int i = 0; i < 400 && arm.State().position[0] > info.joints[0].lower + 0.01; ++i) {
    ASSERT_TRUE(arm.Apply(c1).ok());
  }
  EXPECT_NEAR(fake_.Position(1), 800, 8);  // the calibrated limit, reached and not passed
  components_.reset();

  // The same file on other servos: servo 3 reports another model number.
  servo::Calibration other = c;
  other.joints[2].model_number = family_.models[0].number == c.joints[2].model_number
                                     ? family_.models[1].number
                                     : family_.models[0].number;
  servo::SaveCalibration(file, other);
  EXPECT_THAT(BuildError("calibration: '" + file.string() + "'"),
              AllOf(HasSubstr(file.string() + ": joint 'elbow_flex' was calibrated on servo 3 as"),
                    HasSubstr("but servo 3 reports"), HasSubstr("calibrate this arm again")));
  other = c;
  other.joints[1].id = 7;
  servo::SaveCalibration(file, other);
  EXPECT_THAT(
      BuildError("calibration: '" + file.string() + "'"),
      HasSubstr("joint 1 is 'shoulder_lift' on servo 7, the arm has 'shoulder_lift' on servo 2"));
  other = c;
  other.family = &family_ == &servo::Feetech() ? "dynamixel" : "feetech";
  servo::SaveCalibration(file, other);
  EXPECT_THAT(BuildError("calibration: '" + file.string() + "'"), HasSubstr("written for"));
}

TEST_P(ServoArmTest, CalibrationRefusesAJointThatDidNotMove) {
  const servo::ArmLayout layout = Layout();
  const auto bus = OpenBus();
  ScriptedHand lazy(fake_, {800, 900, 2050, 1100, 200, 1500}, {2000, 2100, 2050, 1950, 2048, 1600},
                    {3300, 3200, 2100, 3000, 3900, 2900}, 1500);
  EXPECT_THAT(ErrorOf([&] { servo::RunCalibration(*bus, layout, lazy); }),
              AllOf(HasSubstr(fake_.port() + ": servo 3"),
                    HasSubstr("joint 'elbow_flex' moved only 50 ticks")));
}

// Bus behaviours the vendors' specifications allow, which the fake shows on request.
TEST_P(ServoArmTest, AnAdapterThatHandsBackEveryPacketIsUnderstood) {
  FakeServoBus::Faults echo;
  echo.echo = true;  // transmit tied to receive: each request comes back before its reply
  fake_.set_faults(echo);
  Robot& arm = Build();
  arm.Reset(0);
  for (uint8_t id = 1; id <= 6; ++id) EXPECT_EQ(Torque(id), 1) << "servo " << int(id);
  std::vector<double> c = Zeros();
  c[1] = 0.2;
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(arm.Apply(c).ok()) << i;
  const JointState st = arm.State();
  EXPECT_NEAR(st.position[1], CommandToJoint(arm.Info().joints[1], CommandKind::kPosition, 0.2), 0.01);
}

TEST_P(ServoArmTest, ServosWhoseStatusReturnLevelLeavesOutRepliesStillWork) {
  const servo::Register& level = family_.status_return_level;
  if (&family_ == &servo::Dynamixel()) {
    fake_.SetRegister(1, level.address, 1, 0);  // pings only (a RAM setting)
    fake_.SetRegister(2, level.address, 1, 1);  // pings and reads, no write replies
  } else {
    fake_.SetRegister(1, level.address, 1, 0);  // reads and pings, no write replies
  }
  Robot& arm = Build();
  arm.Reset(0);  // torque on: one write to each servo
  for (uint8_t id = 1; id <= 6; ++id) EXPECT_EQ(Torque(id), 1) << "servo " << int(id);
  std::vector<double> c = Zeros();
  c[0] = -0.3;
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(arm.Apply(c).ok()) << i;
  EXPECT_NEAR(arm.State().position[0], CommandToJoint(arm.Info().joints[0], CommandKind::kPosition, -0.3), 0.01);
  if (&family_ == &servo::Dynamixel()) {
    EXPECT_EQ(fake_.Register(1, level.address, 1), 2);  // set to answer everything
    EXPECT_EQ(fake_.Register(2, level.address, 1), 1);  // left as it was: writes not waited for
  }
}

TEST_P(ServoArmTest, APositionReadPastOneTurnWithTorqueOffIsTheOneTheServoHolds) {
  // A Dynamixel with torque off counts on past 4095 (turned by hand past the wrap); torque on
  // brings it back within the turn. The driver reads the position within the turn from the start.
  fake_.MoveByHand(1, 1900 + family_.ticks_per_turn);
  Robot& arm = Build();
  const double here = (1900 - 2048) * 2 * M_PI / 4096;
  EXPECT_NEAR(arm.State().position[0], here, 1e-6);
  arm.Reset(0);
  EXPECT_GE(Goal(1), 0);
  EXPECT_LT(Goal(1), family_.ticks_per_turn);
  EXPECT_NEAR(arm.State().position[0], 0.0, 0.06);  // the start pose (the middle), reached
}

TEST_P(ServoArmTest, CalibrationRefusesAJointWhoseRangeCrossesTheTurn) {
  // Both families: an STS reads 4095 then 0; a Dynamixel with torque off 4095 then 4096 (its
  // position within the turn jumps the same way once torque is on).
  const servo::ArmLayout layout = Layout();
  const auto bus = OpenBus();
  ScriptedHand hand(fake_, {2800, 900, 1000, 1100, 200, 1500}, {3600, 2100, 2050, 1950, 2048, 1600},
                    {4600, 3200, 3100, 3000, 3900, 2900}, 1500);
  EXPECT_THAT(ErrorOf([&] { servo::RunCalibration(*bus, layout, hand); }),
              HasSubstr("joint 'shoulder_pan' crossed the encoder's wrap point"));
}

// configs/*_bringup.yaml on the fake bus: only `port:` differs from the real arm.
TEST_P(ServoArmTest, TheBringUpConfigRunsWithOnlyThePortChanged) {
  const std::string name = &family_ == &servo::Feetech() ? "so101_bringup" : "koch_bringup";
  std::string yaml =
      ReadFile(std::filesystem::path(MIMIC_SOURCE_DIR) / "configs" / (name + ".yaml"));
  const std::regex port_line("\n      port: [^\n]*\n");
  ASSERT_TRUE(std::regex_search(yaml, port_line));
  yaml = std::regex_replace(yaml, port_line, "\n      port: " + fake_.port() + "\n");
  ASSERT_EQ(test::RunYaml(dir_, yaml, registry_), 0);
  const auto summary = test::RunSummary(dir_);
  EXPECT_TRUE(std::filesystem::exists(dir_ / "run/01_exercise/joints.png"));
  EXPECT_NE(summary.dump().find("error_rad_gripper"), std::string::npos);
}

// The programs a user runs: the fake chain as a process, found by `mimic_servo scan`.
TEST(ServoTools, TheFakeServosBinaryAnswersTheScanTool) {
  for (const std::string family : {"feetech", "dynamixel"}) {
    const std::string link =
        (std::filesystem::temp_directory_path() / ("mimic_servo_tools_" + family + "_" + std::to_string(::getpid()))).string();
    std::filesystem::remove(link);
    const std::string fake = std::string(MIMIC_FAKE_SERVOS) + " --family " + family + " --link " +
                             link + " > " + link + ".out 2>&1 & echo $!";
    FILE* f = ::popen(fake.c_str(), "r");
    ASSERT_NE(f, nullptr);
    char pid[32] = {};
    ASSERT_NE(std::fgets(pid, sizeof pid, f), nullptr);
    ::pclose(f);
    for (int i = 0; i < 1000 && !std::filesystem::exists(link); ++i) {  // a busy machine: 10 s
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    const std::string scan = std::string(MIMIC_SERVO_TOOL) + " scan --family " + family +
                             " --port " + link + " --max-id 8 --timeout-ms 500 2>&1";
    FILE* s = ::popen(scan.c_str(), "r");
    ASSERT_NE(s, nullptr);
    std::string out;
    char line[256];
    while (std::fgets(line, sizeof line, s) != nullptr) out += line;
    const int status = ::pclose(s);
    ::kill(std::atoi(pid), SIGTERM);
    out = out.substr(0, 1000);  // enough to see what went wrong
    EXPECT_EQ(status, 0) << out;
    EXPECT_THAT(out, HasSubstr("6 servo(s) answered on " + link));
    EXPECT_THAT(out, HasSubstr(family == "feetech" ? "id   6  sts3215 (777)"
                                                   : "id   1  xl430-w250 (1060)"));
  }
}

INSTANTIATE_TEST_SUITE_P(Families, ServoArmTest, ::testing::Values("feetech", "dynamixel"),
                         [](const auto& info) { return std::string(info.param); });

}  // namespace
}  // namespace mimic
