// Pendulum swing-up (the classic control task of Gym's Pendulum-v1, same dynamics, reward and
// 200-step episodes), for checking DDPG against published results without a simulator.
#pragma once

#include <cmath>
#include <random>
#include <vector>

namespace mimic::test {

class Pendulum {
 public:
  static constexpr int kSteps = 200;
  explicit Pendulum(uint64_t seed) : rng_(seed) {}

  std::vector<double> Reset() {
    std::uniform_real_distribution<double> a(-M_PI, M_PI), v(-1.0, 1.0);
    theta_ = a(rng_);
    speed_ = v(rng_);
    t_ = 0;
    return Observation();
  }
  // action in [-1, 1] is a torque in [-2, 2]; returns the reward.
  double Step(double action, bool& done) {
    const double u = 2.0 * std::clamp(action, -1.0, 1.0);
    const double angle = std::remainder(theta_, 2 * M_PI);
    const double reward = -(angle * angle + 0.1 * speed_ * speed_ + 0.001 * u * u);
    speed_ = std::clamp(speed_ + (3 * 10.0 / 2 * std::sin(theta_) + 3.0 * u) * 0.05, -8.0, 8.0);
    theta_ += speed_ * 0.05;
    done = ++t_ >= kSteps;
    return reward;
  }
  std::vector<double> Observation() const { return {std::cos(theta_), std::sin(theta_), speed_}; }

 private:
  std::mt19937_64 rng_;
  double theta_ = 0, speed_ = 0;
  int t_ = 0;
};

}  // namespace mimic::test
