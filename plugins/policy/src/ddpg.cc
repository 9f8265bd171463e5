#include "ddpg.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <mimic/files.h>
#include <mimic/nn/blob_file.h>

namespace mimic::policy {

namespace fs = std::filesystem;

ParamSchema Ddpg::Schema() {
  ParamSchema s;
  s.DoubleList("actor_hidden", {256, 256}, "hidden layer widths of the actor mu(s)").Range(1, 4096);
  s.DoubleList("critic_hidden", {256, 256}, "hidden layer widths of the critic Q(s, a)").Range(1, 4096);
  s.Double("actor_lr", 1e-4, "actor learning rate (Adam)").Range(1e-7, 1);
  s.Double("critic_lr", 1e-3, "critic learning rate (Adam)").Range(1e-7, 1);
  s.Double("critic_weight_decay", 0.0, "L2 on the critic (Lillicrap et al. use 1e-2)").Range(0, 1);
  s.Double("tau", 0.005, "soft target update rate").Range(1e-6, 1);
  s.Double("gamma", 0.99, "discount").Range(0, 1);
  s.Int("batch", 256, "minibatch size").Range(1, 65536);
  s.Int("buffer", 1000000, "replay buffer capacity, transitions").Range(1, 100000000);
  s.Int("warmup", 1000, "transitions in the buffer before updates begin").Range(1, 100000000);
  s.DoubleList("observation_scale", {}, "per-entry factors applied to observations; empty: 1");
  s.DoubleList("action_scale", {}, "per-joint bound of the actor's action mu(s) = action_scale * tanh(.), each in (0, 1]: "
                                   "how fast the actor alone may move that joint (the explorer's correction and the "
                                   "replayed actions are not scaled); empty: 1 for every joint");
  s.Bool("twin_critics", false, "TD3's clipped double Q: two critics, the target is the smaller of their two "
                                 "targets (Fujimoto et al., arXiv:1802.09477)");
  s.Double("target_noise", 0.0, "TD3's target policy smoothing: the std of the Gaussian noise on the target "
                                "actor's action, in action units; 0: none (DDPG)").Range(0, 10);
  s.Double("target_noise_clip", 0.5, "the smoothing noise is clipped to +- this").Range(0, 10);
  s.Int("policy_delay", 1, "TD3's delayed updates: the actor and the targets are updated once every this many "
                           "critic updates; 1: every update (DDPG)").Range(1, 1000);
  s.Double("bc_weight", 0.0, "behaviour cloning in the actor's loss: -Q(s, mu(s)) / mean|Q| + bc_weight * |mu(s) - a|^2, "
                             "a the replayed action (the policy's plus the explorer's: the heuristic's correction "
                             "cloned into the actor); 0: none (DDPG's loss, unnormalised)").Range(0, 1e6);
  s.Bool("bc_q_filter", true, "clone a replayed action only where the critic rates it above the actor's own, "
                              "Q(s, a) > Q(s, mu(s)) (Nair et al.'s Q-filter, arXiv:1709.10089)");
  s.Double("act_average_tau", 0.0, "the actor that acts (in training, under the explorer, and in every evaluation) is a "
                                   "Polyak average of the learned actor's weights, theta_avg <- (1 - rate) theta_avg + "
                                   "rate theta after every actor update (as the target networks, at its own rate); "
                                   "0: the learned actor acts (DDPG)").Range(0, 1);
  s.Bool("save_replay", true, "checkpoints include the replay buffer and the minibatch sampler's state, so that a "
                              "resumed run continues exactly as one never stopped; false: smaller checkpoints, "
                              "the buffer starts empty after a resume");
  return s;
}

Ddpg::Ddpg(const ComponentContext& ctx) : name_(ctx.name()), seed_(ctx.seed()), job_(&ctx.collective()) {
  const Params& p = ctx.params();
  actor_hidden_ = p.GetDoubles("actor_hidden");
  critic_hidden_ = p.GetDoubles("critic_hidden");
  if (actor_hidden_.empty() || critic_hidden_.empty()) {
    throw Error("component '" + name_ + "' (ddpg): actor_hidden and critic_hidden need at least one layer");
  }
  actor_lr_ = p.GetDouble("actor_lr");
  critic_lr_ = p.GetDouble("critic_lr");
  critic_decay_ = p.GetDouble("critic_weight_decay");
  tau_ = p.GetDouble("tau");
  gamma_ = p.GetDouble("gamma");
  batch_ = p.GetInt("batch");
  capacity_ = p.GetInt("buffer");
  warmup_ = std::max<int64_t>(p.GetInt("warmup"), 1);
  obs_scale_ = p.GetDoubles("observation_scale");
  action_scale_ = p.GetDoubles("action_scale");
  for (double a : action_scale_) {
    if (!(a > 0 && a <= 1)) {
      throw Error("component '" + name_ + "' (ddpg): action_scale values must be in (0, 1], not " + std::to_string(a));
    }
  }
  save_replay_ = p.GetBool("save_replay");
  twin_critics_ = p.GetBool("twin_critics");
  target_noise_ = p.GetDouble("target_noise");
  target_noise_clip_ = p.GetDouble("target_noise_clip");
  policy_delay_ = p.GetInt("policy_delay");
  bc_weight_ = p.GetDouble("bc_weight");
  bc_q_filter_ = p.GetBool("bc_q_filter");
  average_tau_ = p.GetDouble("act_average_tau");
}

void Ddpg::BuildMlp(nn::Network& net, int in, int out, const std::vector<double>& hidden, bool tanh_out) {
  int width = in;
  for (double h : hidden) {
    net.Add<nn::Linear>(width, int(h));
    net.Add<nn::ReLU>();
    width = int(h);
  }
  // The last layer starts near zero (U(-3e-3, 3e-3)), as Lillicrap et al.
  net.Add<nn::Linear>(width, out, nn::Init::kXavier).ScaleInit(3e-3f);
  if (tanh_out) net.Add<nn::Tanh>();
  net.Build({in, 1, 1});
}

void Ddpg::Configure(const PolicySpec& spec) {
  if (spec.observation_size <= 0 || spec.action_size <= 0) throw Error("component '" + name_ + "' (ddpg): empty observation or action");
  if (!obs_scale_.empty() && int(obs_scale_.size()) != spec.observation_size) {
    throw Error("component '" + name_ + "' (ddpg): observation_scale has " + std::to_string(obs_scale_.size()) +
                " entries, the observation has " + std::to_string(spec.observation_size));
  }
  if (!action_scale_.empty() && int(action_scale_.size()) != spec.action_size) {
    throw Error("component '" + name_ + "' (ddpg): action_scale has " + std::to_string(action_scale_.size()) +
                " entries, the robot has " + std::to_string(spec.action_size) + " joints");
  }
  spec_ = spec;
  action_row_ = Eigen::RowVectorXf::Ones(spec.action_size);
  for (size_t i = 0; i < action_scale_.size(); ++i) action_row_(Eigen::Index(i)) = float(action_scale_[i]);
  rng_.seed(spec.seed ^ seed_);
  for (auto* n : {&actor_, &critic_, &actor_target_, &critic_target_}) *n = std::make_unique<nn::Network>();
  BuildMlp(*actor_, spec.observation_size, spec.action_size, actor_hidden_, true);
  BuildMlp(*actor_target_, spec.observation_size, spec.action_size, actor_hidden_, true);
  BuildMlp(*critic_, spec.observation_size + spec.action_size, 1, critic_hidden_, false);
  BuildMlp(*critic_target_, spec.observation_size + spec.action_size, 1, critic_hidden_, false);
  actor_->Initialize(rng_());
  critic_->Initialize(rng_());
  nn::BroadcastParameters(*job_, actor_->Parameters());  // under mpirun: rank 0's networks everywhere
  nn::BroadcastParameters(*job_, critic_->Parameters());
  actor_target_->CopyFrom(*actor_);
  critic_target_->CopyFrom(*critic_);
  actor_average_.reset();
  if (average_tau_ > 0) {
    actor_average_ = std::make_unique<nn::Network>();
    BuildMlp(*actor_average_, spec.observation_size, spec.action_size, actor_hidden_, true);
    actor_average_->CopyFrom(*actor_);
  }
  critic2_.reset();
  critic2_target_.reset();
  critic2_adam_.reset();
  if (twin_critics_) {
    critic2_ = std::make_unique<nn::Network>();
    critic2_target_ = std::make_unique<nn::Network>();
    BuildMlp(*critic2_, spec.observation_size + spec.action_size, 1, critic_hidden_, false);
    BuildMlp(*critic2_target_, spec.observation_size + spec.action_size, 1, critic_hidden_, false);
    critic2_->Initialize(rng_());
    nn::BroadcastParameters(*job_, critic2_->Parameters());
    critic2_target_->CopyFrom(*critic2_);
  }
  nn::AdamOptions a, c;
  a.learning_rate = actor_lr_;
  c.learning_rate = critic_lr_;
  c.weight_decay = critic_decay_;
  actor_adam_ = std::make_unique<nn::Adam>(actor_->Parameters(), a);
  critic_adam_ = std::make_unique<nn::Adam>(critic_->Parameters(), c);
  if (twin_critics_) critic2_adam_ = std::make_unique<nn::Adam>(critic2_->Parameters(), c);
  replay_ = std::make_unique<ReplayBuffer>(size_t(capacity_), spec.observation_size, spec.action_size);
  updates_ = 0;
  warm_ = false;
}

void Ddpg::Scale(const std::vector<double>& observation, nn::Matrix& row) const {
  for (size_t i = 0; i < observation.size(); ++i) {
    row(0, Eigen::Index(i)) = float(observation[i] * (obs_scale_.empty() ? 1.0 : obs_scale_[i]));
  }
}

void Ddpg::Act(const std::vector<double>& observation, std::vector<double>& action) {
  act_in_.Resize(1, actor_->input_shape());
  Scale(observation, act_in_.m);
  const nn::Tensor& out = (actor_average_ ? actor_average_ : actor_)->Forward(act_in_);
  action.resize(size_t(spec_.action_size));
  for (int i = 0; i < spec_.action_size; ++i) action[i] = out.m(0, i) * action_row_(i);
}

void Ddpg::Observe(const Transition& t) {
  if (obs_scale_.empty()) {
    replay_->Add(t);
    return;
  }
  Transition scaled = t;
  for (size_t i = 0; i < obs_scale_.size(); ++i) {
    scaled.observation[i] *= obs_scale_[i];
    scaled.next_observation[i] *= obs_scale_[i];
  }
  replay_->Add(scaled);
}

UpdateStats Ddpg::Update() {
  if (!replay_) return {};
  if (!warm_) {  // decided together: every rank updates, or none
    double smallest = -double(replay_->size());
    job_->AllreduceMax(&smallest, 1);
    warm_ = -smallest >= double(warmup_);
    if (!warm_) return {};
  }
  const int n = int(batch_);
  const int os = spec_.observation_size, as = spec_.action_size;
  replay_->Sample(size_t(n), rng_, obs_, action_, reward_, next_obs_, not_terminal_);

  // Critic: y = r + gamma * (1 - terminal) * Q'(s', mu'(s')) (TD3: mu'(s') + clipped noise, and
  // the smaller of the two target critics).
  next_t_.Resize(n, actor_target_->input_shape());
  next_t_.m = next_obs_;
  next_action_ = actor_target_->Forward(next_t_).m;
  if (!action_scale_.empty()) next_action_ = next_action_.array().rowwise() * action_row_.array();
  if (target_noise_ > 0) {
    std::normal_distribution<double> noise(0.0, target_noise_);
    for (Eigen::Index k = 0; k < next_action_.size(); ++k) {
      const double e = std::clamp(noise(rng_), -target_noise_clip_, target_noise_clip_);
      next_action_.data()[k] = float(std::clamp(double(next_action_.data()[k]) + e, -1.0, 1.0));
    }
  }
  target_in_.Resize(n, critic_target_->input_shape());
  target_in_.m.leftCols(os) = next_obs_;
  target_in_.m.rightCols(as) = next_action_;
  const nn::Tensor& q_next = critic_target_->Forward(target_in_);
  if (twin_critics_) {
    q_next2_ = q_next.m;
    const nn::Tensor& q_next_b = critic2_target_->Forward(target_in_);
    q_next2_ = q_next2_.cwiseMin(q_next_b.m);
    y_ = reward_.array() + float(gamma_) * not_terminal_.array() * q_next2_.array();
  } else {
    y_ = reward_.array() + float(gamma_) * not_terminal_.array() * q_next.m.array();
  }

  critic_in_.Resize(n, critic_->input_shape());
  critic_in_.m.leftCols(os) = obs_;
  critic_in_.m.rightCols(as) = action_;
  const double critic_loss = FitCritic(*critic_, *critic_adam_, critic_sum_);
  if (twin_critics_) FitCritic(*critic2_, *critic2_adam_, critic2_sum_);
  ++updates_;
  if (updates_ % policy_delay_ != 0) {
    return {{"critic_loss", critic_loss}, {"actor_q", last_actor_q_}, {"updates", double(updates_)}};
  }

  // Actor: ascend Q(s, mu(s)); d(-mean Q)/da flows back through the critic into the actor.
  // With bc_weight: -Q / mean|Q| (TD3+BC's normalisation, arXiv:2106.06860) plus the squared
  // distance to the replayed action where the critic prefers it (the Q-filter).
  const bool clone = bc_weight_ > 0;
  if (clone) {
    critic_in_.m.rightCols(as) = action_;
    q_action_ = critic_->Forward(critic_in_).m;
  }
  obs_t_.Resize(n, actor_->input_shape());
  obs_t_.m = obs_;
  actor_->ZeroGrad();
  const nn::Tensor& mu = actor_->Forward(obs_t_);
  if (action_scale_.empty()) {
    critic_in_.m.rightCols(as) = mu.m;
  } else {
    critic_in_.m.rightCols(as) = mu.m.array().rowwise() * action_row_.array();
  }
  const nn::Tensor& q_mu = critic_->Forward(critic_in_);
  double actor_q = q_mu.m.mean();
  float q_scale = 1.0f;
  if (clone) {
    q_mu_ = q_mu.m;
    q_scale = float(1.0 / std::max(1e-6, double(q_mu_.array().abs().mean())));
  }
  grad_t_.m.setConstant(-q_scale / float(n));
  // Only d Q / d action: the critic's own gradients (FitCritic's, already stepped) are neither
  // needed nor touched.
  const nn::Tensor& dq_dinput = critic_->BackwardInput(grad_t_);
  grad_t_.Resize(n, actor_->output_shape());
  grad_t_.m = dq_dinput.m.rightCols(as);
  if (clone) {
    // d/dmu of bc_weight / n * sum_k |scale * mu_k - a_k|^2, on the rows the filter passes.
    const float g = float(2.0 * bc_weight_ / n);
    for (int k = 0; k < n; ++k) {
      if (bc_q_filter_ && !(q_action_(k, 0) > q_mu_(k, 0))) continue;
      grad_t_.m.row(k) += g * (critic_in_.m.row(k).rightCols(as) - action_.row(k));
    }
  }
  if (!action_scale_.empty()) grad_t_.m = grad_t_.m.array().rowwise() * action_row_.array();
  actor_->Backward(grad_t_);
  actor_sum_.Sum(*job_, actor_->Parameters(), double(n), {&actor_q});
  last_actor_q_ = actor_q;
  actor_adam_->Step();

  actor_target_->SoftUpdateFrom(*actor_, float(tau_));
  if (actor_average_) actor_average_->SoftUpdateFrom(*actor_, float(average_tau_));
  critic_target_->SoftUpdateFrom(*critic_, float(tau_));
  if (twin_critics_) critic2_target_->SoftUpdateFrom(*critic2_, float(tau_));
  if (job_->size() > 1 && updates_ % 100 == 0 &&
      !job_->SameOnEveryRank(nn::HashParameters(actor_->Parameters()) ^ nn::HashParameters(critic_->Parameters()) ^
                                                      (twin_critics_ ? nn::HashParameters(critic2_->Parameters()) : 0))) {
    throw Error("component '" + name_ + "' (ddpg): after update " + std::to_string(updates_) + " the networks differ between the " +
                std::to_string(job_->size()) + " ranks of the MPI job");
  }
  return {{"critic_loss", critic_loss}, {"actor_q", actor_q}, {"updates", double(updates_)}};
}

double Ddpg::FitCritic(nn::Network& critic, nn::Adam& adam, nn::GradientSum& sum) {
  critic.ZeroGrad();
  const nn::Tensor& q = critic.Forward(critic_in_);
  double loss = nn::MeanSquaredError(q.m, y_, &grad_);
  grad_t_.Resize(int(q.m.rows()), critic.output_shape());
  grad_t_.m = grad_;
  critic.Backward(grad_t_);
  sum.Sum(*job_, critic.Parameters(), double(q.m.rows()), {&loss});  // under mpirun: averaged over the ranks
  if (!std::isfinite(loss)) throw Error("component '" + name_ + "' (ddpg): the critic's loss is not finite; lower critic_lr or scale the rewards");
  adam.Step();
  return loss;
}

std::string Ddpg::Description() const {
  std::string d = actor_->Describe() + " || " + critic_->Describe();
  if (twin_critics_) d += " || twin " + critic2_->Describe();
  if (!action_scale_.empty()) {
    std::ostringstream a;
    a << " || action_scale";
    for (double v : action_scale_) a << ' ' << v;
    d += a.str();
  }
  if (actor_average_) {
    std::ostringstream a;
    a << " || acting: the actor's average, rate " << average_tau_;
    d += a.str();
  }
  return d;
}

namespace {
std::vector<std::pair<std::string, const nn::Matrix*>> Blobs(nn::Network& net, const nn::Adam* adam,
                                                               const std::string& prefix, nn::Matrix& steps) {
  std::vector<std::pair<std::string, const nn::Matrix*>> out;
  const auto params = net.Parameters();
  for (size_t i = 0; i < params.size(); ++i) out.emplace_back(prefix + ".param." + std::to_string(i), &params[i]->value);
  if (adam) {
    for (auto [name, m] : adam->State()) out.emplace_back(prefix + "." + name, m);
    steps.resize(1, 1);
    steps(0, 0) = float(adam->steps());
    out.emplace_back(prefix + ".adam.t", &steps);
  }
  return out;
}

void Restore(nn::Network& net, nn::Adam* adam, const std::string& prefix, const nn::BlobFile& f,
             const fs::path& path) {
  const auto params = net.Parameters();
  for (size_t i = 0; i < params.size(); ++i) {
    const nn::Matrix* m = f.Find(prefix + ".param." + std::to_string(i));
    if (m == nullptr || m->rows() != params[i]->value.rows() || m->cols() != params[i]->value.cols()) {
      throw Error(path.string() + ": " + prefix + " parameter " + std::to_string(i) + " is missing or of the wrong shape");
    }
    params[i]->value = *m;
  }
  if (adam) {
    std::vector<std::pair<std::string, nn::Matrix>> state;
    const std::string p = prefix + ".";
    for (const auto& [name, m] : f.blobs) {
      if (name.rfind(p + "adam.", 0) == 0 && name != p + "adam.t") state.emplace_back(name.substr(p.size()), m);
    }
    const nn::Matrix* t = f.Find(prefix + ".adam.t");
    adam->SetState(t ? int64_t((*t)(0, 0)) : 0, state);
  }
}
}  // namespace

void Ddpg::Save(const fs::path& dir) const {
  if (!actor_adam_) throw Error("component '" + name_ + "' (ddpg): Save before Configure");
  fs::create_directories(dir);
  auto& self = const_cast<Ddpg&>(*this);
  nn::Matrix s1, s2, s3, s4, counters(1, 1);
  counters(0, 0) = float(updates_);
  auto blobs = Blobs(*self.actor_, actor_adam_.get(), "actor", s1);
  for (auto& b : Blobs(*self.critic_, critic_adam_.get(), "critic", s2)) blobs.push_back(b);
  for (auto& b : Blobs(*self.actor_target_, nullptr, "actor_target", s3)) blobs.push_back(b);
  for (auto& b : Blobs(*self.critic_target_, nullptr, "critic_target", s4)) blobs.push_back(b);
  nn::Matrix s5, s6, s7;
  if (actor_average_) {
    for (auto& b : Blobs(*self.actor_average_, nullptr, "actor_average", s7)) blobs.push_back(b);
  }
  if (twin_critics_) {
    for (auto& b : Blobs(*self.critic2_, critic2_adam_.get(), "critic2", s5)) blobs.push_back(b);
    for (auto& b : Blobs(*self.critic2_target_, nullptr, "critic2_target", s6)) blobs.push_back(b);
  }
  blobs.emplace_back("updates", &counters);
  nn::SaveBlobFile(dir / "ddpg.bin", "ddpg", Description(), blobs);
  if (save_replay_) {
    replay_->Save(dir / "replay.bin");
    std::ostringstream sampler;
    sampler << rng_;
    WriteFileAtomic(dir / "sampler.txt", sampler.str());
  }
}

void Ddpg::Load(const fs::path& dir) {
  if (!actor_adam_) throw Error("component '" + name_ + "' (ddpg): Load before Configure");
  const fs::path path = dir / "ddpg.bin";
  const nn::BlobFile f = nn::LoadBlobFile(path);
  const std::string expected = Description();
  if (f.description != expected) throw Error(path.string() + ": saved from networks \"" + f.description + "\", not \"" + expected + "\"");
  Restore(*actor_, actor_adam_.get(), "actor", f, path);
  Restore(*critic_, critic_adam_.get(), "critic", f, path);
  Restore(*actor_target_, nullptr, "actor_target", f, path);
  Restore(*critic_target_, nullptr, "critic_target", f, path);
  if (actor_average_) Restore(*actor_average_, nullptr, "actor_average", f, path);
  if (twin_critics_) {
    Restore(*critic2_, critic2_adam_.get(), "critic2", f, path);
    Restore(*critic2_target_, nullptr, "critic2_target", f, path);
  }
  if (const nn::Matrix* u = f.Find("updates")) updates_ = int64_t((*u)(0, 0));
  if (save_replay_ && fs::exists(dir / "replay.bin")) {
    replay_->Load(dir / "replay.bin");
    if (fs::exists(dir / "sampler.txt")) {
      std::istringstream sampler(ReadFile(dir / "sampler.txt"));
      std::mt19937_64 rng;
      if (!(sampler >> rng)) throw Error((dir / "sampler.txt").string() + ": not a random generator's state (corrupt checkpoint?)");
      rng_ = rng;
    }
  }
  // Under mpirun every rank resumes from rank 0's files: the others draw other minibatches.
  if (job_->rank() > 0) rng_.seed(rng_() ^ (0x9e3779b97f4a7c15ull * uint64_t(job_->rank())));
  warm_ = false;
}

}  // namespace mimic::policy
