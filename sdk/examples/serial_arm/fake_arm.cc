// fake_arm: an arm that is not there. Serves the MARM1 protocol (README.md) so the serial_arm
// driver, and a pipeline using it, can be tried without hardware:
//   fake_arm --tcp 5555            listen on 127.0.0.1:5555 (port: tcp://127.0.0.1:5555)
//   fake_arm --pty                 make a pseudo-terminal and print its path (port: that path)
//   fake_arm --joints 6 --delay-ms 0 --hang-up-after N
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <pty.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "fake_arm_device.h"

namespace {
std::atomic<bool> g_quit{false};
void OnSignal(int) { g_quit = true; }
}  // namespace

int main(int argc, char** argv) {
  int tcp_port = -1;
  bool pty = false;
  size_t joints = 6;
  serial_arm::FakeArmDevice::Faults faults;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "fake_arm: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--tcp") tcp_port = std::stoi(next());
    else if (a == "--pty") pty = true;
    else if (a == "--joints") joints = static_cast<size_t>(std::stoul(next()));
    else if (a == "--delay-ms") faults.reply_delay_ms = std::stoi(next());
    else if (a == "--hang-up-after") faults.hang_up_after = std::stoi(next());
    else {
      std::fprintf(stderr, "usage: fake_arm (--tcp PORT | --pty) [--joints N] [--delay-ms MS] [--hang-up-after N]\n");
      return 2;
    }
  }
  if ((tcp_port < 0) == !pty) {
    std::fprintf(stderr, "fake_arm: give one of --tcp PORT or --pty\n");
    return 2;
  }
  // Without SA_RESTART, so that a signal ends a blocking accept().
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  serial_arm::FakeArmDevice device(joints);
  device.set_faults(faults);
  if (pty) {
    int master = -1, slave = -1;
    char name[256];
    if (::openpty(&master, &slave, name, nullptr, nullptr) != 0) {
      std::perror("fake_arm: openpty");
      return 1;
    }
    termios tio{};
    ::tcgetattr(slave, &tio);
    ::cfmakeraw(&tio);
    ::tcsetattr(slave, TCSANOW, &tio);
    std::printf("%s\n", name);
    std::fflush(stdout);
    // Keep the slave open so the pty survives the driver's reconnections.
    while (!g_quit) device.Serve(master, g_quit);
    return 0;
  }
  const int server = ::socket(AF_INET, SOCK_STREAM, 0);
  const int one = 1;
  ::setsockopt(server, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(tcp_port));
  if (::bind(server, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(server, 1) != 0) {
    std::perror("fake_arm: bind/listen");
    return 1;
  }
  std::printf("tcp://127.0.0.1:%d\n", tcp_port);
  std::fflush(stdout);
  while (!g_quit) {
    const int fd = ::accept(server, nullptr, nullptr);
    if (fd < 0) continue;
    device.Serve(fd, g_quit);
    ::close(fd);
  }
  ::close(server);
  return 0;
}
