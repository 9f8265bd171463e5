#include "mimic/files.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "mimic/error.h"

namespace mimic {

namespace fs = std::filesystem;

void WriteFileAtomic(const fs::path& path, const std::string& content) {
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

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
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
  const std::string text = ReadFile(path);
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

}  // namespace mimic
