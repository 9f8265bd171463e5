#include "mimic/files.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "mimic/error.h"
#include "mimic/stop.h"

namespace mimic {

namespace fs = std::filesystem;

namespace {
std::string KindOf(mode_t mode);
}  // namespace

void WriteFileAtomic(const fs::path& target, const std::string& content) {
  // What is there already decides where the new file goes: a regular file is replaced, a
  // symlink to one keeps the link (its target is replaced), and anything else (a device, a FIFO,
  // a folder, a socket) is never renamed over: as root that would have replaced /dev/urandom.
  fs::path path = target;
  std::error_code ec;
  for (int hops = 0; hops < 40 && fs::is_symlink(fs::symlink_status(path, ec)); ++hops) {
    const fs::path next = fs::read_symlink(path, ec);  // the file it names, made or not yet
    if (ec) break;
    path = next.is_absolute() ? next : path.parent_path() / next;
  }
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    throw Error(target.string() + " " + KindOf(st.st_mode) + ": mimic does not replace it");
  }
  const fs::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(tmp.string() + ": cannot create: " + std::strerror(errno));
  size_t written = 0;
  while (written < content.size()) {
    const ssize_t n = ::write(fd, content.data() + written, content.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      throw Error(tmp.string() + ": write failed: " + why);
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw Error(tmp.string() + ": cannot flush to disk: " + why);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw Error(path.string() + ": cannot replace: " + why);
  }
}

namespace {

std::string KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "is a directory, not a file";
  if (S_ISFIFO(mode)) return "is a FIFO (named pipe), not a file";
  if (S_ISCHR(mode)) return "is a character device, not a file";
  if (S_ISBLK(mode)) return "is a block device, not a file";
  if (S_ISSOCK(mode)) return "is a socket, not a file";
  return "is not a regular file";
}

std::string OpenError(int error) {
  if (error == ENOENT) return "does not exist";
  if (error == EACCES) return "cannot be read: permission denied";
  if (error == ENOTDIR) return "does not exist (a part of the path is not a folder)";
  if (error == ELOOP) return "cannot be read: too many levels of symbolic links";
  return std::string("cannot be opened: ") + std::strerror(error);
}

std::string Bytes(uint64_t n) {
  if (n >= (1ull << 30)) return std::to_string(n >> 30) + " GiB";
  if (n >= (1ull << 20)) return std::to_string(n >> 20) + " MiB";
  return std::to_string(n) + " bytes";
}

}  // namespace

std::string WhyNotAFile(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return OpenError(errno);
  if (!S_ISREG(st.st_mode)) return KindOf(st.st_mode);
  if (::access(path.c_str(), R_OK) != 0) return OpenError(errno);
  return "";
}

std::string ReadFile(const fs::path& path, uint64_t max_bytes) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer; the type is checked on the open file
  // (no window between a stat and the open).
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) throw Error(path.string() + ": " + OpenError(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw Error(path.string() + ": cannot be read: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw Error(path.string() + ": " + KindOf(st.st_mode));
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (size > max_bytes) {
    throw Error(path.string() + ": is " + Bytes(size) + ", more than the " + Bytes(max_bytes) +
                " such a file may have; is it the right file?");
  }
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags >= 0) ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
  std::string out;
  out.reserve(size);
  char buffer[1 << 16];
  for (;;) {
    // Large reads (weights, big CSVs) end at a stop request; small ones finish, so that what a
    // stopping program still reads (its summary, a checkpoint's record) reads whole.
    if (out.size() >= (1u << 20) && StopRequested()) throw Error(path.string() + ": reading stopped on request");
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error(path.string() + ": read failed: " + std::strerror(errno));
    }
    if (n == 0) break;
    if (out.size() + static_cast<uint64_t>(n) > max_bytes) {
      throw Error(path.string() + ": grew past the " + Bytes(max_bytes) + " such a file may have while being read");
    }
    out.append(buffer, static_cast<size_t>(n));
  }
  return out;
}

namespace {

void SyncFolder(const std::filesystem::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

FolderCommit::FolderCommit(std::filesystem::path dir)
    : dir_(std::move(dir)), next_(dir_.string() + ".new"), old_(dir_.string() + ".old") {}

std::filesystem::path FolderCommit::Begin() {
  std::error_code ec;
  std::filesystem::remove_all(next_, ec);
  std::filesystem::create_directories(next_, ec);
  if (ec) throw Error(next_.string() + ": cannot create: " + ec.message());
  return next_;
}

void FolderCommit::Commit() {
  namespace fs = std::filesystem;
  std::error_code ec;
  SyncFolder(next_);
  fs::remove_all(old_, ec);
  if (fs::exists(dir_)) {
    fs::rename(dir_, old_, ec);
    if (ec) throw Error(dir_.string() + ": cannot move aside: " + ec.message());
  }
  fs::rename(next_, dir_, ec);
  if (ec) throw Error(next_.string() + ": cannot move into place: " + ec.message());
  SyncFolder(dir_.parent_path().empty() ? fs::path(".") : dir_.parent_path());
  fs::remove_all(old_, ec);
}

bool FolderCommit::Recover() {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(dir_) && fs::exists(old_)) fs::rename(old_, dir_, ec);  // stopped between the renames
  fs::remove_all(next_, ec);  // an unfinished write: never committed
  if (fs::exists(dir_)) fs::remove_all(old_, ec);
  return fs::exists(dir_);
}

void TruncateCsvRows(const std::filesystem::path& path, long long last) {
  if (!std::filesystem::exists(path)) return;
  const std::string text = ReadFile(path, kMaxCsvBytes);
  std::string out;
  size_t start = 0;
  bool header = true;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) break;  // a last line without its newline was cut off: drop it
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    if (header) {
      out += line + "\n";
      header = false;
      continue;
    }
    char* rest = nullptr;
    const long long first = std::strtoll(line.c_str(), &rest, 10);
    if (rest != line.c_str() && (*rest == ',' || *rest == '\0') && first <= last) out += line + "\n";
  }
  WriteFileAtomic(path, out);
}

FolderLock::~FolderLock() { Unlock(); }

bool FolderLock::Lock(const fs::path& dir) {
  Unlock();
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw Error(dir.string() + ": cannot open the folder to lock it: " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    ::close(fd);
    if (error == EWOULDBLOCK) return false;
    throw Error(dir.string() + ": cannot lock the folder: " + std::strerror(error));
  }
  fd_ = fd;
  return true;
}

void FolderLock::Unlock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
  fd_ = -1;
}

}  // namespace mimic
