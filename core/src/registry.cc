#include "registry.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <system_error>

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

void Registry::Scan(const std::vector<SearchDir>& path) {
  for (const SearchDir& d : path) {
    search_path_.push_back(d);
    std::error_code ec;
    if (!fs::is_directory(d.dir, ec)) continue;
    std::vector<fs::path> files;
    for (const fs::directory_entry& e : fs::directory_iterator(d.dir, ec)) {
      if (e.path().extension() == ".so") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) AddFile(f);
  }
}

void Registry::AddFile(const fs::path& file) {
  std::error_code ec;
  fs::path canonical = fs::weakly_canonical(file, ec);
  if (ec) canonical = file;
  if (std::find(seen_.begin(), seen_.end(), canonical) != seen_.end()) return;
  seen_.push_back(canonical);
  std::shared_ptr<const LoadedPlugin> plugin;
  try {
    plugin = LoadPlugin(file);
  } catch (const std::exception& e) {
    std::string reason = e.what();
    const std::string prefix = file.string() + ": ";
    if (reason.rfind(prefix, 0) == 0) reason = reason.substr(prefix.size());
    broken_.push_back({file, reason});
    return;
  }
  plugins_.push_back(plugin);
  for (const ComponentInfo& info : plugin->components) {
    if (const RegisteredComponent* first = Find(info.name)) {
      shadowed_.push_back({info.name, first->plugin->path, file});
      continue;
    }
    components_.push_back({info.name, RegisteredComponent{plugin, &info}});
  }
}

const RegisteredComponent* Registry::Find(const std::string& name) const {
  for (const auto& [n, c] : components_) {
    if (n == name) return &c;
  }
  return nullptr;
}

std::vector<std::string> Registry::ComponentNames() const {
  std::vector<std::string> names;
  for (const auto& entry : components_) names.push_back(entry.first);
  return names;
}

}  // namespace mimic
