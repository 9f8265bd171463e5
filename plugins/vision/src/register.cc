#include <mimic/plugin.h>

#include "color_marker.h"
#include "ensemble.h"
#include "imitation_cnn.h"

MIMIC_PLUGIN("mimic_vision", "0.1.0") {
  registrar.Add<mimic::vision::ColorMarker>(
      "color_marker", "largest blob of a colour (HSV threshold); no training",
      mimic::vision::ColorMarker::Schema());
  registrar.Add<mimic::vision::ImitationCnn>(
      "imitation_cnn", "the paper's CNN: 3 conv, 2 pool, 2 FC; softmax over the grid's cells",
      mimic::vision::ImitationCnn::Schema());
  registrar.Add<mimic::vision::Ensemble>(
      "ensemble", "the mean of other estimators' cell probabilities and points (a deep ensemble)",
      mimic::vision::Ensemble::Schema());
}
