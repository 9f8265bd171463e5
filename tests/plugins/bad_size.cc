// A plugin whose descriptor claims another size (a different SDK layout).
#include <mimic/plugin.h>

namespace {
void Register(mimic::PluginRegistrar&) { __builtin_trap(); }  // must never be called
const mimic::PluginDescriptor* Descriptor() {
  static const mimic::PluginDescriptor d = {mimic::kAbiVersion,
                                            sizeof(mimic::PluginDescriptor) + 8,
                                            alignof(mimic::PluginDescriptor), 0u, "bad_size",
                                            "0.0.1", "0.0.0", __VERSION__, &Register};
  return &d;
}
}  // namespace
BOOST_DLL_ALIAS(Descriptor, mimic_plugin_descriptor)
