// ServoBus: the transactions of a servo bus (ping, read, write, sync read, sync write) over a
// SerialPort, for either family. Each transaction has a deadline; every answer is checked (frame,
// checksum, id, error byte) and every problem comes back as a BusResult whose message names the
// port, the servo id and the register, e.g.
//   "/dev/ttyACM0: servo 3, present_position (56): no reply within 20 ms".
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "family.h"
#include "serial_port.h"

namespace mimic::servo {

struct BusResult {
  enum class Code {
    kOk,
    kTimeout,  // no (complete) reply within the deadline
    kCorrupt,  // a reply with a bad checksum/CRC or length
    kWrongId,  // a reply from another servo than the one asked
    kAlarm,    // the servo answered with error bits set (overload, overheating, voltage, ...)
    kClosed,   // the port is gone (adapter unplugged)
  };
  Code code = Code::kOk;
  int id = -1;        // the servo concerned
  int from_id = -1;   // kWrongId: the servo that answered
  uint8_t error = 0;  // kAlarm: the status error byte (Dynamixel: plus hardware_error bits)
  std::string message;
  bool ok() const { return code == Code::kOk; }
};

class ServoBus {
 public:
  ServoBus(const Family& family, std::string port, int baud, std::chrono::microseconds timeout);

  void Open();  // throws mimic::Error (see SerialPort::Open)
  void Close() { port_.Close(); }
  bool is_open() const { return port_.is_open(); }
  bool low_latency() const { return port_.low_latency(); }
  const std::string& port() const { return path_; }
  const Family& family() const { return family_; }
  void set_timeout(std::chrono::microseconds t) { timeout_ = t; }

  // The model number (Feetech: read from its register after the ping).
  BusResult Ping(uint8_t id, uint16_t* model);
  // A servo whose status return level leaves out reads (a Dynamixel at 0: it answers pings only)
  // is found at its first read that times out (it answers a ping), set to answer everything (the
  // level is RAM: until its power goes off) and read again; TakeNotes() says so.
  BusResult Read(uint8_t id, const Register& reg, Bytes* data);
  // Waits for the status, except from a servo whose status return level leaves out writes
  // (Dynamixel 1, Feetech 0): found at its first write that times out, by reading that level.
  BusResult Write(uint8_t id, const Register& reg, const Bytes& data);
  // One packet out, one status packet back per id, in order; data[i] is ids[i]'s.
  BusResult SyncRead(const std::vector<uint8_t>& ids, const Register& reg,
                     std::vector<Bytes>* data);
  // One packet out, no reply.
  BusResult SyncWrite(const std::vector<uint8_t>& ids, const Register& reg,
                      const std::vector<Bytes>& data);

  // What the bus found and did about the servos' status return levels since the last call, one
  // line per servo, for the log.
  std::vector<std::string> TakeNotes() { return std::exchange(notes_, {}); }

  uint64_t bytes_sent() const { return bytes_sent_; }
  uint64_t bytes_received() const { return bytes_received_; }

 private:
  BusResult Send(const Bytes& packet, int id, const Register& reg);
  BusResult ReadOnce(uint8_t id, const Register& reg, Bytes* data);
  // Reads one status packet from servo `id` about register `reg` (for messages).
  BusResult Receive(int id, const Register& reg, Bytes* data,
                    SerialPort::Clock::time_point deadline);
  BusResult Fail(BusResult::Code code, int id, const Register& reg, const std::string& what) const;
  // After a failed exchange: drops what is still coming (the other servos' replies to a sync
  // read) until the line has been quiet for 2 ms, 50 ms at most.
  void Drain();

  const Family& family_;
  std::string path_;
  int baud_;
  std::chrono::microseconds timeout_;
  SerialPort port_;
  Bytes buffer_;
  // The last packets sent: an adapter that ties its transmit line to its receive line (many
  // half-duplex circuits) hands each back before the reply, byte for byte. A Dynamixel status
  // tells itself apart (instruction 0x55); a Feetech one has the request's layout.
  std::vector<Bytes> sent_;
  bool echoes_ = false;  // this adapter was seen to echo (since Open())
  std::vector<bool> write_replies_ = std::vector<bool>(256, true);
  // Since Open(), per servo: its status return level probed after a read, after a write without
  // a reply; raised (pings only, set to answer everything).
  std::vector<bool> read_checked_ = std::vector<bool>(256, false);
  std::vector<bool> write_checked_ = std::vector<bool>(256, false);
  std::vector<bool> raised_ = std::vector<bool>(256, false);
  std::vector<std::string> notes_;
  uint64_t bytes_sent_ = 0, bytes_received_ = 0;
};

}  // namespace mimic::servo
