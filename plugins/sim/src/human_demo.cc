#include "human_demo.h"

#include <algorithm>
#include <cmath>

namespace mimic::sim {

ParamSchema HumanDemo::Schema() {
  ParamSchema s;
  s.Component("scene", Interface::kRobot, "a bullet_arm whose table and button are drawn behind the hand (optional)")
      .Optional();
  s.Bool("show_robot", false, "draw the robot too (the paper's demonstrations show the human alone)");
  AddViewParams(s);
  s.String("mode", "scripted", "scripted: along the waypoints; random: a new place every frame")
      .Choices({"scripted", "random"});
  s.DoubleList("waypoints",
               {0.22, -0.18, 0.34,   // upper left of the image
                0.22, -0.18, 0.14,   // down
                0.22, 0.16, 0.14,    // to the right
                0.25, 0.0, 0.045},   // onto the button
               "fingertip path, x y z per waypoint, in the world")
      .Unit("m");
  s.Double("duration", 6.0, "time to follow the whole path").Range(0.1, 600).Unit("s");
  s.Double("hold", 0.0, "time the hand then stays at the last waypoint (pressing the button)").Range(0, 600).Unit("s");
  s.Double("fps", 30.0, "frame rate").Range(1, 1000).Unit("Hz");
  s.Bool("loop", false, "start again at the end instead of ending the stream");
  s.Double("timing_jitter", 0.15, "how unevenly a human moves: relative speed variation").Range(0, 0.9);
  s.Double("tremor", 0.003, "hand tremor, standard deviation of the position").Range(0, 0.1).Unit("m");
  s.Int("person_frames", 30,
        "random mode: a new person (hand size, skin tone) every this many frames, so that a training set "
        "holds many hands; 0: one person until the next reset")
      .Range(0, 100000000);
  s.DoubleList("random_box", {0.05, -0.3, 0.05, 0.45, 0.3, 0.4},
               "random mode: fingertip box, x y z min then x y z max")
      .Size(6).Unit("m");
  s.DoubleList("marker", {},
               "a coloured thimble on the index fingertip, R G B in [0, 1] (empty: none): a glove "
               "marker that color_marker can find, for pre-labelling recordings")
      .Range(0, 1);
  return s;
}

HumanDemo::HumanDemo(const ComponentContext& ctx)
    : settings_(ReadViewParams(ctx.params())) {
  const Params& p = ctx.params();
  scene_ = nullptr;
  if (Robot* robot = ctx.ResolveOptional<Robot>("scene")) {
    scene_ = dynamic_cast<BulletArm*>(robot);
    if (scene_ == nullptr) throw Error("component '" + ctx.name() + "': parameter 'scene' must name a bullet_arm");
  }
  show_robot_ = p.GetBool("show_robot");
  mode_ = p.GetString("mode");
  const auto& w = p.GetDoubles("waypoints");
  if (w.size() < 6 || w.size() % 3 != 0) {
    throw Error("component '" + ctx.name() + "': parameter 'waypoints' needs x y z triples, at least two; got " + std::to_string(w.size()) + " numbers");
  }
  for (size_t i = 0; i < w.size(); i += 3) waypoints_.emplace_back(w[i], w[i + 1], w[i + 2]);
  arc_.assign(1, 0.0);
  for (size_t i = 1; i < waypoints_.size(); ++i) arc_.push_back(arc_.back() + (waypoints_[i] - waypoints_[i - 1]).norm());
  if (arc_.back() <= 0) throw Error("component '" + ctx.name() + "': the waypoints do not move");
  duration_s_ = p.GetDouble("duration");
  hold_s_ = p.GetDouble("hold");
  fps_ = p.GetDouble("fps");
  loop_ = p.GetBool("loop");
  jitter_ = p.GetDouble("timing_jitter");
  person_frames_ = p.GetInt("person_frames");
  tremor_ = p.GetDouble("tremor");
  const auto& b = p.GetDoubles("random_box");
  box_lo_ = Eigen::Vector3d(b[0], b[1], b[2]);
  box_hi_ = Eigen::Vector3d(b[3], b[4], b[5]);

  const auto& m = p.GetDoubles("marker");
  if (!m.empty() && m.size() != 3) {
    throw Error("component '" + ctx.name() + "': parameter 'marker' needs R G B (3 numbers) or nothing; got " +
                std::to_string(m.size()));
  }
  if (m.size() == 3) marker_colour_ = Eigen::Vector4f(float(m[0]), float(m[1]), float(m[2]), 1.0f);
  marker_.kind = Shape::Kind::kSphere;
  palm_.kind = Shape::Kind::kBox;
  finger_.kind = Shape::Kind::kCylinder;
  thumb_.kind = Shape::Kind::kCylinder;
  renderer_ = std::make_unique<Renderer>(settings_.view.width, settings_.view.height, settings_.samples);
  Reset(ctx.seed());
}

CameraInfo HumanDemo::Info() const { return {settings_.view.width, settings_.view.height, fps_, false}; }

// A person: hand size and skin tone (light to dark, with some shade variation).
void HumanDemo::DrawPerson() {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  scale_ = 0.85 + 0.3 * u(rng_);
  const Eigen::Vector3f light(0.96f, 0.80f, 0.69f), dark(0.45f, 0.30f, 0.20f);
  const float tone = float(u(rng_));
  Eigen::Vector3f skin = light + tone * (dark - light);
  skin *= float(0.92 + 0.16 * u(rng_));
  skin_ = Eigen::Vector4f(std::min(skin.x(), 1.0f), std::min(skin.y(), 1.0f), std::min(skin.z(), 1.0f), 1.0f);
}

void HumanDemo::Reset(uint64_t seed) {
  rng_.seed(seed);
  index_ = 0;
  DrawPerson();
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Uneven speed: a monotone time warp from random positive rates.
  const int knots = 16;
  std::vector<double> rate(knots);
  for (double& r : rate) r = 1.0 + jitter_ * (2.0 * u(rng_) - 1.0);
  warp_.assign(knots + 1, 0.0);
  for (int k = 0; k < knots; ++k) warp_[k + 1] = warp_[k] + rate[k];
  for (double& x : warp_) x /= warp_.back();
}

Eigen::Vector3d HumanDemo::PathPoint(double t) const {
  double phase = std::clamp(t / duration_s_, 0.0, 1.0);
  if (!warp_.empty()) {
    const double x = phase * (warp_.size() - 1);
    const size_t k = std::min<size_t>(static_cast<size_t>(x), warp_.size() - 2);
    phase = warp_[k] + (x - k) * (warp_[k + 1] - warp_[k]);
  }
  const double s = phase * arc_.back();
  size_t i = 1;
  while (i + 1 < arc_.size() && arc_[i] < s) ++i;
  const double a = (s - arc_[i - 1]) / std::max(1e-12, arc_[i] - arc_[i - 1]);
  return waypoints_[i - 1] + std::clamp(a, 0.0, 1.0) * (waypoints_[i] - waypoints_[i - 1]);
}

void HumanDemo::Pose(const Eigen::Vector3d& tip, double yaw) {
  // The hand hangs with its fingers down, palm towards the camera, tilted a little forward;
  // shapes are placed relative to the index fingertip.
  Eigen::Isometry3d frame = Eigen::Isometry3d::Identity();
  frame.translation() = tip;
  frame.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitY())).toRotationMatrix();
  const double k = scale_;
  const double finger_len = 0.07 * k, finger_r = 0.009 * k;
  palm_.size = Eigen::Vector3d(0.025 * k, 0.085 * k, 0.09 * k);
  finger_.size = Eigen::Vector3d(finger_r, finger_r, finger_len);
  thumb_.size = Eigen::Vector3d(finger_r * 1.1, finger_r * 1.1, 0.055 * k);
  hand_.clear();
  auto place = [&](const Shape& shape, const Eigen::Vector3d& centre, const Eigen::Matrix3d& rot) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = centre;
    t.linear() = rot;
    hand_.push_back({&shape, frame * t, skin_});
  };
  const Eigen::Matrix3d upright = Eigen::Matrix3d::Identity();
  // Index, middle, ring, little side by side along +y; the index tip at the origin, the middle
  // finger a little longer, the little finger shorter.
  const double spacing = 0.021 * k;
  const double drop[4] = {0.0, -0.006 * k, 0.0, 0.012 * k};
  for (int f = 0; f < 4; ++f) {
    place(finger_, Eigen::Vector3d(0, f * spacing, finger_len / 2 + drop[f]), upright);
  }
  // The palm above the fingers, centred over them; the thumb on the index side, angled out.
  place(palm_, Eigen::Vector3d(0, 1.5 * spacing, finger_len + palm_.size.z() / 2), upright);
  place(thumb_, Eigen::Vector3d(0.005 * k, -0.02 * k, finger_len + 0.015 * k),
        Eigen::AngleAxisd(-0.6, Eigen::Vector3d::UnitX()).toRotationMatrix());
  if (marker_colour_.w() > 0) {
    // The thimble: a sphere round the fingertip, a little wider than the finger.
    marker_.size = Eigen::Vector3d::Constant(finger_r * 1.5);
    place(marker_, Eigen::Vector3d(0, 0, finger_r * 0.5), upright);
    hand_.back().rgba = marker_colour_;
  }
}

Status HumanDemo::Grab(Frame& out) {
  const int64_t total = std::max<int64_t>(1, static_cast<int64_t>(std::lround((duration_s_ + hold_s_) * fps_)));
  if (mode_ == "scripted" && !loop_ && index_ > total) return Status::EndOfStream();
  const double t = (mode_ == "scripted" && loop_ ? index_ % (total + 1) : index_) / fps_;
  Eigen::Vector3d tip;
  double yaw = 0.0;
  std::normal_distribution<double> tremor(0.0, tremor_);
  if (mode_ == "random") {
    if (person_frames_ > 0 && index_ > 0 && index_ % person_frames_ == 0) DrawPerson();
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 3; ++i) tip[i] = box_lo_[i] + u(rng_) * (box_hi_[i] - box_lo_[i]);
    yaw = 0.5 * (2.0 * u(rng_) - 1.0);
  } else {
    tip = PathPoint(t);
    if (tremor_ > 0) tip += Eigen::Vector3d(tremor(rng_), tremor(rng_), tremor(rng_));
  }
  Pose(tip, yaw);
  visuals_.clear();
  if (scene_ != nullptr) {
    std::vector<Visual> scene;
    scene_->world().AppendVisuals(scene);
    // The robot's own links come first in AppendVisuals; keep them only if asked.
    size_t robot_visuals = 0;
    for (const LinkModel& l : scene_->world().model().links) robot_visuals += l.visuals.size();
    visuals_.insert(visuals_.end(), scene.begin() + (show_robot_ ? 0 : robot_visuals), scene.end());
  }
  visuals_.insert(visuals_.end(), hand_.begin(), hand_.end());
  renderer_->Render(visuals_, settings_.view, settings_.background, out.image);
  AddPixelNoise(out.image, settings_.noise, rng_, scratch_);
  out.index = index_;
  out.stamp_s = t;
  Label label;
  label.kind = LabelKind::kHand;
  label.visible = settings_.view.Project(tip, label.point);
  if (label.visible && renderer_->DepthAt(label.point, settings_.view) < settings_.view.DepthOf(tip) - 0.03) {
    label.visible = false;  // the fingertip is behind something (the hand's own parts are within 3 cm)
  }
  out.labels.assign(1, label);
  ++index_;
  return Status::Ok();
}

}  // namespace mimic::sim
