// A plugin whose registration throws.
#include <mimic/plugin.h>

MIMIC_PLUGIN("registration_throws", "0.0.1") {
  throw mimic::Error("the licence file is missing");
}
