// LineLink: a line-based byte stream to a device, over a serial port (termios) or TCP. The
// transport half of the serial_arm example: nothing here knows the arm's protocol.
#pragma once

#include <chrono>
#include <string>

namespace serial_arm {

class LineLink {
 public:
  enum class Result { kOk, kTimeout, kClosed };

  // `address`: a device file ("/dev/ttyUSB0", a pseudo-terminal) opened raw at `baud`, or
  // "tcp://HOST:PORT". Throws std::runtime_error naming the address on failure.
  LineLink(std::string address, int baud);
  ~LineLink();
  LineLink(const LineLink&) = delete;
  LineLink& operator=(const LineLink&) = delete;

  void Open();   // (re)connects; throws std::runtime_error
  void Close();
  bool is_open() const { return fd_ >= 0; }
  const std::string& address() const { return address_; }

  // Writes `line` and a '\n'; kClosed if the peer is gone.
  Result WriteLine(const std::string& line);
  // Reads one line (without its '\n' or '\r') within `timeout`; kClosed on end of stream.
  Result ReadLine(std::string& line, std::chrono::milliseconds timeout);
  void DiscardInput();  // drops whatever the device sent that nobody read (late replies)

 private:
  std::string address_;
  int baud_;
  int fd_ = -1;
  std::string buffer_;
};

}  // namespace serial_arm
