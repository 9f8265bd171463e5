// The StageInfo of each built-in stage; stages.cc lists them.
#pragma once

#include "../stage.h"

namespace mimic {

StageInfo PreviewStageInfo();

}  // namespace mimic
