// Policy: maps an observation to an action and learns from transitions (DDPG's actor-critic).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "mimic/component.h"
#include "mimic/types.h"

namespace mimic {

struct PolicySpec {
  int observation_size = 0;
  int action_size = 0;  // actions are in [-1, 1]^action_size
  uint64_t seed = 0;
};

// Losses and diagnostics of one Update(), e.g. {"critic_loss": 0.1, "actor_q": -3.2}.
using UpdateStats = std::map<std::string, double>;

// Lifecycle: constructed -> Configure(spec) -> [Load(dir)] -> (Act Observe Update)* ->
// [Save(dir)] -> destroyed. Configure, Save and Load are set-up calls and throw mimic::Error.
// Act, Observe and Update run in the control loop and must not throw for valid sizes.
class Policy : public Component {
 public:
  static constexpr Interface kInterface = Interface::kPolicy;
  ~Policy() override;

  virtual void Configure(const PolicySpec& spec) = 0;
  // Deterministic action mu(s) for `observation`, written into `action` (resized if needed).
  virtual void Act(const std::vector<double>& observation, std::vector<double>& action) = 0;
  // Offer one transition to the learner (e.g. into its replay buffer).
  virtual void Observe(const Transition& transition) = 0;
  // One learning step; empty stats if it had too little data to learn yet.
  virtual UpdateStats Update() = 0;
  // Write / read everything needed to resume (networks, optimiser state) under `dir`.
  virtual void Save(const std::filesystem::path& dir) const = 0;
  virtual void Load(const std::filesystem::path& dir) = 0;
};

}  // namespace mimic
