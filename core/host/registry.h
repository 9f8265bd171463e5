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

// The plugin registry. With a cache file (what `mimic` uses: ~/.cache/mimic/registry.json), a
// library whose size, modification time, change time and inode match its cached entry is
// indexed from the cache and loaded only when one of its components is asked for, as
// GStreamer's registry does: a pipeline pays for the libraries it uses, not for every library on
// the path. A cache entry can still lie (edited, or a file rewritten with its times put back):
// a component the index does not know makes every cached library load once and be indexed from
// what it really offers, so a lying cache costs time but never hides a plugin. Without a cache,
// every library is loaded at Scan.
class Registry {
 public:
  // Indexes every *.so in each folder of `path`, folders in order, files in name order. A file
  // that fails to load is kept as a BrokenPlugin with its reason; nothing here throws for a bad
  // file. A path reached twice (same file through two folders) is indexed once.
  void Scan(const std::vector<SearchDir>& path, const std::filesystem::path& cache_file = {});
  // Loads one library file now (used by Scan and by tests).
  void AddFile(const std::filesystem::path& file);
  // Loads every indexed library (for `mimic plugins`).
  void LoadAll();

  const std::vector<SearchDir>& search_path() const { return search_path_; }
  // The libraries loaded so far (all of them after LoadAll or a Scan without cache).
  const std::vector<std::shared_ptr<const LoadedPlugin>>& plugins() const { return plugins_; }
  const std::vector<BrokenPlugin>& broken() const { return broken_; }
  const std::vector<ShadowedComponent>& shadowed() const { return shadowed_; }
  // Why the cache file was not used or not written ("" when it was); a warning unless it is only
  // a folder the cache cannot be written into.
  const std::string& cache_problem() const { return cache_problem_; }
  bool cache_problem_is_warning() const { return cache_problem_is_warning_; }
  size_t library_count() const { return libraries_.size(); }

  // The component kind `name` (its library loaded on first use), or nullptr.
  const RegisteredComponent* Find(const std::string& name) const;
  // Every component name, in search order.
  std::vector<std::string> ComponentNames() const;

 private:
  struct Library {
    std::filesystem::path path;
    int64_t mtime_ns = 0, size = 0;
    std::string error;  // non-empty: broken
    std::vector<std::pair<std::string, Interface>> components;  // from the cache or the descriptor
    std::shared_ptr<const LoadedPlugin> plugin;                 // null until loaded
    bool from_cache = false;  // indexed from the cache file, not (yet) from the library itself
  };
  struct Entry {
    std::string name;
    size_t library;
    RegisteredComponent component;  // filled when the library is loaded
  };
  void Index(Library library);
  bool Load(size_t library) const;
  // Loads every library indexed from the cache and indexes what it really offers (once); true if
  // it loaded any.
  bool VerifyCached() const;

  std::vector<SearchDir> search_path_;
  mutable std::vector<std::shared_ptr<const LoadedPlugin>> plugins_;
  mutable std::vector<BrokenPlugin> broken_;
  std::vector<ShadowedComponent> shadowed_;
  std::string cache_problem_;
  bool cache_problem_is_warning_ = true;
  mutable std::vector<Library> libraries_;
  mutable std::vector<Entry> components_;
  mutable bool verified_ = false;
};

// ~/.cache/mimic/registry.json ($XDG_CACHE_HOME if set; MIMIC_REGISTRY_CACHE overrides it, and
// "off" turns the cache off: empty result).
std::filesystem::path DefaultRegistryCache();

}  // namespace mimic
