// A plugin that calls a function nobody defines: the loader must say so, not crash later.
#include <mimic/plugin.h>

int MimicTestFunctionThatDoesNotExist(int);

MIMIC_PLUGIN("undefined_symbol", "0.0.1") {
  (void)MimicTestFunctionThatDoesNotExist(1);
}
