// Everything a plugin author needs, in one include.
#pragma once

#include "mimic/camera.h"
#include "mimic/component.h"
#include "mimic/error.h"
#include "mimic/explorer.h"
#include "mimic/interface.h"
#include "mimic/params.h"
#include "mimic/plugin.h"
#include "mimic/policy.h"
#include "mimic/progress.h"
#include "mimic/position_estimator.h"
#include "mimic/robot.h"
#include "mimic/status.h"
#include "mimic/stop.h"
#include "mimic/types.h"
