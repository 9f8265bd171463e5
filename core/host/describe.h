// What `mimic plugins` and `mimic inspect` print, as text and as JSON.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "component_set.h"
#include "registry.h"
#include "stage.h"
#include "validate.h"

namespace mimic {

std::string DescribePlugins(const Registry& registry);
nlohmann::json PluginsJson(const Registry& registry);

// The description of a component kind or a stage named `name`; false if there is none.
bool DescribeComponentOrStage(const Registry& registry, const std::string& name, bool json,
                              std::string& out);

// What the built components of a pipeline report of themselves (`mimic inspect PIPELINE`): every
// component with its plugin and interface; a robot's joints (type, limits, speed, effort and the
// robot's note on where a figure came from), command kind, control period and tool link; a
// camera's size and rate.
std::string DescribeBuilt(const ValidatedPipeline& pipeline, const ComponentSet& components);
nlohmann::json BuiltJson(const ValidatedPipeline& pipeline, const ComponentSet& components);

// Parameter schema as a table (text) or an array (JSON).
std::string DescribeSchema(const ParamSchema& schema);
nlohmann::json SchemaJson(const ParamSchema& schema);

}  // namespace mimic
