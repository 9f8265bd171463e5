// The serial_arm example driver against a fake device on a loopback socket and on a
// pseudo-terminal: normal exchange, timeouts, a device that hangs up mid-run, limits checked
// before anything is sent, STOP on the way out.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <pty.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include <mimic/robot.h>

#include "fake_arm_device.h"
#include "run_yaml.h"

namespace mimic {
namespace {

using ::testing::HasSubstr;
using serial_arm::FakeArmDevice;
namespace fs = std::filesystem;

// A fake arm listening on 127.0.0.1 (an ephemeral port), one connection at a time.
class TcpFakeArm {
 public:
  explicit TcpFakeArm(size_t joints = 6) : device(joints) {
    server_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(server_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    EXPECT_EQ(::listen(server_, 4), 0);
    socklen_t len = sizeof addr;
    ::getsockname(server_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    thread_ = std::thread([this] {
      while (!quit_) {
        pollfd p{server_, POLLIN, 0};
        if (::poll(&p, 1, 20) <= 0) continue;
        const int fd = ::accept(server_, nullptr, nullptr);
        if (fd < 0) continue;
        ++connections;
        device.Serve(fd, quit_);
        ::close(fd);
      }
    });
  }
  ~TcpFakeArm() { Shutdown(); }
  void Shutdown() {
    quit_ = true;
    if (thread_.joinable()) thread_.join();
    if (server_ >= 0) ::close(server_);
    server_ = -1;
  }
  std::string address() const { return "tcp://127.0.0.1:" + std::to_string(port_); }
  int Count(const std::string& prefix) const {
    int n = 0;
    for (const std::string& line : device.received()) n += line.rfind(prefix, 0) == 0;
    return n;
  }

  FakeArmDevice device;
  std::atomic<int> connections{0};

 private:
  int server_ = -1;
  int port_ = 0;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

class ArmDriverTest : public test::ComponentsTest {
 protected:
  ArmDriverTest() : ComponentsTest("mimic_arm", MIMIC_BUILTIN_PLUGIN_DIR) {}
  // serial_arm with `params`, in a whole pipeline (a camera and a stage that are never used).
  Robot& Build(const std::string& params) {
    ComponentsTest::Build("  arm:\n    interface: robot\n    plugin: serial_arm\n    params: {" + params +
                              "}\n  cam: {interface: camera, plugin: pattern_camera}\n",
                          "cam", {"arm"});
    return Get<Robot>("arm");
  }
  std::string BuildError(const std::string& params) {
    return ErrorOf([&] { Build(params); });
  }
};

std::vector<double> Cmd(double first, size_t n = 6) {
  std::vector<double> c(n, 0.0);
  c[0] = first;
  return c;
}

TEST_F(ArmDriverTest, TcpExchangeMovesTheArmAndStopsOnTheWayOut) {
  TcpFakeArm fake;
  Robot& arm = Build("port: '" + fake.address() + "', control_period: 0.01");
  EXPECT_EQ(arm.Info().joints.size(), 6u);
  arm.Reset(0);
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(arm.Apply(Cmd(0.5)).ok()) << i;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(elapsed, 0.18);  // paced to the control period: 20 commands take about 0.2 s
  const JointState s = arm.State();
  EXPECT_GT(s.position[0], 0.02);  // moving toward +, up to 20 * 0.5 * 1.0 rad/s * 0.01 s = 0.1
  EXPECT_LE(s.position[0], 0.1 + 1e-6);
  EXPECT_NEAR(s.position[1], 0.0, 1e-9);
  const auto lines = fake.device.received();
  ASSERT_GE(lines.size(), 3u);
  EXPECT_EQ(lines[0], "HELLO");
  EXPECT_EQ(lines[1], "READ");
  EXPECT_EQ(lines[2], "MOVE 0.005000 0.000000 0.000000 0.000000 0.000000 0.000000");
  EXPECT_EQ(fake.Count("MOVE"), 20);
  components_.reset();  // the host destroys the component: STOP goes out first
  EXPECT_EQ(fake.Count("STOP"), 1);
}

TEST_F(ArmDriverTest, PseudoTerminalAsASerialPort) {
  int master = -1, slave = -1;
  char name[256];
  ASSERT_EQ(::openpty(&master, &slave, name, nullptr, nullptr), 0);
  termios tio{};
  ::tcgetattr(slave, &tio);
  ::cfmakeraw(&tio);
  ::tcsetattr(slave, TCSANOW, &tio);
  FakeArmDevice device(6);
  std::atomic<bool> quit{false};
  std::thread serve([&] { device.Serve(master, quit); });
  {
    Robot& arm = Build(std::string("port: ") + name + ", baud: 57600, control_period: 0.005");
    arm.Reset(0);
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(arm.Apply(Cmd(-1.0)).ok());
    EXPECT_LT(arm.State().position[0], 0.0);
    components_.reset();
  }
  quit = true;
  serve.join();
  EXPECT_EQ(device.moves(), 5);
  EXPECT_EQ(device.stops(), 1);
  ::close(master);
  ::close(slave);
}

TEST_F(ArmDriverTest, ASilentDeviceTimesOutThenFailsAndIsToldToStop) {
  TcpFakeArm fake;
  Robot& arm = Build("port: '" + fake.address() + "', control_period: 0.005, timeout: 0.05, max_timeouts: 3");
  arm.Reset(0);
  fake.device.set_faults({0, -1, /*mute=*/true});
  const Status a = arm.Apply(Cmd(0.1));
  EXPECT_EQ(a.code(), Status::Code::kTimeout);
  EXPECT_THAT(a.message(), HasSubstr("no reply within 50 ms"));
  EXPECT_EQ(arm.Apply(Cmd(0.1)).code(), Status::Code::kTimeout);
  const Status c = arm.Apply(Cmd(0.1));
  EXPECT_EQ(c.code(), Status::Code::kError);
  EXPECT_THAT(c.message(), HasSubstr("3 replies in a row later than 50 ms; the arm was told to stop"));
  EXPECT_EQ(fake.Count("STOP"), 1);
}

TEST_F(ArmDriverTest, ADeviceThatHangsUpIsReconnectedAndTheStateReread) {
  TcpFakeArm fake;
  Robot& arm = Build("port: '" + fake.address() + "', control_period: 0.005, reconnect_delay: 0.01");
  arm.Reset(0);
  fake.device.set_faults({0, /*hang_up_after=*/3, false});
  std::vector<Status::Code> codes;
  for (int i = 0; i < 6; ++i) codes.push_back(arm.Apply(Cmd(0.2)).code());
  using C = Status::Code;
  EXPECT_EQ(codes, (std::vector<C>{C::kOk, C::kOk, C::kOk, C::kTimeout, C::kOk, C::kOk}));
  EXPECT_EQ(fake.connections, 2);
  EXPECT_EQ(fake.Count("HELLO"), 2);
  EXPECT_EQ(fake.Count("READ"), 2);  // after each connection, before any further move
  EXPECT_EQ(fake.device.moves(), 5);  // the dropped command was not replayed

  // A device that is gone for good: a clear failure after the reconnection attempts.
  fake.device.set_faults({0, /*hang_up_after=*/0, false});
  fake.Shutdown();
  Status s = arm.Apply(Cmd(0.2));
  EXPECT_EQ(s.code(), Status::Code::kError);
  EXPECT_THAT(s.message(), HasSubstr("connection lost; 3 reconnection attempts failed"));
}

TEST_F(ArmDriverTest, OutOfLimitCommandsAreRefusedBeforeAnythingIsSent) {
  TcpFakeArm fake;
  Robot& arm = Build("port: '" + fake.address() + "', control_period: 0.02, "
                     "upper: [0.01, 1.5, 2.5, 2.6, 1.7, 3.0]");
  arm.Reset(0);
  Status s = arm.Apply(Cmd(1.0));  // 0 + 1.0 * 1 rad/s * 0.02 s = 0.02 > 0.01
  EXPECT_EQ(s.code(), Status::Code::kError);
  EXPECT_THAT(s.message(), HasSubstr("joint 'j0': target 0.02 rad is outside [-2.6, 0.01]; nothing sent"));
  s = arm.Apply(Cmd(1.5));
  EXPECT_THAT(s.message(), HasSubstr("command 1.5 is not in [-1, 1]"));
  s = arm.Apply(Cmd(std::nan("")));
  EXPECT_THAT(s.message(), HasSubstr("command nan is not in [-1, 1]"));
  s = arm.Apply(Cmd(0.1, 5));
  EXPECT_THAT(s.message(), HasSubstr("command has 5 values; the arm has 6 joints"));
  EXPECT_EQ(fake.Count("MOVE"), 0);
  EXPECT_TRUE(arm.Apply(Cmd(0.4)).ok());  // 0.008: inside
  EXPECT_EQ(fake.Count("MOVE"), 1);
}

TEST_F(ArmDriverTest, AnArmThatDoesNotFollowIsStopped) {
  TcpFakeArm fake;
  Robot& arm = Build("port: '" + fake.address() + "', control_period: 0.005, max_following_error: 0.02");
  arm.Reset(0);
  FakeArmDevice::Faults frozen;
  frozen.frozen = true;
  fake.device.set_faults(frozen);
  Status s;
  int sent = 0;
  while ((s = arm.Apply(Cmd(1.0))).ok() && sent < 100) ++sent;
  // 1 rad/s * 5 ms per command: the setpoint leaves the frozen arm 0.02 rad behind after 4-5.
  EXPECT_LE(sent, 6);
  EXPECT_THAT(s.message(), HasSubstr("joint 'j0': trails its setpoint by"));
  EXPECT_THAT(s.message(), HasSubstr("the arm was told to stop"));
  EXPECT_EQ(fake.Count("STOP"), 1);
}

TEST_F(ArmDriverTest, ClampModeSendsTheLimitInstead) {
  TcpFakeArm fake;
  Robot& arm = Build("port: '" + fake.address() + "', control_period: 0.02, on_limit: clamp, "
                     "upper: [0.01, 1.5, 2.5, 2.6, 1.7, 3.0]");
  arm.Reset(0);
  EXPECT_TRUE(arm.Apply(Cmd(1.0)).ok());
  EXPECT_EQ(fake.device.received().back(), "MOVE 0.010000 0.000000 0.000000 0.000000 0.000000 0.000000");
}

TEST_F(ArmDriverTest, ResetDrivesHomeSlowly) {
  TcpFakeArm fake;
  Robot& arm = Build("port: '" + fake.address() + "', control_period: 0.005, home: [0.05, 0, 0, 0, 0, -0.03]");
  arm.Reset(0);
  EXPECT_NEAR(arm.State().position[0], 0.05, 0.011);
  EXPECT_NEAR(arm.State().position[5], -0.03, 0.011);
  EXPECT_GT(fake.Count("MOVE"), 3);  // in steps, not one jump
}

TEST_F(ArmDriverTest, WrongDevicesAreClearErrors) {
  TcpFakeArm five(5);
  EXPECT_THAT(BuildError("port: '" + five.address() + "'"), HasSubstr("the arm has 5 joints; 'joints' names 6"));
  EXPECT_THAT(BuildError("port: 'tcp://127.0.0.1:1'"), HasSubstr("cannot connect"));
  EXPECT_THAT(BuildError("port: /dev/no_such_tty"), HasSubstr("/dev/no_such_tty: cannot open"));
  EXPECT_THAT(BuildError("port: /dev/null"), HasSubstr("/dev/null: not a serial port"));
  EXPECT_THAT(BuildError("port: 'tcp://127.0.0.1:1', lower: [0, 0]"), HasSubstr("parameter 'lower' has 2 values"));
}

}  // namespace
}  // namespace mimic
