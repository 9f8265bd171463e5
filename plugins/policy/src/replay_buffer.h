// ReplayBuffer: a fixed-capacity ring of transitions with uniform, seeded sampling.
#pragma once

#include <cstdint>
#include <filesystem>
#include <random>
#include <vector>

#include <mimic/nn/tensor.h>
#include <mimic/types.h>

namespace mimic::policy {

class ReplayBuffer {
 public:
  ReplayBuffer(size_t capacity, int observation_size, int action_size);

  void Add(const Transition& t);  // overwrites the oldest when full
  size_t size() const { return size_; }
  size_t capacity() const { return capacity_; }

  // Fills n rows of each matrix with uniformly drawn transitions (with replacement).
  void Sample(size_t n, std::mt19937_64& rng, nn::Matrix& obs, nn::Matrix& action, nn::Matrix& reward,
              nn::Matrix& next_obs, nn::Matrix& not_terminal) const;

  // Saved with the policy's checkpoint when asked (it can be large).
  void Save(const std::filesystem::path& path) const;
  void Load(const std::filesystem::path& path);

 private:
  size_t capacity_, size_ = 0, next_ = 0;
  int obs_size_, action_size_;
  nn::Matrix obs_, action_, reward_, next_obs_, not_terminal_;  // rows = slots
};

}  // namespace mimic::policy
