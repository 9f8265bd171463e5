// DDPG on a standard task (pendulum swing-up), its checkpoints, and the explorers: the heuristic
// H_t's Broyden Jacobian and its steering, Gaussian and OU noise, the fade schedule.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <map>

#include "ddpg.h"
#include "explorers.h"
#include "pendulum.h"

namespace mimic::policy {
namespace {

namespace fs = std::filesystem;

Params Defaults(const ParamSchema& schema, const std::map<std::string, ParamValue>& set = {}) {
  return schema.Defaults({set.begin(), set.end()});
}

ComponentContext Context(Params p, uint64_t seed = 1) {
  return ComponentContext("test", "test", std::move(p), seed, ".", [](const std::string&) { return nullptr; });
}

double Evaluate(Ddpg& ddpg, int episodes, uint64_t seed) {
  test::Pendulum env(seed);
  double total = 0;
  std::vector<double> a;
  for (int e = 0; e < episodes; ++e) {
    auto obs = env.Reset();
    bool done = false;
    while (!done) {
      ddpg.Act(obs, a);
      total += env.Step(a[0], done);
      obs = env.Observation();
    }
  }
  return total / episodes;
}

const std::map<std::string, ParamValue> kTd3 = {
    {"twin_critics", true}, {"target_noise", 0.2}, {"target_noise_clip", 0.5}, {"policy_delay", int64_t{2}}};

std::unique_ptr<Ddpg> Train(int steps, uint64_t seed, std::map<std::string, ParamValue> extra = {}) {
  std::map<std::string, ParamValue> set = {
      {"actor_hidden", std::vector<double>{64, 64}}, {"critic_hidden", std::vector<double>{64, 64}},
      {"actor_lr", 1e-3}, {"critic_lr", 1e-3}, {"batch", int64_t{64}}, {"warmup", int64_t{1000}},
      {"gamma", 0.98}, {"tau", 0.01}};
  for (const auto& [k, v] : extra) set[k] = v;
  auto ddpg = std::make_unique<Ddpg>(Context(Defaults(Ddpg::Schema(), set), seed));
  ddpg->Configure({3, 1, seed});
  GaussianExplorer noise(Context(Defaults(GaussianExplorer::Schema(), {{"sigma", 0.2}, {"fade", false}}), seed));
  test::Pendulum env(seed);
  auto obs = env.Reset();
  std::vector<double> a;
  for (int t = 0; t < steps; ++t) {
    ddpg->Act(obs, a);
    ExploreInput in;
    noise.Perturb(in, a);
    a[0] = std::clamp(a[0], -1.0, 1.0);
    bool done = false;
    Transition tr;
    tr.observation = obs;
    tr.action = a;
    tr.reward = env.Step(a[0], done);
    tr.next_observation = env.Observation();
    tr.terminal = false;  // a time limit, not a terminal state
    ddpg->Observe(tr);
    ddpg->Update();
    obs = done ? env.Reset() : tr.next_observation;
  }
  return ddpg;
}

TEST(Ddpg, LearnsToSwingUpThePendulum) {
  auto untrained = Train(1, 3);
  const double before = Evaluate(*untrained, 5, 100);
  auto ddpg = Train(12000, 3);
  const double after = Evaluate(*ddpg, 5, 100);
  // Random and untrained policies score about -1200; published DDPG about -190 (SB3 RL Zoo,
  // 20k steps). 12k steps with small networks must clear -400.
  EXPECT_LT(before, -700);
  EXPECT_GT(after, -400) << "before " << before;
  RecordProperty("return_before", std::to_string(before));
  RecordProperty("return_after", std::to_string(after));
}

// TD3's three changes (twin critics, target smoothing, delayed actor): the same swing-up, the
// same bound; a checkpoint holds the second critic and is refused by a DDPG without it.
TEST(Ddpg, Td3LearnsToSwingUpThePendulumAndItsCheckpointsHoldBothCritics) {
  auto td3 = Train(12000, 3, kTd3);
  const double after = Evaluate(*td3, 5, 100);
  EXPECT_GT(after, -400);
  RecordProperty("return_after", std::to_string(after));
  std::vector<double> a, b;
  td3->Act({0.2, 0.9, -0.5}, a);
  auto again = Train(12000, 3, kTd3);
  again->Act({0.2, 0.9, -0.5}, b);
  EXPECT_EQ(a, b);  // seeded: the smoothing noise too
  auto ddpg = Train(12000, 3);
  ddpg->Act({0.2, 0.9, -0.5}, b);
  EXPECT_NE(a, b);  // the options change the learning

  const fs::path dir = fs::temp_directory_path() / ("mimic_td3_" + std::to_string(::getpid()));
  td3->Save(dir);
  std::map<std::string, ParamValue> set = kTd3;
  set["actor_hidden"] = std::vector<double>{64, 64};
  set["critic_hidden"] = std::vector<double>{64, 64};
  Ddpg other(Context(Defaults(Ddpg::Schema(), set), 9));
  other.Configure({3, 1, 9});
  other.Load(dir);
  other.Act({0.2, 0.9, -0.5}, b);
  EXPECT_EQ(a, b);
  Ddpg single(Context(Defaults(Ddpg::Schema(), {{"actor_hidden", std::vector<double>{64, 64}},
                                                 {"critic_hidden", std::vector<double>{64, 64}}}), 9));
  single.Configure({3, 1, 9});
  EXPECT_THROW(single.Load(dir), Error);
  fs::remove_all(dir);
}

TEST(Ddpg, CheckpointRoundTripGivesTheSameActions) {
  auto ddpg = Train(1500, 4);
  const fs::path dir = fs::temp_directory_path() / ("mimic_ddpg_" + std::to_string(::getpid()));
  ddpg->Save(dir);
  Ddpg other(Context(Defaults(Ddpg::Schema(), {
      {"actor_hidden", std::vector<double>{64, 64}}, {"critic_hidden", std::vector<double>{64, 64}}}), 9));
  other.Configure({3, 1, 9});
  other.Load(dir);
  std::vector<double> a, b;
  for (double x : {-1.0, 0.0, 0.5}) {
    ddpg->Act({x, 0.3, 1.0}, a);
    other.Act({x, 0.3, 1.0}, b);
    EXPECT_EQ(a, b);
  }
  Ddpg wrong(Context(Defaults(Ddpg::Schema(), {{"actor_hidden", std::vector<double>{32}}}), 9));
  wrong.Configure({3, 1, 9});
  EXPECT_THROW(wrong.Load(dir), Error);
  fs::remove_all(dir);
}

TEST(Ddpg, TheSameSeedGivesTheSamePolicy) {
  auto a = Train(1300, 5), b = Train(1300, 5);
  std::vector<double> x, y;
  a->Act({0.2, 0.9, -0.5}, x);
  b->Act({0.2, 0.9, -0.5}, y);
  EXPECT_EQ(x, y);
}

// action_scale bounds what the actor alone does per joint (mu = scale * tanh), is part of what a
// checkpoint was saved from, and refuses values outside (0, 1] or of the wrong count.
TEST(Ddpg, ActionScaleBoundsTheActorAndIsPartOfItsCheckpoint) {
  auto largest = [](Ddpg& d) {
    double m = 0;
    std::vector<double> a;
    for (double th = -3.0; th <= 3.0; th += 0.25) {
      for (double w : {-6.0, 0.0, 6.0}) {
        d.Act({std::cos(th), std::sin(th), w}, a);
        m = std::max(m, std::abs(a[0]));
      }
    }
    return m;
  };
  auto free = Train(3000, 6);
  auto half = Train(3000, 6, {{"action_scale", std::vector<double>{0.5}}});
  const double free_max = largest(*free), half_max = largest(*half);
  EXPECT_GT(free_max, 0.6);  // the swing-up wants full torque: without the bound the actor exceeds it
  EXPECT_LE(half_max, 0.5);
  EXPECT_GT(half_max, 0.3);  // and with it the actor still uses what it is given
  RecordProperty("largest_free", std::to_string(free_max));
  RecordProperty("largest_half", std::to_string(half_max));

  const fs::path dir = fs::temp_directory_path() / ("mimic_ddpg_scale_" + std::to_string(::getpid()));
  half->Save(dir);
  const std::map<std::string, ParamValue> nets = {{"actor_hidden", std::vector<double>{64, 64}},
                                                  {"critic_hidden", std::vector<double>{64, 64}}};
  Ddpg unscaled(Context(Defaults(Ddpg::Schema(), nets), 9));
  unscaled.Configure({3, 1, 9});
  EXPECT_THROW(unscaled.Load(dir), Error);
  auto scaled_set = nets;
  scaled_set["action_scale"] = std::vector<double>{0.5};
  Ddpg scaled(Context(Defaults(Ddpg::Schema(), scaled_set), 9));
  scaled.Configure({3, 1, 9});
  scaled.Load(dir);
  std::vector<double> a, b;
  half->Act({0.2, 0.9, -0.5}, a);
  scaled.Act({0.2, 0.9, -0.5}, b);
  EXPECT_EQ(a, b);
  fs::remove_all(dir);

  for (double bad : {0.0, -0.5, 1.5}) {
    EXPECT_THROW(Ddpg(Context(Defaults(Ddpg::Schema(), {{"action_scale", std::vector<double>{bad}}}))), Error) << bad;
  }
  Ddpg two(Context(Defaults(Ddpg::Schema(), {{"action_scale", std::vector<double>{0.5, 0.5}}})));
  try {
    two.Configure({3, 1, 1});
    ADD_FAILURE() << "two values for one joint were accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("action_scale has 2 entries"));
  }
}

// bc_weight clones the replayed actions into the actor; the Q-filter clones only those the critic
// rates above the actor's own. A one-step task (gamma 0): the reward -(a + 0.5)^2 whatever the
// state, replayed actions uniform in [-1, 1].
// A small DDPG on a one-step task (gamma 0): 3000 transitions whose reward is -(a + 0.5)^2
// whatever the state, the replayed actions uniform in [-1, 1], an update after each;
// `after_update(t)` runs after update t. `extra` adds or overrides the DDPG's parameters.
std::unique_ptr<Ddpg> TrainOnOneStepTask(std::map<std::string, ParamValue> extra,
                                         const std::function<void(Ddpg&, int)>& after_update = {}) {
  std::map<std::string, ParamValue> set = {
      {"actor_hidden", std::vector<double>{32}}, {"critic_hidden", std::vector<double>{32}},
      {"actor_lr", 3e-3}, {"critic_lr", 3e-3}, {"batch", int64_t{64}}, {"warmup", int64_t{64}},
      {"gamma", 0.0}};
  for (auto& [k, v] : extra) set[k] = v;
  auto d = std::make_unique<Ddpg>(Context(Defaults(Ddpg::Schema(), set), 3));
  d->Configure({2, 1, 3});
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int t = 0; t < 3000; ++t) {
    Transition tr;
    tr.observation = {u(rng), u(rng)};
    tr.action = {u(rng)};
    tr.reward = -(tr.action[0] + 0.5) * (tr.action[0] + 0.5);
    tr.next_observation = tr.observation;
    tr.terminal = true;
    d->Observe(tr);
    d->Update();
    if (after_update) after_update(*d, t);
  }
  return d;
}

TEST(Ddpg, BehaviourCloningFollowsTheReplayAndTheQFilterKeepsOnlyTheBetterActions) {
  auto train = [](double bc, bool filter) {
    auto d = TrainOnOneStepTask({{"bc_weight", bc}, {"bc_q_filter", filter}});
    double sum = 0;
    std::vector<double> a;
    for (double x : {-0.8, -0.3, 0.2, 0.7}) {
      d->Act({x, -x}, a);
      sum += a[0];
    }
    return sum / 4;
  };
  const double ddpg = train(0.0, true), filtered = train(20.0, true), unfiltered = train(20.0, false);
  EXPECT_NEAR(ddpg, -0.5, 0.1);
  EXPECT_NEAR(filtered, -0.5, 0.1);  // only actions nearer -0.5 than the actor's pass the filter
  EXPECT_GT(unfiltered, -0.25);      // every replayed action cloned: pulled toward their mean, 0
  RecordProperty("ddpg", std::to_string(ddpg));
  RecordProperty("filtered", std::to_string(filtered));
  RecordProperty("unfiltered", std::to_string(unfiltered));
}

// act_average_tau: the actor that acts is a Polyak average of the learned one. A one-step task
// (gamma 0, the reward -(a + 0.5)^2): the averaged actor still learns the answer, moves less
// from one update to the next than the learned actor does, is what a checkpoint restores, and
// at rate 1 is the learned actor itself.
TEST(Ddpg, TheAveragedActorLearnsMovesLessBetweenUpdatesAndIsPartOfItsCheckpoint) {
  struct Run {
    std::unique_ptr<Ddpg> ddpg;
    double last = 0, travel = 0;  // the action at a fixed state, and its travel over the last 1000 updates
  };
  auto train = [](double rate) {
    Run r;
    std::vector<double> a;
    r.ddpg = TrainOnOneStepTask({{"act_average_tau", rate}}, [&](Ddpg& d, int t) {
      d.Act({0.3, -0.3}, a);
      if (t >= 2000) r.travel += std::abs(a[0] - r.last);
      r.last = a[0];
    });
    return r;
  };
  Run learned = train(0.0), averaged = train(0.01), one = train(1.0);
  EXPECT_NEAR(learned.last, -0.5, 0.1);
  EXPECT_NEAR(averaged.last, -0.5, 0.1);
  EXPECT_LT(averaged.travel, 0.5 * learned.travel);
  EXPECT_EQ(one.last, learned.last);  // rate 1: the average is the actor
  RecordProperty("travel_learned", std::to_string(learned.travel));
  RecordProperty("travel_averaged", std::to_string(averaged.travel));

  const fs::path dir = fs::temp_directory_path() / ("mimic_ddpg_average_" + std::to_string(::getpid()));
  averaged.ddpg->Save(dir);
  std::map<std::string, ParamValue> nets = {{"actor_hidden", std::vector<double>{32}},
                                            {"critic_hidden", std::vector<double>{32}}};
  Ddpg plain(Context(Defaults(Ddpg::Schema(), nets), 9));
  plain.Configure({2, 1, 9});
  EXPECT_THROW(plain.Load(dir), Error);  // saved acting with the average: not the same policy
  nets["act_average_tau"] = 0.01;
  Ddpg again(Context(Defaults(Ddpg::Schema(), nets), 9));
  again.Configure({2, 1, 9});
  again.Load(dir);
  std::vector<double> a, b;
  averaged.ddpg->Act({0.3, -0.3}, a);
  again.Act({0.3, -0.3}, b);
  EXPECT_EQ(a, b);
  fs::remove_all(dir);
}

// A linear "robot": the image point is p = p0 + A q. The heuristic must learn A by Broyden and
// then drive p to the target.
TEST(Heuristic, LearnsTheImageJacobianAndSteersToTheTarget) {
  HeuristicExplorer h(Context(Defaults(HeuristicExplorer::Schema(), {{"fade", false}}), 2));
  h.Reset(1);
  Eigen::MatrixXd A(2, 3);
  A << 0.10, -0.05, 0.02, 0.03, 0.08, -0.06;
  const Eigen::Vector2d p0(0.5, 0.5);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(3);
  const ImagePoint target{0.7, 0.35};
  double distance = 1;
  for (int t = 0; t < 300; ++t) {
    JointState js;
    js.position = {q[0], q[1], q[2]};
    Estimate robot;
    robot.cell = 0;
    const Eigen::Vector2d p = p0 + A * q;
    robot.point = {p.x(), p.y()};
    ExploreInput in;
    in.joints = &js;
    in.robot = &robot;
    in.target = target;
    std::vector<double> action(3, 0.0);  // mu(s) = 0: the heuristic alone
    h.Perturb(in, action);
    for (int i = 0; i < 3; ++i) q[i] += std::clamp(action[i], -1.0, 1.0) * 0.1;  // one control step
    distance = (p0 + A * q - Eigen::Vector2d(target.u, target.v)).norm();
  }
  EXPECT_LT(distance, 0.01);
  EXPECT_GT(h.updates(), 20);  // the Jacobian learned from the motion it excited
  // The learned Jacobian predicts motion along the directions explored.
  const Eigen::VectorXd dq = Eigen::VectorXd::Constant(3, 0.01);
  EXPECT_LT((h.jacobian() * dq - A * dq).norm(), 0.2 * (A * dq).norm() + 1e-4);
}

// Six "joints", a 2-D image: four directions the camera does not see. With motion_weights the
// heuristic reaches the target mostly with the joints weighted 1, and the posture pull brings the
// others back to where they started without moving the image point.
TEST(Heuristic, PostureInTheNullSpaceAndMotionWeights) {
  Eigen::MatrixXd A(2, 6);
  A << 0.10, -0.05, 0.04, 0.02, 0.03, 0.01,  //
      0.03, 0.08, -0.06, 0.02, -0.01, 0.02;
  const Eigen::Vector2d p0(0.5, 0.5);
  const ImagePoint target{0.62, 0.38};
  auto run = [&](const std::map<std::string, ParamValue>& set, Eigen::VectorXd& q) {
    std::map<std::string, ParamValue> all = set;
    all["fade"] = false;
    HeuristicExplorer h(Context(Defaults(HeuristicExplorer::Schema(), all), 3));
    h.Reset(1);
    q = Eigen::VectorXd::Constant(6, 0.2);
    for (int t = 0; t < 600; ++t) {
      JointState js;
      js.position.assign(q.data(), q.data() + 6);
      Estimate robot;
      robot.cell = 0;
      const Eigen::Vector2d p = p0 + A * q;
      robot.point = {p.x(), p.y()};
      ExploreInput in;
      in.joints = &js;
      in.robot = &robot;
      in.target = target;
      std::vector<double> action(6, 0.0);
      h.Perturb(in, action);
      for (int i = 0; i < 6; ++i) q[i] += std::clamp(action[i], -1.0, 1.0) * 0.05;
    }
    return (p0 + A * q - Eigen::Vector2d(target.u, target.v)).norm();
  };
  Eigen::VectorXd plain, held;
  EXPECT_LT(run({}, plain), 0.01);
  const double moved_plain = (plain.tail(4) - Eigen::VectorXd::Constant(4, 0.2)).norm();
  EXPECT_LT(run({{"posture_gain", 2.0},
                 {"posture_weights", std::vector<double>{0, 0, 1, 1, 1, 1}},
                 {"motion_weights", std::vector<double>{1, 1, 0.1, 0.1, 0.1, 0.1}}},
                held),
            0.01);
  const double moved_held = (held.tail(4) - Eigen::VectorXd::Constant(4, 0.2)).norm();
  EXPECT_LT(moved_held, 0.1 * moved_plain) << "plain " << moved_plain << ", held " << moved_held;
}

TEST(Heuristic, PostureListsOfTheWrongLengthAreRefused) {
  HeuristicExplorer h(Context(Defaults(HeuristicExplorer::Schema(),
                                       {{"fade", false}, {"warmup", int64_t(0)}, {"posture_gain", 1.0},
                                        {"posture_weights", std::vector<double>{1, 1, 1}}}),
                              1));
  h.Reset(1);
  JointState js;
  Estimate robot;
  robot.cell = 0;
  ExploreInput in;
  in.joints = &js;
  in.robot = &robot;
  in.target = ImagePoint{0.6, 0.4};
  std::vector<double> action(2, 0.0);
  auto steps = [&] {
    for (int t = 0; t < 5; ++t) {
      js.position = {0.1 * t, -0.05 * t};
      robot.point = {0.5 + 0.01 * t, 0.5};
      action.assign(2, 0.0);
      h.Perturb(in, action);
    }
  };
  EXPECT_THROW(steps(), Error);
}

TEST(Heuristic, WithoutAnEstimateItOnlyExcites) {
  HeuristicExplorer h(Context(Defaults(HeuristicExplorer::Schema(), {{"excitation", 0.0}}), 2));
  ExploreInput in;
  std::vector<double> action = {0.1, 0.2};
  h.Perturb(in, action);
  EXPECT_EQ(action, (std::vector<double>{0.1, 0.2}));
}

TEST(Fade, WeightFollowsTheSchedule) {
  FadeSchedule f;
  f.enabled = true;
  f.power = 2.0;
  f.floor = 0.1;
  EXPECT_DOUBLE_EQ(f.Weight(0.0), 1.0);
  EXPECT_DOUBLE_EQ(f.Weight(0.5), 0.25);
  EXPECT_DOUBLE_EQ(f.Weight(1.0), 0.1);
}

TEST(Noise, OuIsTemporallyCorrelatedAndGaussianIsNot) {
  OuExplorer ou(Context(Defaults(OuExplorer::Schema(), {{"fade", false}}), 1));
  GaussianExplorer g(Context(Defaults(GaussianExplorer::Schema(), {{"fade", false}}), 1));
  auto lag1 = [](Explorer& e) {
    e.Reset(7);
    std::vector<double> xs;
    for (int i = 0; i < 4000; ++i) {
      std::vector<double> a(1, 0.0);
      e.Perturb(ExploreInput(), a);
      xs.push_back(a[0]);
    }
    double m = 0, c0 = 0, c1 = 0;
    for (double x : xs) m += x / xs.size();
    for (size_t i = 0; i + 1 < xs.size(); ++i) {
      c0 += (xs[i] - m) * (xs[i] - m);
      c1 += (xs[i] - m) * (xs[i + 1] - m);
    }
    return c1 / c0;
  };
  EXPECT_GT(lag1(ou), 0.7);  // 1 - theta = 0.85
  EXPECT_LT(std::abs(lag1(g)), 0.1);
}

}  // namespace
}  // namespace mimic::policy
