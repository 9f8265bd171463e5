// FakeServoBus: a chain of servos that is not there, on a pseudo-terminal, for either family.
// Each servo has a register table (model number, id, torque enable, goal/present position and
// velocity, hardware error status) and, with torque on, moves toward its goal at a set speed; with
// torque off a test (or the calibration script) moves it "by hand". Faults can be switched on to
// see a driver cope. At `wire_baud` the replies are held back by the time their bytes, and the
// request's, would take on a real bus, so a control period measured on it is the real one.
// `mimic_fake_servos` (fake_servos_main.cc) serves it for users.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "family.h"

namespace mimic::servo {

class FakeServoBus {
 public:
  struct Servo {
    uint8_t id = 1;
    uint16_t model_number = 777;
    int32_t position = 2048;  // ticks at start
  };
  struct Options {
    double speed = 3000.0;  // ticks per second a servo moves toward its goal
    int wire_baud = 0;      // > 0: reply no sooner than the bytes would take at this baud
    std::string link;       // a symbolic link made to the pseudo-terminal ("" none)
  };
  struct Faults {
    int corrupt_replies = 0;   // damage the checksum of the next N replies
    int drop_replies = 0;      // swallow the next N replies
    int wrong_id_replies = 0;  // answer the next N as servo id + 1 ...
    int wrong_id_from = -1;    // ... only those of this servo (-1: any)
    int silent_id = -1;        // this servo no longer answers at all
    int alarm_id = -1;         // this servo reports `alarm_bits` ...
    uint8_t alarm_bits = 0;    // ... Feetech: in its error byte; Dynamixel: in register 70,
                               // with the alert bit (0x80) in its error byte
    bool echo = false;         // the adapter hands every packet back before the replies
  };

  FakeServoBus(const Family& family, std::vector<Servo> servos, Options options);
  FakeServoBus(const Family& family, std::vector<Servo> servos)
      : FakeServoBus(family, std::move(servos), Options{}) {}
  ~FakeServoBus();
  FakeServoBus(const FakeServoBus&) = delete;
  FakeServoBus& operator=(const FakeServoBus&) = delete;

  // Opens the pseudo-terminal and serves it on a thread of its own. Throws std::runtime_error.
  void Start();
  void Shutdown();
  // The device a driver opens: the link if one was asked for, else the pseudo-terminal.
  std::string port() const;
  // The adapter is pulled out: the pseudo-terminal closes (a driver reading it sees the port
  // gone) and the link is removed. Replug() makes a new one and points the link at it.
  void Unplug();
  void Replug();

  void set_faults(const Faults& f);
  // Moves a servo whose torque is off (a hand turning the joint).
  void MoveByHand(uint8_t id, int32_t ticks);
  int32_t Position(uint8_t id) const;  // present position, ticks
  int32_t Register(uint8_t id, uint16_t address, int size) const;
  // Sets a register as a servo's own configuration would (e.g. its status return level, which
  // decides what it answers: Family::reads_reply_from, writes_reply_from).
  void SetRegister(uint8_t id, uint16_t address, int size, int32_t value);
  // Every instruction packet received, as it came on the wire.
  std::vector<Bytes> received() const;
  void ClearReceived();
  int Count(uint8_t instruction) const;  // instruction packets of that kind received
  // Waits (at most `timeout`) until every byte sent to the fake so far has been handled: what a
  // test calls before it looks at the registers after a packet that has no reply.
  bool WaitQuiet(std::chrono::milliseconds timeout = std::chrono::milliseconds(500)) const;

 private:
  struct State {
    Servo spec;
    uint8_t mem[256] = {};
    double position = 0, velocity = 0;  // ticks, ticks/s
  };
  void OpenPty();
  void ClosePty();
  void Serve();
  void Advance();
  void Handle(const Frame& frame, Bytes* out);
  void Reply(State& s, const Bytes& data, Bytes* out);
  State* Find(uint8_t id);
  void Sync(State& s);  // present position/velocity into the register table
  void Put(State& s, const struct Register& reg, int32_t value);
  int32_t Get(const State& s, uint16_t address, int size) const;

  const Family& family_;
  Options options_;
  mutable std::mutex mutex_;
  std::vector<State> servos_;
  Faults faults_;
  std::vector<Bytes> received_;
  int master_ = -1, slave_ = -1;
  std::string pty_;
  std::atomic<bool> quit_{false};
  std::atomic<bool> busy_{false};  // bytes read and not yet handled
  std::thread thread_;
  std::chrono::steady_clock::time_point last_advance_, bus_free_at_;
};

}  // namespace mimic::servo
