#include "component_set.h"

#include <mimic/robot.h>
#include <spdlog/spdlog.h>

namespace mimic {

ComponentSet::~ComponentSet() {
  StopRobots();
  while (!entries_.empty()) entries_.pop_back();
}

void ComponentSet::Add(std::string name, std::string plugin, std::shared_ptr<Component> c,
                       const ComponentInfo* info, uint64_t seed, std::vector<std::string> refers_to) {
  entries_.push_back({std::move(name), std::move(plugin), std::move(c), info, seed, std::move(refers_to)});
}

void ComponentSet::ResetRobotsNamedBy(const std::string& name) {
  for (const Entry& e : entries_) {
    if (e.name != name) continue;
    for (const std::string& r : e.refers_to) {
      for (const Entry& target : entries_) {
        if (target.name != r) continue;
        if (auto* robot = dynamic_cast<Robot*>(target.component.get())) robot->Reset(target.seed);
      }
    }
  }
}

const ComponentInfo* ComponentSet::InfoOf(const std::string& name) const {
  for (const Entry& e : entries_) {
    if (e.name == name) return e.info;
  }
  return nullptr;
}

Component* ComponentSet::Find(const std::string& name) const {
  for (const Entry& e : entries_) {
    if (e.name == name) return e.component.get();
  }
  return nullptr;
}

std::string ComponentSet::PluginOf(const std::string& name) const {
  for (const Entry& e : entries_) {
    if (e.name == name) return e.plugin;
  }
  return {};
}

void ComponentSet::Check(const std::string& name, const Status& status) const {
  if (status.ok()) return;
  throw Error("component '" + name + "' (" + PluginOf(name) + "): " + ToString(status.code()) + ": " +
              status.message());
}

void ComponentSet::StopRobots() noexcept {
  for (const Entry& e : entries_) {
    auto* robot = dynamic_cast<Robot*>(e.component.get());
    if (robot == nullptr) continue;
    try {
      robot->Stop();
    } catch (const std::exception& ex) {
      spdlog::error("robot '{}' ({}): Stop() threw: {}", e.name, e.plugin, ex.what());
    } catch (...) {
      spdlog::error("robot '{}' ({}): Stop() threw a non-standard exception", e.name, e.plugin);
    }
  }
}

}  // namespace mimic
