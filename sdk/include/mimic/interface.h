// The five component interfaces a plugin can implement, and their names in pipeline YAML.
#pragma once

#include <optional>
#include <string>

namespace mimic {

enum class Interface {
  kCamera,     // "camera": produces frames
  kEstimator,  // "estimator": locates the hand or gripper in a frame (PositionEstimator)
  kPolicy,     // "policy": maps an observation to an action and learns from transitions
  kExplorer,   // "explorer": perturbs the policy's action while training (noise or heuristic)
  kRobot,      // "robot": a simulated or real arm that executes actions
};

// The YAML spelling: "camera", "estimator", "policy", "explorer", "robot".
const char* ToString(Interface interface);
// Inverse of ToString; nullopt for an unknown word.
std::optional<Interface> ParseInterface(const std::string& word);

}  // namespace mimic
