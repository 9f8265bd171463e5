// Registry: every plugin library found on the search path, and the components they offer.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "loader.h"

namespace mimic {

// One folder of the plugin search path and where it came from.
struct SearchDir {
  std::filesystem::path dir;
  std::string origin;  // "--plugin-path", "pipeline plugin_path", "MIMIC_PLUGIN_PATH", "built-in"
};

// The search path in order: `cli_dirs`, then `pipeline_dirs`, then each folder of
// MIMIC_PLUGIN_PATH (colon-separated), then the plugins built or installed with this host
// (<folder of the mimic executable>/../lib/mimic/plugins).
std::vector<SearchDir> PluginSearchPath(const std::vector<std::filesystem::path>& cli_dirs,
                                        const std::vector<std::filesystem::path>& pipeline_dirs);

// The folder the host's own plugins live in, found from /proc/self/exe.
std::filesystem::path BuiltInPluginDir();

struct RegisteredComponent {
  std::shared_ptr<const LoadedPlugin> plugin;
  const ComponentInfo* info = nullptr;
};

struct BrokenPlugin {
  std::filesystem::path path;
  std::string reason;
};

// A component name offered again by a later library on the path; the first one wins.
struct ShadowedComponent {
  std::string name;
  std::filesystem::path used;
  std::filesystem::path ignored;
};

class Registry {
 public:
  // Loads every *.so in each folder of `path`, folders in order, files in name order. A file that
  // fails to load is kept as a BrokenPlugin with its reason; nothing here throws for a bad file.
  // A path reached twice (same file through two folders) is loaded once.
  void Scan(const std::vector<SearchDir>& path);
  // Loads one library file (used by Scan and by tests).
  void AddFile(const std::filesystem::path& file);

  const std::vector<SearchDir>& search_path() const { return search_path_; }
  const std::vector<std::shared_ptr<const LoadedPlugin>>& plugins() const { return plugins_; }
  const std::vector<BrokenPlugin>& broken() const { return broken_; }
  const std::vector<ShadowedComponent>& shadowed() const { return shadowed_; }

  // The component kind `name`, or nullptr.
  const RegisteredComponent* Find(const std::string& name) const;
  // Every component name, in search order.
  std::vector<std::string> ComponentNames() const;

 private:
  std::vector<SearchDir> search_path_;
  std::vector<std::shared_ptr<const LoadedPlugin>> plugins_;
  std::vector<BrokenPlugin> broken_;
  std::vector<ShadowedComponent> shadowed_;
  std::vector<std::pair<std::string, RegisteredComponent>> components_;
  std::vector<std::filesystem::path> seen_;
};

}  // namespace mimic
