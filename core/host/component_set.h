// ComponentSet: the components of a running pipeline, by instance name.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <typeinfo>
#include <vector>

#include <mimic/component.h>
#include <mimic/error.h>
#include <mimic/plugin.h>
#include <mimic/status.h>

namespace mimic {

class ComponentSet {
 public:
  ComponentSet() = default;
  ComponentSet(const ComponentSet&) = delete;
  ComponentSet& operator=(const ComponentSet&) = delete;
  // Stops every robot, then destroys components in reverse build order (dependents first).
  ~ComponentSet();

  // `info` (optional) is the kind's registration, which outlives the set (InfoOf). `seed` is the
  // one the component was built with, `refers_to` the components its parameters name.
  void Add(std::string name, std::string plugin, std::shared_ptr<Component> component,
           const ComponentInfo* info = nullptr, uint64_t seed = 0, std::vector<std::string> refers_to = {});

  Component* Find(const std::string& name) const;
  // The plugin kind a component was made by ("bullet_arm"), for messages.
  std::string PluginOf(const std::string& name) const;
  // The registration of the component's kind (its schema, a task's needs), or nullptr.
  const ComponentInfo* InfoOf(const std::string& name) const;

  // The component `name` as T; throws mimic::Error naming it if absent or of another interface.
  template <class T>
  T& Get(const std::string& name) const {
    Component* c = Find(name);
    if (c == nullptr) throw Error("no component named '" + name + "'");
    T* t = dynamic_cast<T*>(c);
    if (t == nullptr) throw Error("component '" + name + "' is not a " + InterfaceName<T>());
    return *t;
  }

  // Throws mimic::Error "<interface> 'name' (plugin): <code>: <message>" unless `status` is ok.
  void Check(const std::string& name, const Status& status) const;

  // Puts every robot that component `name` names (a simulated camera's scene) back as it was
  // built: Robot::Reset with the seed it was built with (a robot's Reset(seed) is its start for
  // that seed; built, it started so). A stage that only looks through such a camera (preview,
  // demonstrate) calls it first: what it sees is then the same whatever earlier stages did to
  // that robot's world, and whether a resumed run ran them again or skipped them.
  void ResetRobotsNamedBy(const std::string& name);

  // Robot::Stop() on every robot; never throws (used on Ctrl-C and on errors).
  void StopRobots() noexcept;

  size_t size() const { return entries_.size(); }

 private:
  template <class T>
  static std::string InterfaceName() {
    return ToString(T::kInterface);
  }
  struct Entry {
    std::string name;
    std::string plugin;
    std::shared_ptr<Component> component;
    const ComponentInfo* info = nullptr;
    uint64_t seed = 0;
    std::vector<std::string> refers_to;
  };
  const Entry* EntryOf(const std::string& name) const;
  std::vector<Entry> entries_;
};

}  // namespace mimic
