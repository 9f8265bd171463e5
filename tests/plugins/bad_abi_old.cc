// A plugin built for an older ABI (0): the host must refuse it before calling anything else.
#include <mimic/plugin.h>

namespace {
void Register(mimic::PluginRegistrar&) { __builtin_trap(); }  // must never be called
const mimic::PluginDescriptor* Descriptor() {
  static const mimic::PluginDescriptor d = {0u, sizeof(mimic::PluginDescriptor),
                                            alignof(mimic::PluginDescriptor), 0u, "old_abi",
                                            "0.0.1", "0.0.0", __VERSION__, &Register};
  return &d;
}
}  // namespace
BOOST_DLL_ALIAS(Descriptor, mimic_plugin_descriptor)
