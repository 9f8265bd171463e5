#include "fake_servo_bus.h"

#include <poll.h>
#include <pty.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace mimic::servo {

using Clock = std::chrono::steady_clock;

FakeServoBus::FakeServoBus(const Family& family, std::vector<Servo> servos, Options options)
    : family_(family), options_(std::move(options)) {
  for (const Servo& spec : servos) {
    State s;
    s.spec = spec;
    s.position = spec.position;
    Put(s, family_.model_number, spec.model_number);
    Put(s, family_.id, spec.id);
    Put(s, family_.baud, family_.BaudValue(1000000));
    Put(s, family_.operating_mode, family_.position_mode);
    Put(s, family_.goal_position, spec.position);
    if (family_.hardware_error.size > 0) Put(s, family_.hardware_error, 0);
    Put(s, family_.status_return_level, family_.writes_reply_from);  // answers everything
    Sync(s);
    servos_.push_back(s);
  }
}

FakeServoBus::~FakeServoBus() { Shutdown(); }

void FakeServoBus::Start() {
  OpenPty();
  last_advance_ = Clock::now();
  bus_free_at_ = last_advance_;
  quit_ = false;
  thread_ = std::thread([this] { Serve(); });
}

void FakeServoBus::Shutdown() {
  quit_ = true;
  if (thread_.joinable()) thread_.join();
  ClosePty();
}

std::string FakeServoBus::port() const { return options_.link.empty() ? pty_ : options_.link; }

void FakeServoBus::Unplug() { Shutdown(); }

void FakeServoBus::Replug() { Start(); }

void FakeServoBus::OpenPty() {
  char name[256];
  if (::openpty(&master_, &slave_, name, nullptr, nullptr) != 0) {
    throw std::runtime_error(std::string("openpty: ") + std::strerror(errno));
  }
  termios tio{};
  ::tcgetattr(slave_, &tio);
  ::cfmakeraw(&tio);
  ::tcsetattr(slave_, TCSANOW, &tio);
  pty_ = name;
  if (!options_.link.empty()) {
    ::unlink(options_.link.c_str());
    if (::symlink(pty_.c_str(), options_.link.c_str()) != 0) {
      throw std::runtime_error("cannot link " + options_.link + " to " + pty_ + ": " +
                               std::strerror(errno));
    }
  }
}

void FakeServoBus::ClosePty() {
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);  // kept open till now so the driver may reopen it
  master_ = slave_ = -1;
  if (!options_.link.empty()) ::unlink(options_.link.c_str());
}

void FakeServoBus::set_faults(const Faults& f) {
  std::lock_guard<std::mutex> lock(mutex_);
  faults_ = f;
}

void FakeServoBus::MoveByHand(uint8_t id, int32_t ticks) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (State* s = Find(id)) {
    s->position = ticks;
    s->velocity = 0;
    Sync(*s);
  }
}

int32_t FakeServoBus::Position(uint8_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const State& s : servos_) {
    if (s.spec.id == id) return static_cast<int32_t>(std::lround(s.position));
  }
  return 0;
}

int32_t FakeServoBus::Register(uint8_t id, uint16_t address, int size) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const State& s : servos_) {
    if (s.spec.id == id) return Get(s, address, size);
  }
  return 0;
}

void FakeServoBus::SetRegister(uint8_t id, uint16_t address, int size, int32_t value) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (State* s = Find(id)) Put(*s, {address, static_cast<uint16_t>(size), ""}, value);
}

std::vector<Bytes> FakeServoBus::received() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return received_;
}

void FakeServoBus::ClearReceived() {
  std::lock_guard<std::mutex> lock(mutex_);
  received_.clear();
}

int FakeServoBus::Count(uint8_t instruction) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Frame f;
  int n = 0;
  for (const Bytes& b : received_) {
    size_t consumed = 0;
    std::string why;
    if (family_.codec->Scan(b.data(), b.size(), &f, &consumed, &why) == ScanResult::kFrame &&
        f.instruction == instruction) {
      ++n;
    }
  }
  return n;
}

bool FakeServoBus::WaitQuiet(std::chrono::milliseconds timeout) const {
  const auto deadline = Clock::now() + timeout;
  int quiet = 0;
  while (Clock::now() < deadline) {
    int pending = 0;
    if (master_ >= 0) ::ioctl(master_, FIONREAD, &pending);
    quiet = (pending == 0 && !busy_) ? quiet + 1 : 0;
    // The kernel hands bytes from one end of a pseudo-terminal to the other on a work queue:
    // nothing pending for 20 ms in a row, not just once, means nothing is on its way.
    if (quiet >= 20) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

FakeServoBus::State* FakeServoBus::Find(uint8_t id) {
  for (State& s : servos_) {
    if (s.spec.id == id) return &s;
  }
  return nullptr;
}

void FakeServoBus::Put(State& s, const struct Register& reg, int32_t value) {
  const Bytes b = family_.Encode(value, reg.size);
  std::copy(b.begin(), b.end(), s.mem + reg.address);
}

int32_t FakeServoBus::Get(const State& s, uint16_t address, int size) const {
  return family_.Decode(s.mem + address, size);
}

void FakeServoBus::Sync(State& s) {
  const int32_t ticks = static_cast<int32_t>(std::lround(s.position));
  const bool torque_off = s.mem[family_.torque_enable.address] == 0;
  Put(s, family_.present_position, family_.multi_turn_when_off && torque_off ? ticks : family_.WithinTurn(ticks));
  Put(s, family_.present_velocity,
      static_cast<int32_t>(std::lround(s.velocity / family_.ticks_per_s_per_velocity)));
}

void FakeServoBus::Advance() {
  const Clock::time_point now = Clock::now();
  const double dt = std::chrono::duration<double>(now - last_advance_).count();
  last_advance_ = now;
  if (dt <= 0) return;
  for (State& s : servos_) {
    if (s.mem[family_.torque_enable.address] == 0) {
      s.velocity = 0;
    } else {
      const double goal = Get(s, family_.goal_position.address, family_.goal_position.size);
      const double step = std::clamp(goal - s.position, -options_.speed * dt, options_.speed * dt);
      s.position += step;
      s.velocity = step / dt;
    }
    Sync(s);
  }
}

void FakeServoBus::Reply(State& s, const Bytes& data, Bytes* out) {
  if (faults_.silent_id == s.spec.id) return;
  if (faults_.drop_replies > 0) {
    --faults_.drop_replies;
    return;
  }
  uint8_t id = s.spec.id;
  if (faults_.wrong_id_replies > 0 &&
      (faults_.wrong_id_from < 0 || faults_.wrong_id_from == s.spec.id)) {
    --faults_.wrong_id_replies;
    id = static_cast<uint8_t>(id + 1);
  }
  uint8_t error = 0;
  if (faults_.alarm_id == s.spec.id) {
    if (family_.hardware_error.size > 0) {
      s.mem[family_.hardware_error.address] = faults_.alarm_bits;
      error = 0x80;
    } else {
      error = faults_.alarm_bits;
    }
  }
  Bytes packet = family_.codec->EncodeStatus(id, error, data);
  if (faults_.corrupt_replies > 0) {
    --faults_.corrupt_replies;
    packet.back() ^= 0x5A;
  }
  out->insert(out->end(), packet.begin(), packet.end());
}

void FakeServoBus::Handle(const Frame& f, Bytes* out) {
  const int ab = family_.codec->address_bytes();
  const Bytes& p = f.params;
  auto word = [&](size_t at) -> uint16_t {
    return ab == 1 ? p[at] : static_cast<uint16_t>(p[at] | (p[at + 1] << 8));
  };
  auto write_mem = [&](State& s, uint16_t address, const uint8_t* data, size_t n) {
    if (address + n > sizeof s.mem) return;
    const bool was_off = s.mem[family_.torque_enable.address] == 0;
    std::memcpy(s.mem + address, data, n);
    if (address == family_.id.address && n >= 1) s.spec.id = data[0];
    if (was_off && s.mem[family_.torque_enable.address] != 0) {
      // Torque on in position mode: a Dynamixel's position is back within one turn.
      s.position += family_.WithinTurn(static_cast<int32_t>(std::lround(s.position))) - std::lround(s.position);
      Sync(s);
    }
  };
  // What its status return level lets a servo answer.
  auto level = [&](const State& s) { return s.mem[family_.status_return_level.address]; };
  switch (f.instruction) {
    case kPing: {
      State* s = Find(f.id);
      if (s == nullptr) return;
      Bytes data;
      if (family_.hardware_error.size > 0) {  // Dynamixel: model number and firmware version
        data = {static_cast<uint8_t>(s->spec.model_number & 0xFF),
                static_cast<uint8_t>(s->spec.model_number >> 8), 52};
      }
      Reply(*s, data, out);
      return;
    }
    case kRead: {
      State* s = Find(f.id);
      if (s == nullptr || p.size() < static_cast<size_t>(2 * ab)) return;
      const uint16_t address = word(0), length = word(ab);
      if (address + length > sizeof s->mem || level(*s) < family_.reads_reply_from) return;
      Reply(*s, Bytes(s->mem + address, s->mem + address + length), out);
      return;
    }
    case kWrite: {
      State* s = Find(f.id);
      if (s == nullptr || p.size() < static_cast<size_t>(ab)) return;
      const uint16_t address = word(0);
      const bool answer = level(*s) >= family_.writes_reply_from;  // the level before this write
      write_mem(*s, address, p.data() + ab, p.size() - ab);
      if (answer) Reply(*s, {}, out);
      return;
    }
    case kReboot: {
      State* s = Find(f.id);
      if (s == nullptr) return;
      if (family_.hardware_error.size > 0) s->mem[family_.hardware_error.address] = 0;
      Reply(*s, {}, out);
      return;
    }
    case kSyncRead: {
      if (p.size() < static_cast<size_t>(2 * ab)) return;
      const uint16_t address = word(0), length = word(ab);
      for (size_t i = 2 * ab; i < p.size(); ++i) {
        State* s = Find(p[i]);
        if (s == nullptr || address + length > sizeof s->mem || level(*s) < family_.reads_reply_from) continue;
        Reply(*s, Bytes(s->mem + address, s->mem + address + length), out);
      }
      return;
    }
    case kSyncWrite: {
      if (p.size() < static_cast<size_t>(2 * ab)) return;
      const uint16_t address = word(0), length = word(ab);
      for (size_t i = 2 * ab; i + 1 + length <= p.size(); i += 1 + length) {
        if (State* s = Find(p[i])) write_mem(*s, address, p.data() + i + 1, length);
      }
      return;
    }
    default:
      return;
  }
}

void FakeServoBus::Serve() {
  Bytes buffer;
  while (!quit_) {
    busy_ = !buffer.empty();
    pollfd pfd{master_, POLLIN, 0};
    const int rc = ::poll(&pfd, 1, 5);
    if (rc <= 0) {
      // A servo moves whether or not a packet comes: one left short of its goal by the time
      // the last packet arrived gets there on its own, as a real one does.
      std::lock_guard<std::mutex> lock(mutex_);
      Advance();
      continue;
    }
    busy_ = true;
    uint8_t buf[512];
    const ssize_t n = ::read(master_, buf, sizeof buf);
    if (n <= 0) {
      // EIO: nobody holds the other end right now; the driver may come back.
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }
    buffer.insert(buffer.end(), buf, buf + n);
    for (;;) {
      Frame frame;
      size_t consumed = 0;
      std::string why;
      const ScanResult s =
          family_.codec->Scan(buffer.data(), buffer.size(), &frame, &consumed, &why);
      if (s == ScanResult::kNeedMore) {
        buffer.erase(buffer.begin(), buffer.begin() + static_cast<long>(consumed));
        break;
      }
      if (s == ScanResult::kCorrupt) {  // a real servo ignores a damaged packet
        buffer.erase(buffer.begin(), buffer.begin() + static_cast<long>(consumed));
        continue;
      }
      Bytes raw(buffer.begin() + static_cast<long>(consumed - frame.wire_size),
                buffer.begin() + static_cast<long>(consumed));
      buffer.erase(buffer.begin(), buffer.begin() + static_cast<long>(consumed));
      Bytes out;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        received_.push_back(raw);
        if (faults_.echo) out = raw;
        Advance();
        Handle(frame, &out);
      }
      if (options_.wire_baud > 0) {
        const double seconds = (raw.size() + out.size()) * 10.0 / options_.wire_baud;
        bus_free_at_ =
            std::max(bus_free_at_, Clock::now()) +
            std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
        std::this_thread::sleep_until(bus_free_at_);
      }
      size_t done = 0;
      while (done < out.size()) {
        const ssize_t w = ::write(master_, out.data() + done, out.size() - done);
        if (w <= 0) break;
        done += static_cast<size_t>(w);
      }
    }
  }
}

}  // namespace mimic::servo
