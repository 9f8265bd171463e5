#include "line_link.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace serial_arm {

namespace {

speed_t BaudConstant(int baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    case 1000000: return B1000000;
    default: throw std::runtime_error("unsupported baud rate " + std::to_string(baud));
  }
}

}  // namespace

LineLink::LineLink(std::string address, int baud) : address_(std::move(address)), baud_(baud) {}

LineLink::~LineLink() { Close(); }

void LineLink::Open() {
  Close();
  buffer_.clear();
  if (address_.rfind("tcp://", 0) == 0) {
    const std::string hostport = address_.substr(6);
    const size_t colon = hostport.rfind(':');
    if (colon == std::string::npos) throw std::runtime_error(address_ + ": expected tcp://HOST:PORT");
    const std::string host = hostport.substr(0, colon), port = hostport.substr(colon + 1);
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* found = nullptr;
    if (const int rc = ::getaddrinfo(host.c_str(), port.c_str(), &hints, &found); rc != 0) {
      throw std::runtime_error(address_ + ": " + ::gai_strerror(rc));
    }
    std::string why = "no address";
    for (addrinfo* a = found; a != nullptr; a = a->ai_next) {
      const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
      if (fd < 0) continue;
      if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) {
        const int one = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);  // one short line per command
        fd_ = fd;
        break;
      }
      why = std::strerror(errno);
      ::close(fd);
    }
    ::freeaddrinfo(found);
    if (fd_ < 0) throw std::runtime_error(address_ + ": cannot connect: " + why);
    return;
  }
  const int fd = ::open(address_.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(address_ + ": cannot open: " + std::strerror(errno));
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error(address_ + ": not a serial port: " + why);
  }
  ::cfmakeraw(&tio);
  const speed_t speed = BaudConstant(baud_);
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error(address_ + ": cannot configure: " + why);
  }
  ::tcflush(fd, TCIOFLUSH);
  fd_ = fd;
}

void LineLink::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

LineLink::Result LineLink::WriteLine(const std::string& line) {
  if (fd_ < 0) return Result::kClosed;
  const std::string out = line + "\n";
  size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::send(fd_, out.data() + done, out.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == ENOTSOCK) {
      const ssize_t w = ::write(fd_, out.data() + done, out.size() - done);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) return Result::kClosed;
      done += static_cast<size_t>(w);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Result::kClosed;
    done += static_cast<size_t>(n);
  }
  return Result::kOk;
}

LineLink::Result LineLink::ReadLine(std::string& line, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const size_t nl = buffer_.find('\n');
    if (nl != std::string::npos) {
      line = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      return Result::kOk;
    }
    if (fd_ < 0) return Result::kClosed;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return Result::kTimeout;
    pollfd p{fd_, POLLIN, 0};
    const int rc = ::poll(&p, 1, static_cast<int>(left.count()));
    if (rc < 0 && errno == EINTR) continue;
    if (rc == 0) return Result::kTimeout;
    if (rc < 0) return Result::kClosed;
    char buf[512];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n <= 0) return Result::kClosed;  // end of stream, or EIO: a pseudo-terminal's other end closed
    buffer_.append(buf, static_cast<size_t>(n));
  }
}

void LineLink::DiscardInput() {
  buffer_.clear();
  std::string ignored;
  while (ReadLine(ignored, std::chrono::milliseconds(0)) == Result::kOk) {
  }
  buffer_.clear();
}

}  // namespace serial_arm
