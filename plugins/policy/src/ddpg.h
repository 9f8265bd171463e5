// ddpg: Deep Deterministic Policy Gradient (Lillicrap et al., arXiv:1509.02971): an actor
// mu(s) with a tanh output, a critic Q(s, a), target networks with soft updates, a replay
// buffer with uniform sampling, minibatch updates with Adam. Exploration is not here: an
// Explorer adds to mu(s) (the paper's heuristic H_t, or Gaussian / OU noise). Optionally TD3's
// three changes (Fujimoto et al., arXiv:1802.09477): twin critics whose smaller target is
// learned, target policy smoothing, delayed actor updates; all off by default.
#pragma once

#include <memory>
#include <random>

#include <mimic/nn/network.h>
#include <mimic/nn/train.h>
#include <mimic/policy.h>

#include "replay_buffer.h"

namespace mimic::policy {

class Ddpg : public Policy {
 public:
  explicit Ddpg(const ComponentContext& context);
  static ParamSchema Schema();

  void Configure(const PolicySpec& spec) override;
  void Act(const std::vector<double>& observation, std::vector<double>& action) override;
  void Observe(const Transition& transition) override;
  UpdateStats Update() override;
  void Save(const std::filesystem::path& dir) const override;
  void Load(const std::filesystem::path& dir) override;

  const ReplayBuffer* replay() const { return replay_.get(); }

 private:
  void BuildMlp(nn::Network& net, int in, int out, const std::vector<double>& hidden, bool tanh_out);
  void Scale(const std::vector<double>& observation, nn::Matrix& row) const;
  double FitCritic(nn::Network& critic, nn::Adam& adam, nn::GradientSum& sum);
  std::string Description() const;

  std::string name_;
  std::vector<double> actor_hidden_, critic_hidden_, obs_scale_, action_scale_;
  Eigen::RowVectorXf action_row_;  // action_scale as a row (1 where none)
  double actor_lr_, critic_lr_, tau_, gamma_, critic_decay_, target_noise_, target_noise_clip_, bc_weight_, average_tau_;
  int64_t batch_, warmup_, capacity_, policy_delay_;
  bool save_replay_, twin_critics_, bc_q_filter_;
  uint64_t seed_;
  PolicySpec spec_;
  std::unique_ptr<nn::Network> actor_, critic_, actor_target_, critic_target_, critic2_, critic2_target_;
  // With act_average_tau: the Polyak average of the actor's weights, the network that acts.
  std::unique_ptr<nn::Network> actor_average_;
  std::unique_ptr<nn::Adam> actor_adam_, critic_adam_, critic2_adam_;
  std::unique_ptr<ReplayBuffer> replay_;
  std::mt19937_64 rng_;
  int64_t updates_ = 0;
  double last_actor_q_ = 0.0;  // the last actor update's mean Q (TD3: not every update has one)
  // Under mpirun (collective.h): each rank its own replay, the gradients summed over the ranks
  // every update (as OpenAI Baselines' DDPG), the same step on every rank.
  const Collective* job_;
  nn::GradientSum critic_sum_, critic2_sum_, actor_sum_;
  bool warm_ = false;  // every rank's buffer holds `warmup` transitions
  // Workspace.
  nn::Tensor act_in_, obs_t_, next_t_, critic_in_, target_in_, grad_t_;
  nn::Matrix next_action_, q_next2_, q_action_, q_mu_;
  nn::Matrix obs_, action_, reward_, next_obs_, not_terminal_, y_, grad_;
};

}  // namespace mimic::policy
