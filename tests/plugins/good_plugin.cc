// mimic_test_good: small, predictable components of every interface, for the host's tests.
#include <new>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include <mimic/observation.h>
#include <mimic/plugin.h>
#include <mimic/stop.h>
#include <opencv2/imgproc.hpp>

namespace mimic::test {

// A dark image with one bright square whose centre visits the grid's cells in order.
class TestCamera : public Camera {
 public:
  explicit TestCamera(const ComponentContext& ctx)
      : size_(static_cast<int>(ctx.params().GetInt("size"))),
        frames_(ctx.params().GetInt("frames")),
        grid_(static_cast<int>(ctx.params().GetInt("grid"))) {}
  static ParamSchema Schema() {
    ParamSchema s;
    s.Int("size", 40, "image side").Range(10, 1000).Unit("px");
    s.Int("frames", 25, "frames before the end of the stream").Min(1);
    s.Int("grid", 5, "cells per side").Range(1, 20);
    s.Double("gain", 1.0, "unused; for range tests").Range(0.0, 2.0).Unit("1");
    s.String("mode", "cells", "unused; for choice tests").Choices({"cells", "still"});
    s.DoubleList("offset", {0, 0}, "unused; for list tests").Size(2);
    s.Bool("flag", false, "unused; for bool tests");
    s.PathList("dirs", "unused; for path-list tests");
    s.DoubleMap("levels", {}, "unused; for map tests").OrList().Range(-5, 5);
    s.PathMap("places", "unused; for path-map tests");
    return s;
  }
  CameraInfo Info() const override { return {size_, size_, 30.0, false}; }
  void Reset(uint64_t) override { index_ = 0; }
  Status Grab(Frame& out) override {
    if (index_ >= frames_) return Status::EndOfStream();
    const int cell = static_cast<int>(index_ % (grid_ * grid_));
    const ImagePoint c = CellCenter(cell, grid_);
    out.image = cv::Mat(size_, size_, CV_8UC3, cv::Scalar::all(10));
    const int half = std::max(1, size_ / (4 * grid_));
    const cv::Point p(int(c.u * size_), int(c.v * size_));
    cv::rectangle(out.image, p - cv::Point(half, half), p + cv::Point(half, half),
                  cv::Scalar::all(250), cv::FILLED);
    out.index = index_;
    out.stamp_s = index_ / 30.0;
    out.labels.assign(1, Label{LabelKind::kHand, c, true});
    ++index_;
    return Status::Ok();
  }

 private:
  int size_;
  int64_t frames_;
  int grid_;
  int64_t index_ = 0;
};

// Brightness per cell, normalised: finds TestCamera's square.
class BrightestCell : public PositionEstimator {
 public:
  explicit BrightestCell(const ComponentContext& ctx)
      : grid_(static_cast<int>(ctx.params().GetInt("grid"))) {}
  static ParamSchema Schema() {
    ParamSchema s;
    s.Int("grid", 5, "cells per side").Range(1, 20);
    return s;
  }
  int grid() const override { return grid_; }
  Status Locate(const Frame& frame, Estimate& out) override {
    out.grid = grid_;
    out.probs.assign(size_t(grid_) * grid_, 0.0f);
    cv::cvtColor(frame.image, gray_, cv::COLOR_BGR2GRAY);
    for (int y = 0; y < gray_.rows; ++y) {
      for (int x = 0; x < gray_.cols; ++x) {
        const uchar g = gray_.at<uchar>(y, x);
        if (g > 128) out.probs[(y * grid_ / gray_.rows) * grid_ + x * grid_ / gray_.cols] += g;
      }
    }
    CompleteEstimate(out);
    return Status::Ok();
  }

 private:
  int grid_;
  cv::Mat gray_;
};

// Joints that integrate their velocity commands; no physics.
class TestRobot : public Robot {
 public:
  explicit TestRobot(const ComponentContext& ctx) {
    const int n = static_cast<int>(ctx.params().GetInt("joints"));
    for (int i = 0; i < n; ++i) {
      info_.joints.push_back({"j" + std::to_string(i), JointType::kRevolute, -1.0, 1.0, 1.0, 1.0, ""});
    }
    state_.position.assign(n, 0.0);
    state_.velocity.assign(n, 0.0);
    ParseCommandKind(ctx.params().GetString("command"), info_.command);
  }
  static ParamSchema Schema() {
    ParamSchema s;
    s.Int("joints", 2, "number of joints").Range(1, 32);
    s.String("command", "velocity", "the command kind it declares").Choices({"velocity", "position", "effort"});
    s.Component("camera", Interface::kCamera, "a camera it depends on (optional)").Optional();
    return s;
  }
  RobotInfo Info() const override { return info_; }
  void Reset(uint64_t) override {
    std::fill(state_.position.begin(), state_.position.end(), 0.0);
    state_.stamp_s = 0.0;
  }
  Status Apply(const std::vector<double>& command) override {
    if (command.size() != state_.position.size()) return Status::Failure("wrong command size");
    for (size_t i = 0; i < command.size(); ++i) {
      state_.velocity[i] = command[i];
      state_.position[i] = std::clamp(state_.position[i] + command[i] * info_.control_period_s,
                                      -1.0, 1.0);
    }
    state_.stamp_s += info_.control_period_s;
    return Status::Ok();
  }
  JointState State() const override { return state_; }

 private:
  RobotInfo info_;
  JointState state_;
};

// A task of `steps` steps: observes the joints (a part the host offers) and the step (its own);
// rewards "still" = -|q|^2 and "alive" = 1 per step; can misbehave (`fault` after `after` steps)
// and end early (`terminate_at`: terminated at that step, a success). On Configure it writes
// configured.txt into its own folder of the run folder, when there is one.
class TestTask : public Task {
 public:
  explicit TestTask(const ComponentContext& ctx)
      : name_(ctx.name()), run_dir_(ctx.run_dir()), steps_(ctx.params().GetInt("steps")),
        fault_(ctx.params().GetString("fault")), after_(ctx.params().GetInt("after")),
        terminate_at_(ctx.params().GetInt("terminate_at")) {}
  static ParamSchema Schema() {
    ParamSchema s;
    s.Int("steps", 10, "the episode's length").Range(1, 1000000);
    s.String("fault", "none", "what goes wrong").Choices({"none", "nan_reward", "nan_observation", "wrong_terms", "throw_configure"});
    s.Int("after", 0, "steps before the fault").Range(0, 1000000);
    s.Int("terminate_at", 0, "the episode ends (terminated, success) at this step; 0: never").Range(0, 1000000);
    return s;
  }
  static TaskNeeds Needs() { return {}; }
  TaskLayout Configure(const TaskSetup& setup) override {
    if (fault_ == "throw_configure") throw Error("this robot has the wrong colour");
    composer_ = std::make_unique<ObservationComposer>(std::vector<std::string>{"joint_positions"}, setup, steps_);
    if (!run_dir_.empty()) {
      std::filesystem::create_directories(run_dir_ / name_);
      std::ofstream(run_dir_ / name_ / "configured.txt") << setup.robot->joints.size() << "\n";
    }
    TaskLayout l;
    l.observation = composer_->layout();
    l.observation.push_back({"t", 1, "steps taken"});
    l.reward_terms = {"still", "alive"};
    l.metrics = {"final_t"};
    l.episode_steps = steps_;
    return l;
  }
  void Reset(uint64_t) override { t_ = 0; }
  void Observe(const TaskInput& in, std::vector<double>& obs) override {
    obs.clear();
    composer_->Compose(in, obs);
    obs.push_back(double(in.t));
    if (fault_ == "nan_observation" && in.t > after_) obs[0] = NAN;
  }
  StepOutcome Step(const TaskInput& in) override {
    t_ = in.t;
    double sq = 0;
    for (double q : in.joints->position) sq += q * q;
    StepOutcome o;
    o.rewards = {-sq, 1.0};
    if (fault_ == "nan_reward" && in.t > after_) o.rewards[0] = NAN;
    if (fault_ == "wrong_terms" && in.t > after_) o.rewards.push_back(0.0);
    if (terminate_at_ > 0 && in.t >= terminate_at_) o.terminated = o.success = true;
    return o;
  }
  std::vector<double> EpisodeMetrics() const override { return {double(t_)}; }

 private:
  std::string name_;
  std::filesystem::path run_dir_;
  int64_t steps_;
  std::string fault_;
  int64_t after_, terminate_at_, t_ = 0;
  std::unique_ptr<ObservationComposer> composer_;
};

// Needs an effort-commanded robot of exactly three joints, and a camera.
class PickyTask : public TestTask {
 public:
  using TestTask::TestTask;
  static TaskNeeds Needs() {
    TaskNeeds n;
    n.camera = true;
    n.commands = {CommandKind::kEffort};
    n.min_joints = n.max_joints = 3;
    return n;
  }
};

class ZeroPolicy : public Policy {
 public:
  explicit ZeroPolicy(const ComponentContext&) {}
  void Configure(const PolicySpec& spec) override { size_ = spec.action_size; }
  void Act(const std::vector<double>&, std::vector<double>& action) override {
    action.assign(size_, 0.0);
  }
  // Counts what it is offered: Save writes "transitions terminal" into transitions.txt.
  void Observe(const Transition& t) override {
    ++transitions_;
    terminal_ += t.terminal ? 1 : 0;
  }
  UpdateStats Update() override { return {}; }
  void Save(const std::filesystem::path& dir) const override {
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "transitions.txt") << transitions_ << " " << terminal_ << "\n";
  }
  void Load(const std::filesystem::path&) override {}

 private:
  int size_ = 0;
  int64_t transitions_ = 0, terminal_ = 0;
};

class ConstantExplorer : public Explorer {
 public:
  explicit ConstantExplorer(const ComponentContext& ctx) : value_(ctx.params().GetDouble("value")) {}
  static ParamSchema Schema() {
    ParamSchema s;
    s.Double("value", 0.1, "added to every action").Range(-1, 1);
    return s;
  }
  void Reset(uint64_t) override {}
  void Perturb(const ExploreInput&, std::vector<double>& action) override {
    for (double& a : action) a += value_;
  }

 private:
  double value_;
};

// Estimator that needs a camera: tests component references and build order.
class NeedsCamera : public PositionEstimator {
 public:
  explicit NeedsCamera(const ComponentContext& ctx)
      : camera_(ctx.Resolve<Camera>("source")) {}
  static ParamSchema Schema() {
    ParamSchema s;
    s.Component("source", Interface::kCamera, "the camera");
    s.Component("other", Interface::kEstimator, "another estimator (optional)").Optional();
    return s;
  }
  int grid() const override { return 5; }
  Status Locate(const Frame&, Estimate& out) override { return Status::Ok(); }

 private:
  Camera& camera_;
};

// Reads the truth from the frame's label: a perfect estimator, for testing what is built on one.
class LabelOracle : public PositionEstimator {
 public:
  explicit LabelOracle(const ComponentContext& ctx) : grid_(static_cast<int>(ctx.params().GetInt("grid"))) {}
  static ParamSchema Schema() {
    ParamSchema s;
    s.Int("grid", 5, "cells per side").Range(1, 20);
    return s;
  }
  int grid() const override { return grid_; }
  Status Locate(const Frame& frame, Estimate& out) override {
    out.grid = grid_;
    out.probs.assign(size_t(grid_) * grid_, 0.0f);
    if (frame.labels.empty() || !frame.labels[0].visible) {
      out.cell = -1;
      return Status::Ok();
    }
    const ImagePoint p = frame.labels[0].point;
    out.cell = CellOf(p.u, p.v, grid_);
    out.probs[out.cell] = 1.0f;
    out.point = p;
    out.confidence = 1.0;
    return Status::Ok();
  }

 private:
  int grid_;
};

class ThrowingCamera : public Camera {
 public:
  explicit ThrowingCamera(const ComponentContext& ctx) {
    throw Error("cannot open device /dev/video9: no such device");
  }
  CameraInfo Info() const override { return {}; }
  void Reset(uint64_t) override {}
  Status Grab(Frame&) override { return Status::Ok(); }
};

// A camera whose factory takes `seconds` and never polls StopRequested() (a device that is slow
// to open): tests that a stop during start-up is honoured anyway.
class SlowStartCamera : public Camera {
 public:
  explicit SlowStartCamera(const ComponentContext& ctx) {
    std::this_thread::sleep_for(std::chrono::duration<double>(ctx.params().GetDouble("seconds")));
  }
  static ParamSchema Schema() {
    ParamSchema s;
    s.Double("seconds", 60.0, "how long the factory takes").Range(0, 600).Unit("s");
    return s;
  }
  CameraInfo Info() const override { return {}; }
  void Reset(uint64_t) override {}
  Status Grab(Frame&) override { return Status::Ok(); }
};

// A camera whose Grab fails: tests that the host names component and plugin.
class FailingCamera : public Camera {
 public:
  explicit FailingCamera(const ComponentContext&) {}
  CameraInfo Info() const override { return {8, 8, 30.0, true}; }
  void Reset(uint64_t) override {}
  Status Grab(Frame&) override { return Status::Failure("device unplugged"); }
};


// Glitches, for the host's fault handling: each wraps a real component (or, for the policy, acts
// as zero_policy) and misbehaves from call `after` on, `count` times.
ParamSchema GlitchSchema(Interface wrapped, const char* wrapped_param, std::vector<std::string> faults) {
  ParamSchema s;
  if (wrapped_param != nullptr) s.Component(wrapped_param, wrapped, "the component wrapped");
  s.String("fault", faults.front(), "what goes wrong").Choices(std::move(faults));
  s.Int("after", 5, "calls that behave before the fault").Min(0);
  s.Int("count", 1000000, "faulty calls, then normal again").Min(0);
  s.Double("stall", 5.0, "fault stall: seconds a call hangs").Range(0, 600).Unit("s");
  s.Int("rank", -1, "under mpirun: the rank that misbehaves (-1: every rank)").Min(-1);
  return s;
}

class Glitch {
 protected:
  explicit Glitch(const ComponentContext& ctx)
      : fault_(ctx.params().GetString("fault")), after_(ctx.params().GetInt("after")),
        count_(ctx.params().GetInt("count")), stall_(ctx.params().GetDouble("stall")),
        rank_(ctx.params().GetInt("rank")), job_(&ctx.collective()) {}
  // True when this call is faulty.
  bool Now() {
    const int64_t i = calls_++;
    return i >= after_ && i < after_ + count_ && (rank_ < 0 || job_->rank() == rank_);
  }
  void Stall() const { std::this_thread::sleep_for(std::chrono::duration<double>(stall_)); }
  std::string fault_;
  int64_t after_, count_, calls_ = 0;
  double stall_;
  int64_t rank_;
  const Collective* job_;
};

class GlitchCamera : public Camera, Glitch {
 public:
  explicit GlitchCamera(const ComponentContext& ctx) : Glitch(ctx), inner_(ctx.Resolve<Camera>("camera")) {}
  CameraInfo Info() const override { return inner_.Info(); }
  void Reset(uint64_t seed) override { inner_.Reset(seed); }
  Status Grab(Frame& out) override {
    const Status s = inner_.Grab(out);
    if (!s.ok() || !Now()) return s;
    if (fault_ == "wrong_size") cv::resize(out.image, out.image, cv::Size(out.image.cols / 2, out.image.rows / 2));
    if (fault_ == "empty") out.image.release();
    if (fault_ == "timeout") return Status::Timeout("frame late");
    if (fault_ == "bad_alloc") throw std::bad_alloc();  // as a huge allocation would
    return s;
  }

 private:
  Camera& inner_;
};

class GlitchEstimator : public PositionEstimator, Glitch {
 public:
  explicit GlitchEstimator(const ComponentContext& ctx) : Glitch(ctx), inner_(ctx.Resolve<PositionEstimator>("estimator")) {}
  int grid() const override { return inner_.grid(); }
  Status Locate(const Frame& frame, Estimate& out) override {
    const Status s = inner_.Locate(frame, out);
    if (!s.ok() || !Now()) return s;
    if (fault_ == "nan") std::fill(out.probs.begin(), out.probs.end(), std::nanf(""));
    if (fault_ == "wrong_grid") out.probs.resize(3);
    return s;
  }

 private:
  PositionEstimator& inner_;
};

class GlitchRobot : public Robot, Glitch {
 public:
  explicit GlitchRobot(const ComponentContext& ctx) : Glitch(ctx), inner_(ctx.Resolve<Robot>("robot")) {}
  RobotInfo Info() const override { return inner_.Info(); }
  void Reset(uint64_t seed) override { inner_.Reset(seed); }
  Status Apply(const std::vector<double>& command) override {
    const Status s = inner_.Apply(command);
    faulty_ = Now();
    if (faulty_ && fault_ == "timeout") return Status::Timeout("the device answered late");
    return s;
  }
  JointState State() const override {
    JointState st = inner_.State();
    if (faulty_ && fault_ == "nan_state") st.position.back() = std::nan("");
    return st;
  }
  void Stop() override { inner_.Stop(); }

 private:
  Robot& inner_;
  bool faulty_ = false;
};

class GlitchPolicy : public Policy, Glitch {
 public:
  explicit GlitchPolicy(const ComponentContext& ctx) : Glitch(ctx) {}
  void Configure(const PolicySpec& spec) override { size_ = spec.action_size; }
  void Act(const std::vector<double>&, std::vector<double>& action) override {
    action.assign(size_, 0.0);
    if (fault_ == "stall" || fault_ == "nan_loss" || fault_ == "stop") return;
    if (!Now()) return;
    if (fault_ == "nan_action") action[0] = std::nan("");
    if (fault_ == "wrong_size") action.push_back(0.0);
  }
  void Observe(const Transition&) override {}
  UpdateStats Update() override {
    if (fault_ == "nan_loss" && Now()) return {{"critic_loss", std::nan("")}};
    if (fault_ == "stall" && Now()) Stall();
    // A stop request (Ctrl-C) that reaches this process while it updates, as one rank of an MPI
    // job can see it later than the others.
    if (fault_ == "stop" && Now()) RequestStop();
    return {{"critic_loss", 0.5}};
  }
  void Save(const std::filesystem::path& dir) const override {
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "policy.txt") << "zero\n";
  }
  void Load(const std::filesystem::path&) override {}

 private:
  int size_ = 0;
};

}  // namespace mimic::test

MIMIC_PLUGIN("mimic_test_good", "1.2.3") {
  using namespace mimic::test;
  registrar.Add<TestCamera>("test_camera", "a bright square on the grid", TestCamera::Schema());
  registrar.Add<BrightestCell>("brightest_cell", "brightness per cell", BrightestCell::Schema());
  registrar.Add<TestRobot>("test_robot", "integrating joints", TestRobot::Schema());
  registrar.Add<ZeroPolicy>("zero_policy", "always 0", mimic::ParamSchema());
  registrar.Add<TestTask>("test_task", "a task of joint positions, can misbehave", TestTask::Schema());
  registrar.Add<PickyTask>("picky_task", "needs a camera and a 3-joint effort robot", TestTask::Schema());
  registrar.Add<ConstantExplorer>("constant_explorer", "adds a constant",
                                  ConstantExplorer::Schema());
  registrar.Add<NeedsCamera>("needs_camera", "refers to a camera", NeedsCamera::Schema());
  registrar.Add<LabelOracle>("label_oracle", "the frame's own label", LabelOracle::Schema());
  registrar.Add<ThrowingCamera>("throwing_camera", "its factory throws", mimic::ParamSchema());
  registrar.Add<FailingCamera>("failing_camera", "Grab() fails", mimic::ParamSchema());
  registrar.Add<SlowStartCamera>("slow_start_camera", "its factory takes a minute", SlowStartCamera::Schema());
  using mimic::Interface;
  registrar.Add<GlitchCamera>("glitch_camera", "a camera that misbehaves",
                              GlitchSchema(Interface::kCamera, "camera", {"wrong_size", "empty", "timeout", "bad_alloc"}));
  registrar.Add<GlitchEstimator>("glitch_estimator", "an estimator that misbehaves",
                                 GlitchSchema(Interface::kEstimator, "estimator", {"nan", "wrong_grid"}));
  registrar.Add<GlitchRobot>("glitch_robot", "a robot that misbehaves",
                             GlitchSchema(Interface::kRobot, "robot", {"nan_state", "timeout"}));
  registrar.Add<GlitchPolicy>("glitch_policy", "a policy that misbehaves",
                              GlitchSchema(Interface::kPolicy, nullptr, {"nan_action", "wrong_size", "nan_loss", "stall", "stop"}));
  // Registered as a robot, but the factory makes a camera.
  mimic::ComponentInfo liar;
  liar.interface = mimic::Interface::kRobot;
  liar.name = "lying_robot";
  liar.summary = "claims to be a robot";
  liar.factory = [](const mimic::ComponentContext& ctx) -> std::unique_ptr<mimic::Component> {
    return std::make_unique<FailingCamera>(ctx);
  };
  registrar.Add(std::move(liar));
}
