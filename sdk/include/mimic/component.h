// Component: the base of the six interfaces, and ComponentContext, what a factory is given.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "mimic/collective.h"
#include "mimic/error.h"
#include "mimic/interface.h"
#include "mimic/params.h"

namespace mimic {

// Base of every object a plugin makes. Not copyable or movable: the host owns it through a
// pointer that also keeps the plugin's library loaded.
class Component {
 public:
  virtual ~Component();  // out of line, in libmimic_sdk: RTTI works across plugin libraries
  Component(const Component&) = delete;
  Component& operator=(const Component&) = delete;

 protected:
  Component() = default;
};

// Everything a component's constructor may use. Valid only during construction.
class ComponentContext {
 public:
  using Lookup = std::function<Component*(const std::string& component_name)>;

  ComponentContext(std::string name, std::string plugin, Params params, uint64_t seed,
                   std::filesystem::path base_dir, Lookup lookup,
                   std::filesystem::path run_dir = {}, const Collective* collective = nullptr)
      : name_(std::move(name)),
        plugin_(std::move(plugin)),
        params_(std::move(params)),
        seed_(seed),
        base_dir_(std::move(base_dir)),
        run_dir_(std::move(run_dir)),
        lookup_(std::move(lookup)),
        collective_(collective ? collective : &SingleProcess()) {}

  const std::string& name() const { return name_; }      // the instance name in the pipeline
  const std::string& plugin() const { return plugin_; }  // the component kind, e.g. "bullet_arm"
  const Params& params() const { return params_; }       // validated, defaults filled in
  // A seed for this component, derived from the pipeline's seed and the instance name.
  uint64_t seed() const { return seed_; }
  // The pipeline file's folder (Path parameters are already resolved against it).
  const std::filesystem::path& base_dir() const { return base_dir_; }
  // The run folder of `mimic run` (exists), where a component may write files of its own, best
  // in a folder named after itself; empty when the component is built outside a run (`mimic
  // check --build`, `mimic record`, a unit test).
  const std::filesystem::path& run_dir() const { return run_dir_; }
  // The job this process is one rank of (collective.h): SingleProcess() unless the host was
  // started by mpirun. Unlike the rest of the context it lives as long as the process: a
  // component that trains keeps the reference and calls it every step.
  const Collective& collective() const { return *collective_; }

  // The component named by kComponent parameter `param`, as T. The host builds referenced
  // components first, so it exists. Throws mimic::Error if the parameter is empty or the
  // component is not a T.
  template <class T>
  T& Resolve(const std::string& param) const {
    Component* c = ResolveRaw(param);
    T* t = dynamic_cast<T*>(c);
    if (t == nullptr) ThrowWrongType(param);
    return *t;
  }
  // The components named by kComponentList parameter `param`, in order, each as T (mimic::Error
  // names the one that is not a T).
  template <class T>
  std::vector<T*> ResolveList(const std::string& param) const {
    std::vector<T*> out;
    for (const std::string& target : params_.GetStrings(param)) {
      T* t = dynamic_cast<T*>(Named(param, target));
      if (t == nullptr) ThrowWrongType(param, target);
      out.push_back(t);
    }
    return out;
  }

  // Like Resolve, but nullptr when an Optional() parameter is empty.
  template <class T>
  T* ResolveOptional(const std::string& param) const {
    if (params_.GetString(param).empty()) return nullptr;
    return &Resolve<T>(param);
  }

 private:
  Component* ResolveRaw(const std::string& param) const;
  Component* Named(const std::string& param, const std::string& target) const;
  [[noreturn]] void ThrowWrongType(const std::string& param) const;
  [[noreturn]] void ThrowWrongType(const std::string& param, const std::string& target) const;

  std::string name_;
  std::string plugin_;
  Params params_;
  uint64_t seed_;
  std::filesystem::path base_dir_;
  std::filesystem::path run_dir_;
  Lookup lookup_;
  const Collective* collective_;
};

}  // namespace mimic
