#include <mimic/plugin.h>

#include "color_marker.h"

MIMIC_PLUGIN("mimic_vision", "0.1.0") {
  registrar.Add<mimic::vision::ColorMarker>(
      "color_marker", "largest blob of a colour (HSV threshold); no training",
      mimic::vision::ColorMarker::Schema());
}
