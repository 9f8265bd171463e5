#include <mimic/plugin.h>

#include "pattern_camera.h"

MIMIC_PLUGIN("mimic_camera", "0.1.0") {
  registrar.Add<mimic::camera::PatternCamera>(
      "pattern_camera", "synthetic frames: a marker on a scripted path, with ground truth",
      mimic::camera::PatternCamera::Schema());
}
