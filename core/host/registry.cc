#include "registry.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <system_error>

#include <mimic/files.h>
#include <nlohmann/json.hpp>

#ifndef MIMIC_PLUGIN_DIR_FROM_BIN
#define MIMIC_PLUGIN_DIR_FROM_BIN "../lib/mimic/plugins"
#endif

namespace mimic {

namespace fs = std::filesystem;

fs::path BuiltInPluginDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  return (exe.parent_path() / MIMIC_PLUGIN_DIR_FROM_BIN).lexically_normal();
}

std::vector<SearchDir> PluginSearchPath(const std::vector<fs::path>& cli_dirs,
                                        const std::vector<fs::path>& pipeline_dirs) {
  std::vector<SearchDir> path;
  for (const fs::path& d : cli_dirs) path.push_back({d, "--plugin-path"});
  for (const fs::path& d : pipeline_dirs) path.push_back({d, "pipeline plugin_path"});
  if (const char* env = std::getenv("MIMIC_PLUGIN_PATH")) {
    std::string value = env;
    size_t start = 0;
    while (start <= value.size()) {
      const size_t end = std::min(value.find(':', start), value.size());
      if (end > start) path.push_back({value.substr(start, end - start), "MIMIC_PLUGIN_PATH"});
      start = end + 1;
    }
  }
  const fs::path built_in = BuiltInPluginDir();
  if (!built_in.empty()) path.push_back({built_in, "built-in"});
  return path;
}

fs::path DefaultRegistryCache() {
  if (const char* env = std::getenv("MIMIC_REGISTRY_CACHE")) {
    return std::string(env) == "off" ? fs::path() : fs::path(env);
  }
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) return fs::path(xdg) / "mimic/registry.json";
  if (const char* home = std::getenv("HOME"); home && *home) return fs::path(home) / ".cache/mimic/registry.json";
  return {};
}

namespace {

// What tells a library file apart from the one cached: its size and mtime, and its inode and
// ctime, which a copy or `touch -r` cannot preserve.
struct FileStamp {
  int64_t mtime_ns = 0, size = 0, ctime_ns = 0, inode = 0;
};

FileStamp Stamp(const fs::path& file) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) return {};
  return {int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec, int64_t(st.st_size),
          int64_t(st.st_ctim.tv_sec) * 1000000000 + st.st_ctim.tv_nsec, int64_t(st.st_ino)};
}

}  // namespace

void Registry::Scan(const std::vector<SearchDir>& path, const fs::path& cache_file) {
  nlohmann::json cache = nlohmann::json::object(), updated = nlohmann::json::object();
  // The cache is rewritten only where it is mimic's own: a regular file (or a symlink to one)
  // that holds a registry cache of any ABI, or is empty, or nothing yet. A device, a FIFO, a
  // folder or a user's other file named by MIMIC_REGISTRY_CACHE is read past and left alone.
  bool may_write = !cache_file.empty();
  if (!cache_file.empty()) {
    const std::string why_not = WhyNotAFile(cache_file);
    std::error_code ec;
    const bool exists = fs::exists(fs::status(cache_file, ec));
    if (exists && !why_not.empty()) {
      may_write = false;
      cache_problem_ = "registry cache " + cache_file.string() + " " + why_not +
                       ": not used (MIMIC_REGISTRY_CACHE names a file mimic may write, or off)";
    } else if (exists) {
      std::string text;
      try {
        text = ReadFile(cache_file);
        const nlohmann::json parsed = nlohmann::json::parse(text);
        if (parsed.is_object() && parsed.contains("abi") && parsed.contains("libraries")) {
          if (parsed.value("abi", 0u) == kAbiVersion && parsed["libraries"].is_object()) cache = parsed;
        } else {
          throw std::runtime_error("not a registry cache");
        }
      } catch (const std::exception&) {
        if (text.find_first_not_of(" \t\r\n") != std::string::npos) {
          may_write = false;
          cache_problem_ = "registry cache " + cache_file.string() +
                           ": holds something else than mimic's registry cache: left alone and not used "
                           "(delete it, or point MIMIC_REGISTRY_CACHE elsewhere)";
        }
      }
    }
  }
  bool changed = false;
  for (const SearchDir& d : path) {
    search_path_.push_back(d);
    std::error_code ec;
    if (!fs::is_directory(d.dir, ec)) continue;
    std::vector<fs::path> files;
    for (const fs::directory_entry& e : fs::directory_iterator(d.dir, ec)) {
      if (e.path().extension() == ".so") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      if (cache_file.empty()) {
        AddFile(f);
        continue;
      }
      const std::string key = fs::weakly_canonical(f, ec).string();
      const FileStamp stamp = Stamp(f);
      const nlohmann::json* hit = nullptr;
      if (cache.contains("libraries") && cache["libraries"].contains(key)) {
        const nlohmann::json& c = cache["libraries"][key];
        try {
          if (c.is_object() && c.value("mtime_ns", int64_t(-1)) == stamp.mtime_ns &&
              c.value("size", int64_t(-1)) == stamp.size && c.value("ctime_ns", int64_t(-1)) == stamp.ctime_ns &&
              c.value("inode", int64_t(-1)) == stamp.inode && c.value("components", nlohmann::json()).is_array()) {
            hit = &c;
          }
        } catch (const nlohmann::json::exception&) {
          hit = nullptr;  // a damaged entry: the library is loaded again
        }
      }
      if (hit != nullptr) {
        Library lib;
        lib.from_cache = true;
        lib.path = f;
        lib.mtime_ns = stamp.mtime_ns;
        lib.size = stamp.size;
        if (hit->contains("error") && (*hit)["error"].is_string()) lib.error = (*hit)["error"].get<std::string>();
        for (const auto& c : (*hit)["components"]) {
          if (!c.is_object() || !c.contains("name") || !c["name"].is_string() || !c.contains("interface") ||
              !c["interface"].is_string()) {
            continue;
          }
          if (auto i = ParseInterface(c["interface"].get<std::string>())) lib.components.emplace_back(c["name"].get<std::string>(), *i);
        }
        updated["libraries"][key] = *hit;
        Index(std::move(lib));
      } else {
        AddFile(f);
        changed = true;
        if (!libraries_.empty() && libraries_.back().path == f) {
          const Library& lib = libraries_.back();
          nlohmann::json c = {{"mtime_ns", stamp.mtime_ns}, {"size", stamp.size}, {"ctime_ns", stamp.ctime_ns},
                              {"inode", stamp.inode}, {"components", nlohmann::json::array()}};
          if (!lib.error.empty()) c["error"] = lib.error;
          for (const auto& [name, i] : lib.components) c["components"].push_back({{"name", name}, {"interface", ToString(i)}});
          updated["libraries"][key] = c;
        }
      }
    }
  }
  if (may_write && (changed || !cache.contains("libraries") ||
                              cache["libraries"].size() != updated.value("libraries", nlohmann::json::object()).size())) {
    updated["abi"] = kAbiVersion;
    std::error_code ec;
    fs::create_directories(cache_file.parent_path(), ec);
    try {
      WriteFileAtomic(cache_file, updated.dump(1) + "\n");
    } catch (const std::exception& e) {
      // A read-only cache folder only costs speed; it is said once, at debug level.
      cache_problem_ = std::string("registry cache not written: ") + e.what();
      cache_problem_is_warning_ = false;
    }
  }
}

void Registry::Index(Library library) {
  for (const Library& l : libraries_) {
    if (l.path == library.path) return;
  }
  const size_t index = libraries_.size();
  if (!library.error.empty()) broken_.push_back({library.path, library.error});
  for (const auto& [name, interface] : library.components) {
    bool taken = false;
    for (const Entry& e : components_) {
      if (e.name == name) {
        shadowed_.push_back({name, libraries_[e.library].path, library.path});
        taken = true;
        break;
      }
    }
    if (!taken) components_.push_back({name, index, {}});
  }
  libraries_.push_back(std::move(library));
}

void Registry::AddFile(const fs::path& file) {
  std::error_code ec;
  fs::path canonical = fs::weakly_canonical(file, ec);
  if (ec) canonical = file;
  for (const Library& l : libraries_) {
    if (fs::weakly_canonical(l.path, ec) == canonical) return;
  }
  Library lib;
  lib.path = file;
  try {
    lib.plugin = LoadPlugin(file);
  } catch (const std::exception& e) {
    std::string reason = e.what();
    const std::string prefix = file.string() + ": ";
    if (reason.rfind(prefix, 0) == 0) reason = reason.substr(prefix.size());
    lib.error = reason;
  }
  if (lib.plugin) {
    for (const ComponentInfo& info : lib.plugin->components) lib.components.emplace_back(info.name, info.interface);
    plugins_.push_back(lib.plugin);
  }
  const size_t index = libraries_.size();
  Index(std::move(lib));
  for (Entry& e : components_) {
    if (e.library != index || !libraries_[index].plugin) continue;
    for (const ComponentInfo& info : libraries_[index].plugin->components) {
      if (info.name == e.name) e.component = RegisteredComponent{libraries_[index].plugin, &info};
    }
  }
}

bool Registry::Load(size_t index) const {
  Library& lib = libraries_[index];
  if (lib.plugin) return true;
  if (!lib.error.empty()) return false;
  try {
    lib.plugin = LoadPlugin(lib.path);
  } catch (const std::exception& e) {
    lib.error = e.what();
    broken_.push_back({lib.path, lib.error});
    return false;
  }
  plugins_.push_back(lib.plugin);
  for (Entry& e : components_) {
    if (e.library != index) continue;
    for (const ComponentInfo& info : lib.plugin->components) {
      if (info.name == e.name) e.component = RegisteredComponent{lib.plugin, &info};
    }
  }
  return true;
}

void Registry::LoadAll() {
  for (size_t i = 0; i < libraries_.size(); ++i) Load(i);
}

const RegisteredComponent* Registry::Find(const std::string& name) const {
  for (int attempt = 0; attempt < 2; ++attempt) {
    for (Entry& e : components_) {
      if (e.name != name) continue;
      if (Load(e.library) && e.component.info) return &e.component;
      break;  // the cache said it is here; the library does not have it (any more)
    }
    // A miss may be a cache entry that lies (same size and times, other contents): every library
    // indexed from the cache is loaded and what it really offers indexed, once.
    if (attempt == 0 && !VerifyCached()) break;
  }
  return nullptr;
}

bool Registry::VerifyCached() const {
  if (verified_) return false;
  verified_ = true;
  bool any = false;
  for (size_t i = 0; i < libraries_.size(); ++i) {
    if (!libraries_[i].from_cache || !Load(i)) continue;
    any = true;
    for (const ComponentInfo& info : libraries_[i].plugin->components) {
      bool known = false;
      for (Entry& e : components_) {
        if (e.name != info.name) continue;
        known = true;
        // An entry the cache put in a later library, or in none that has it: this one, earlier.
        if (!e.component.info || e.library > i) {
          e.library = i;
          e.component = RegisteredComponent{libraries_[i].plugin, &info};
        }
      }
      if (!known) components_.push_back({info.name, i, RegisteredComponent{libraries_[i].plugin, &info}});
    }
  }
  return any;
}

std::vector<std::string> Registry::ComponentNames() const {
  std::vector<std::string> names;
  for (const Entry& e : components_) names.push_back(e.name);
  return names;
}

}  // namespace mimic
