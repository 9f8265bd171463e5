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
  const Entry* e = EntryOf(name);
  if (e == nullptr) return;
  for (const std::string& r : e->refers_to) {
    const Entry* target = EntryOf(r);
    if (auto* robot = target ? dynamic_cast<Robot*>(target->component.get()) : nullptr) robot->Reset(target->seed);
  }
}

const ComponentSet::Entry* ComponentSet::EntryOf(const std::string& name) const {
  for (const Entry& e : entries_) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

const ComponentInfo* ComponentSet::InfoOf(const std::string& name) const {
  const Entry* e = EntryOf(name);
  return e ? e->info : nullptr;
}

Component* ComponentSet::Find(const std::string& name) const {
  const Entry* e = EntryOf(name);
  return e ? e->component.get() : nullptr;
}

std::string ComponentSet::PluginOf(const std::string& name) const {
  const Entry* e = EntryOf(name);
  return e ? e->plugin : std::string();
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
