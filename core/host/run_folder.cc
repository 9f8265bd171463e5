#include "run_folder.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <system_error>

#include <mimic/error.h>

#include <mimic/files.h>

namespace mimic {

namespace fs = std::filesystem;

namespace {
std::string TimeString(const char* format) {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char buf[64];
  std::strftime(buf, sizeof buf, format, &local);
  return buf;
}
}  // namespace

// The first entry of `dir` that a mimic run does not write at its top ("" if none): its own
// files (and their atomic-write temporaries), the ranks' logs, the streams' recordings and the
// NN_<stage> folders.
std::string ForeignEntry(const fs::path& dir) {
  static const char* const kOwn[] = {"summary.json", "pipeline.yaml", "resolved.yaml", "log.txt"};
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    bool own = false;
    for (const char* f : kOwn) own = own || name == f || name.rfind(std::string(f) + ".tmp", 0) == 0;
    own = own || (name.rfind("log.rank", 0) == 0 && name.size() > 12 && name.substr(name.size() - 4) == ".txt");
    own = own || (name.rfind("streams", 0) == 0 && name.size() > 5 && name.substr(name.size() - 5) == ".mcap");
    own = own || (name.size() > 3 && std::isdigit(static_cast<unsigned char>(name[0])) &&
                  std::isdigit(static_cast<unsigned char>(name[1])) && name[2] == '_' && it->is_directory(ec));
    if (!own) return name;
  }
  return "";
}

std::string LocalTimestamp() { return TimeString("%Y-%m-%dT%H:%M:%S"); }

RunFolder::RunFolder(const fs::path& root, const std::string& pipeline_name, const fs::path& exact, bool resume) {
  std::error_code ec;
  if (!exact.empty()) {
    dir_ = exact;
    if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec)) {
      throw RunFolderRefused(dir_.string() + ": is not a folder; --run-dir names the folder the run writes into");
    }
    fs::create_directories(dir_, ec);
    if (ec) throw RunFolderRefused(dir_.string() + ": cannot create the run folder: " + ec.message());
    Lock();
    const bool holds_run = fs::exists(dir_ / "summary.json", ec) || fs::exists(dir_ / "pipeline.yaml", ec);
    // A folder of the user's own files (or `/`) is never written into: a new run needs a new or
    // empty folder, and --resume one that holds a run (files the user added to a run are theirs).
    if (!holds_run) {
      const std::string foreign = ForeignEntry(dir_);
      if (!foreign.empty()) {
        throw RunFolderRefused(dir_.string() + ": holds '" + foreign + "', which no mimic run wrote; " +
                               (resume ? "--resume needs the folder of a run (with its summary.json)"
                                       : "a run writes into a new or empty folder (another --run-dir, or --runs)"));
      }
    }
    if (!resume && holds_run) {
      std::string what = "a run";
      try {
        const nlohmann::json j = nlohmann::json::parse(ReadFile(dir_ / "summary.json"));
        what = "the run of pipeline '" + j.value("pipeline", std::string("?")) + "' (" +
               j.value("status", std::string("?")) + ")";
      } catch (const std::exception&) {
      }
      throw RunFolderRefused(dir_.string() + ": holds " + what +
                             " already; a new run needs a folder of its own (another --run-dir, or --runs), "
                             "or continue that one with: mimic run --resume " + dir_.string());
    }
  } else {
    // --runs names a folder: a mistake in it is the command line's (exit 2), not the run's.
    if (root.empty()) throw RunFolderRefused("--runs is empty: it names the folder new runs go into");
    if (fs::exists(root, ec) && !fs::is_directory(root, ec)) {
      throw RunFolderRefused(root.string() + ": is not a folder; --runs names the folder new runs go into");
    }
    fs::create_directories(root, ec);
    if (ec) throw RunFolderRefused(root.string() + ": cannot create the runs folder: " + ec.message());
    const std::string base = pipeline_name + "-" + TimeString("%Y%m%d-%H%M%S");
    for (int i = 0;; ++i) {
      dir_ = root / (i == 0 ? base : base + "-" + std::to_string(i + 1));
      if (fs::create_directory(dir_, ec)) break;  // atomic: two runs never share a folder
      if (ec) throw RunFolderRefused(dir_.string() + ": cannot create the run folder: " + ec.message());
    }
    Lock();
    // runs/latest is replaced only when it is the link mimic made (or absent): a user's file or
    // folder of that name stays, and the log says so.
    const fs::path latest = root / "latest";
    const fs::file_status st = fs::symlink_status(latest, ec);
    if (!fs::exists(st) || fs::is_symlink(st)) {
      const fs::path next = root / (".latest.tmp" + std::to_string(::getpid()));
      fs::remove(next, ec);
      fs::create_directory_symlink(dir_.filename(), next, ec);
      if (!ec) fs::rename(next, latest, ec);  // atomic: `latest` is never missing
      if (ec) fs::remove(next, ec);
    } else {
      latest_problem_ = (root / "latest").string() + ": not a link mimic made (" +
                        (fs::is_directory(st) ? "a folder" : "a file") + "): left alone, not pointed at this run";
    }
  }
}

RunFolder::~RunFolder() {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the flock
}

void RunFolder::Lock() {
  // An advisory lock on the folder itself, held until the process ends or this object goes: the
  // kernel drops it when the process dies, even by SIGKILL, so a crashed run never leaves a stale
  // lock behind.
  lock_fd_ = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (lock_fd_ < 0) throw Error(dir_.string() + ": cannot open the run folder: " + std::strerror(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    ::close(lock_fd_);
    lock_fd_ = -1;
    if (error == EWOULDBLOCK) {
      throw RunFolderRefused(dir_.string() + ": another mimic run is writing into this folder right now; wait for "
                             "it to end, or give this run another --run-dir");
    }
    throw Error(dir_.string() + ": cannot lock the run folder: " + std::strerror(error));
  }
}

fs::path RunFolder::StageDir(size_t index, const std::string& name) const {
  char prefix[8];
  std::snprintf(prefix, sizeof prefix, "%02zu_", index + 1);
  const fs::path d = dir_ / (prefix + name);
  std::error_code ec;
  fs::create_directories(d, ec);
  if (ec) throw Error(d.string() + ": cannot create the stage folder: " + ec.message());
  return d;
}

void RunFolder::LoadSummary() {
  const fs::path p = dir_ / "summary.json";
  try {
    summary_ = nlohmann::json::parse(ReadFile(p));
  } catch (const nlohmann::json::exception& e) {
    throw Error(p.string() + ": not valid JSON: " + e.what());
  }
  if (!summary_.is_object() || (summary_.contains("stages") && !summary_["stages"].is_array())) {
    throw Error(p.string() + ": not a run summary (a JSON object with a list of 'stages')");
  }
}

void RunFolder::WriteSummary() const {
  WriteFileAtomic(dir_ / "summary.json", summary_.dump(2) + "\n");
}

}  // namespace mimic
