#include "servo_bus.h"

#include <algorithm>
#include <optional>

namespace mimic::servo {

namespace {
const Register kPingRegister{0xFFFF, 0, "ping"};
}  // namespace

ServoBus::ServoBus(const Family& family, std::string port, int baud,
                   std::chrono::microseconds timeout)
    : family_(family), path_(std::move(port)), baud_(baud), timeout_(timeout) {}

void ServoBus::Open() {
  buffer_.clear();
  sent_.clear();
  echoes_ = false;
  // A servo may have been powered off and on meanwhile: its status return level is learnt again.
  write_replies_.assign(256, true);
  read_checked_.assign(256, false);
  write_checked_.assign(256, false);
  raised_.assign(256, false);
  port_.Open(path_, baud_);
}

BusResult ServoBus::Fail(BusResult::Code code, int id, const Register& reg,
                         const std::string& what) const {
  BusResult r;
  r.code = code;
  r.id = id;
  r.message =
      path_ + ": servo " + (id == kBroadcastId ? std::string("broadcast") : std::to_string(id)) +
      ", " + (reg.size == 0 ? std::string(reg.name) : family_.RegisterName(reg.address, reg.size)) +
      ": " + what;
  return r;
}

BusResult ServoBus::Send(const Bytes& packet, int id, const Register& reg) {
  // A reply that came after its deadline would be taken for the answer to this request.
  port_.Discard();
  buffer_.clear();
  const SerialPort::Result w = port_.Write(packet);
  if (w == SerialPort::Result::kClosed) {
    return Fail(BusResult::Code::kClosed, id, reg, "the port is gone (adapter unplugged?)");
  }
  if (w == SerialPort::Result::kTimeout) {
    return Fail(BusResult::Code::kTimeout, id, reg, "could not send within 100 ms");
  }
  bytes_sent_ += packet.size();
  if (sent_.size() == 2) sent_.erase(sent_.begin());
  sent_.push_back(packet);
  return {};
}

BusResult ServoBus::Receive(int id, const Register& reg, Bytes* data,
                            SerialPort::Clock::time_point deadline) {
  const PacketCodec& codec = *family_.codec;
  int wrong_id = -1;
  // A frame byte for byte one the bus just sent: the echo of an adapter that ties its transmit
  // line to its receive line, or (Feetech) a status that happens to have the request's bytes (a
  // ping answered with error bit 0 set: FF FF 01 02 01 FB both ways). Held: a reply that follows
  // makes it the echo (and the adapter known to echo); none, the reply.
  std::optional<Frame> held;
  // The status in `frame` for this request: the result, or nullopt to keep waiting.
  const auto take = [&](const Frame& frame) -> std::optional<BusResult> {
    uint8_t error = 0;
    if (!codec.SplitStatus(frame, &error, data)) return std::nullopt;  // an instruction, not a status
    if (frame.id != id) {
      // A late reply to an earlier request, or another servo: keep waiting for this one's.
      if (wrong_id < 0) wrong_id = frame.id;
      return std::nullopt;
    }
    if (error != 0) {
      BusResult r = Fail(BusResult::Code::kAlarm, id, reg, "");
      r.error = error;
      r.message += "status error 0x" + Hex({error}) + ": " + codec.DescribeError(error);
      return r;
    }
    return BusResult{};
  };
  for (;;) {
    Frame frame;
    size_t consumed = 0;
    std::string why;
    const ScanResult s = codec.Scan(buffer_.data(), buffer_.size(), &frame, &consumed, &why);
    if (s != ScanResult::kNeedMore) {
      if (s == ScanResult::kFrame) {
        const auto echo = std::find_if(sent_.begin(), sent_.end(), [&](const Bytes& p) {
          return p.size() == frame.wire_size && consumed >= p.size() &&
                 std::equal(p.begin(), p.end(), buffer_.begin() + static_cast<long>(consumed - p.size()));
        });
        if (echo != sent_.end()) {
          sent_.erase(echo);
          buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<long>(consumed));
          if (!echoes_ && !held) held = frame;  // the echo or the reply: the next frames tell
          continue;
        }
      }
      buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<long>(consumed));
      if (s == ScanResult::kCorrupt) {
        Drain();
        return Fail(BusResult::Code::kCorrupt, id, reg,
                    "corrupted reply (" + why +
                        "): noise on the bus, a loose cable, or two "
                        "servos with the same id");
      }
      if (std::optional<BusResult> r = take(frame)) {
        if (held) echoes_ = true;  // the request's bytes came first, then its reply: an echo
        return *r;
      }
      continue;
    }
    if (consumed > 0) buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<long>(consumed));
    const size_t before = buffer_.size();
    const SerialPort::Result r = port_.ReadSome(&buffer_, deadline);
    bytes_received_ += buffer_.size() - before;
    if (r == SerialPort::Result::kClosed) {
      return Fail(BusResult::Code::kClosed, id, reg, "the port is gone (adapter unplugged?)");
    }
    if (r == SerialPort::Result::kTimeout && held) {
      if (std::optional<BusResult> h = take(*held)) return *h;  // no reply after it: it was the reply
    }
    if (r == SerialPort::Result::kTimeout && wrong_id >= 0) {
      BusResult w = Fail(BusResult::Code::kWrongId, id, reg,
                         "the reply came from servo " + std::to_string(wrong_id) +
                             " (two servos with one id, or a late reply)");
      w.from_id = wrong_id;
      Drain();
      return w;
    }
    if (r == SerialPort::Result::kTimeout) {
      const auto ms = std::chrono::duration<double, std::milli>(timeout_).count();
      char text[96];
      std::snprintf(text, sizeof text, "no reply within %g ms%s", ms,
                    buffer_.empty() ? "" : " (an incomplete one)");
      return Fail(BusResult::Code::kTimeout, id, reg,
                  std::string(text) + ": is it powered, at this baud rate, with this id?");
    }
  }
}

void ServoBus::Drain() {
  buffer_.clear();
  const auto give_up = SerialPort::Clock::now() + std::chrono::milliseconds(50);
  Bytes junk;
  while (SerialPort::Clock::now() < give_up) {
    junk.clear();
    if (port_.ReadSome(&junk, SerialPort::Clock::now() + std::chrono::milliseconds(2)) !=
        SerialPort::Result::kOk) {
      return;
    }
  }
}

BusResult ServoBus::Ping(uint8_t id, uint16_t* model) {
  if (BusResult r = Send(family_.codec->Ping(id), id, kPingRegister); !r.ok()) return r;
  Bytes data;
  BusResult r = Receive(id, kPingRegister, &data, SerialPort::Clock::now() + timeout_);
  if (!r.ok() && r.code != BusResult::Code::kAlarm) return r;
  if (data.size() >= 2) {  // Dynamixel: model number (2) and firmware version (1)
    *model = static_cast<uint16_t>(data[0] | (data[1] << 8));
    return r;
  }
  Bytes m;
  if (BusResult rm = Read(id, family_.model_number, &m); !rm.ok()) return rm;
  *model = static_cast<uint16_t>(m[0] | (m[1] << 8));
  return r;
}

BusResult ServoBus::Read(uint8_t id, const Register& reg, Bytes* data) {
  BusResult r = ReadOnce(id, reg, data);
  if (r.code != BusResult::Code::kTimeout || family_.reads_reply_from == 0 || id == kBroadcastId ||
      read_checked_[id] || family_.status_return_level.size == 0) {
    return r;
  }
  read_checked_[id] = true;
  uint16_t model = 0;
  if (!Ping(id, &model).ok()) return r;  // not there at all
  if (BusResult again = ReadOnce(id, reg, data); again.code != BusResult::Code::kTimeout) return again;  // a reply lost once
  // It answers pings and not reads: a status return level of pings only. Set it to answer
  // everything (no reply to this write: at that level none comes), then read again.
  const Register& level = family_.status_return_level;
  write_replies_[id] = false;
  if (BusResult w = Write(id, level, {family_.writes_reply_from}); !w.ok()) return w;
  write_replies_[id] = true;
  Drain();  // a servo that takes the new level for this write's own reply answers it
  r = ReadOnce(id, reg, data);
  if (!r.ok()) {
    r.message += " (it answers pings only: " + family_.RegisterName(level.address) +
                 " is 0, and setting it to " + std::to_string(family_.writes_reply_from) +
                 " did not help)";
    return r;
  }
  notes_.push_back(path_ + ": servo " + std::to_string(id) + " answered pings only (" +
                   family_.RegisterName(level.address) + " 0): set to " +
                   std::to_string(family_.writes_reply_from) + " until its power goes off");
  raised_[id] = true;
  return r;
}

BusResult ServoBus::ReadOnce(uint8_t id, const Register& reg, Bytes* data) {
  if (BusResult r = Send(family_.codec->Read(id, reg.address, reg.size), id, reg); !r.ok()) {
    return r;
  }
  BusResult r = Receive(id, reg, data, SerialPort::Clock::now() + timeout_);
  if (r.ok() && data->size() != reg.size) {
    return Fail(BusResult::Code::kCorrupt, id, reg,
                "the reply holds " + std::to_string(data->size()) + " bytes, not " +
                    std::to_string(reg.size));
  }
  return r;
}

BusResult ServoBus::Write(uint8_t id, const Register& reg, const Bytes& data) {
  if (BusResult r = Send(family_.codec->Write(id, reg.address, data), id, reg); !r.ok()) {
    return r;
  }
  if (!write_replies_[id]) return {};
  Bytes ignored;
  BusResult r = Receive(id, reg, &ignored, SerialPort::Clock::now() + timeout_);
  const Register& level = family_.status_return_level;
  if (r.code != BusResult::Code::kTimeout || id == kBroadcastId || level.size == 0 || write_checked_[id]) {
    return r;
  }
  // No status: a servo whose status return level leaves out writes, or one that is not there.
  // Read (not ReadOnce): a Dynamixel that answers pings only is found and set to answer there;
  // it carried out this write all the same (a servo does what a write says whatever its level).
  write_checked_[id] = true;
  Bytes value;
  const bool was_raised = raised_[id];
  const BusResult lr = Read(id, level, &value);
  if (lr.ok() && raised_[id] && !was_raised) return {};  // this read found it answering pings only
  if (lr.ok() && value[0] < family_.writes_reply_from) {
    write_replies_[id] = false;
    notes_.push_back(path_ + ": servo " + std::to_string(id) + " does not answer writes (" +
                     family_.RegisterName(level.address) + " " + std::to_string(value[0]) +
                     "): they are not waited for");
    return {};
  }
  return r;
}

BusResult ServoBus::SyncRead(const std::vector<uint8_t>& ids, const Register& reg,
                             std::vector<Bytes>* data) {
  const int first = ids.empty() ? kBroadcastId : ids[0];
  if (BusResult r = Send(family_.codec->SyncRead(ids, reg.address, reg.size), first, reg);
      !r.ok()) {
    return r;
  }
  data->assign(ids.size(), {});
  // One deadline per reply: each servo answers after the one before it.
  for (size_t i = 0; i < ids.size(); ++i) {
    BusResult r = Receive(ids[i], reg, &(*data)[i], SerialPort::Clock::now() + timeout_);
    if (r.code == BusResult::Code::kWrongId &&
        std::find(ids.begin() + static_cast<long>(i) + 1, ids.end(), r.from_id) != ids.end()) {
      // The next servo answered in this one's turn: this one is silent.
      r = Fail(BusResult::Code::kTimeout, ids[i], reg,
               "no reply; servo " + std::to_string(r.from_id) +
                   " answered in its turn (or this one answered with that id): is it powered, "
                   "at this baud rate, with this id?");
    }
    if (r.ok() && (*data)[i].size() != reg.size) {
      r = Fail(BusResult::Code::kCorrupt, ids[i], reg,
               "the reply holds " + std::to_string((*data)[i].size()) + " bytes, not " +
                   std::to_string(reg.size));
    }
    if (!r.ok()) return r;
  }
  return {};
}

BusResult ServoBus::SyncWrite(const std::vector<uint8_t>& ids, const Register& reg,
                              const std::vector<Bytes>& data) {
  return Send(family_.codec->SyncWrite(ids, reg.address, reg.size, data), kBroadcastId, reg);
}

}  // namespace mimic::servo
