// Plugin registration: what a plugin library exports, and the MIMIC_PLUGIN macro that writes it.
//
//   #include <mimic/plugin.h>
//   MIMIC_PLUGIN("my_plugin", "1.0.0") {
//     registrar.Add<MyCamera>("my_camera", "frames from my device", MyCamera::Schema());
//   }
//
// where MyCamera derives from mimic::Camera and has a constructor MyCamera(const ComponentContext&).
//
// The library exports one symbol, `mimic_plugin_descriptor` (a Boost.DLL alias), a function
// returning a PluginDescriptor. The host reads abi_version, descriptor_size and descriptor_align
// first and refuses the library, naming the file and both values, before it calls anything else
// if they differ from its own.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <boost/dll/alias.hpp>

#include "mimic/camera.h"
#include "mimic/component.h"
#include "mimic/explorer.h"
#include "mimic/params.h"
#include "mimic/policy.h"
#include "mimic/position_estimator.h"
#include "mimic/robot.h"
#include "mimic/task.h"
#include "mimic/version.h"

namespace mimic {

// Bumped whenever an interface, a shared type or the descriptor changes layout or meaning.
inline constexpr uint32_t kAbiVersion = 4;  // 3: ComponentContext::collective(), map and path-list parameters, JointInfo::note; 4: nn::Parameter::grad_is_zero, fused layers, Collective::ReduceScatterSum/AllGather, TrainableEstimator::PrepareCheckpoint

using Factory = std::function<std::unique_ptr<Component>(const ComponentContext&)>;
// Checks of a component's validated parameters that need nothing built (the files they name
// exist and are readable): one ParamProblem per problem; `mimic check` reports them all.
using Preflight = std::function<std::vector<ParamProblem>(const Params&)>;

namespace detail {
template <class T, class = void>
struct HasPreflight : std::false_type {};
template <class T>
struct HasPreflight<T, std::void_t<decltype(T::Preflight(std::declval<const Params&>()))>>
    : std::true_type {};
template <class T, class = void>
struct HasDescribe : std::false_type {};
template <class T>
struct HasDescribe<T, std::void_t<decltype(std::string(T::Describe()))>> : std::true_type {};
}  // namespace detail

// One kind of component a plugin offers.
struct ComponentInfo {
  Interface interface = Interface::kCamera;
  std::string name;     // unique across plugins, e.g. "bullet_arm"; used as `plugin:` in YAML
  std::string summary;  // one line for `mimic plugins`
  ParamSchema schema;
  Factory factory;
  Preflight preflight;   // optional
  std::string details;   // optional, for `mimic inspect`: e.g. a task's observation parts,
                         // reward terms and metrics (T::Describe())
  TaskNeeds task_needs;  // for a task: what it needs from the stage that runs it
};

// Collects a plugin's components when the host loads it.
class PluginRegistrar {
 public:
  virtual ~PluginRegistrar();
  virtual void Add(ComponentInfo info) = 0;

  // Registers T (derived from one of the six interfaces, constructible from a
  // const ComponentContext&) under `name`. A task (derived from mimic::Task) must declare
  // `static TaskNeeds Needs();`. Any T may declare
  // `static std::vector<ParamProblem> Preflight(const Params&);` (see Preflight) and
  // `static std::string Describe();` (ComponentInfo::details).
  template <class T>
  void Add(std::string name, std::string summary, ParamSchema schema) {
    static_assert(std::is_base_of_v<Component, T>, "T must derive from a mimic interface");
    static_assert(std::is_constructible_v<T, const ComponentContext&>,
                  "T needs a constructor T(const mimic::ComponentContext&)");
    ComponentInfo info;
    info.interface = T::kInterface;
    info.name = std::move(name);
    info.summary = std::move(summary);
    info.schema = std::move(schema);
    info.factory = [](const ComponentContext& ctx) -> std::unique_ptr<Component> {
      return std::make_unique<T>(ctx);
    };
    if constexpr (detail::HasPreflight<T>::value) info.preflight = &T::Preflight;
    if constexpr (detail::HasDescribe<T>::value) info.details = T::Describe();
    if constexpr (std::is_base_of_v<Task, T>) info.task_needs = T::Needs();
    Add(std::move(info));
  }
};

// The layout of the first three fields never changes, whatever the ABI version.
struct PluginDescriptor {
  uint32_t abi_version;
  uint32_t descriptor_size;
  uint32_t descriptor_align;
  uint32_t reserved;
  const char* name;         // the plugin's name, e.g. "mimic_sim"
  const char* version;      // the plugin's own version
  const char* sdk_version;  // MIMIC_VERSION_STRING of the SDK it was built against
  const char* compiler;     // __VERSION__ of the compiler that built it
  void (*register_components)(PluginRegistrar& registrar);
};

using DescriptorFunction = const PluginDescriptor*();
inline constexpr const char* kDescriptorSymbol = "mimic_plugin_descriptor";

}  // namespace mimic

// Defines the plugin's descriptor and opens the body of its registration function, in which
// `registrar` is a mimic::PluginRegistrar&. Use once per library, at namespace scope.
#define MIMIC_PLUGIN(NAME, VERSION)                                                    \
  static void MimicRegisterComponents(::mimic::PluginRegistrar& registrar);            \
  namespace {                                                                          \
  const ::mimic::PluginDescriptor* MimicPluginDescriptor() {                           \
    static const ::mimic::PluginDescriptor descriptor = {                              \
        ::mimic::kAbiVersion,                                                          \
        static_cast<uint32_t>(sizeof(::mimic::PluginDescriptor)),                      \
        static_cast<uint32_t>(alignof(::mimic::PluginDescriptor)),                     \
        0u,                                                                            \
        NAME,                                                                          \
        VERSION,                                                                       \
        MIMIC_VERSION_STRING,                                                          \
        __VERSION__,                                                                   \
        &MimicRegisterComponents};                                                     \
    return &descriptor;                                                                \
  }                                                                                    \
  }                                                                                    \
  BOOST_DLL_ALIAS(MimicPluginDescriptor, mimic_plugin_descriptor)                      \
  static void MimicRegisterComponents(::mimic::PluginRegistrar& registrar)
