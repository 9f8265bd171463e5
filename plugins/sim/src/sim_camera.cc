#include "sim_camera.h"

#include <cstdio>

#include <spdlog/spdlog.h>

namespace mimic::sim {

namespace {
// Surfaces nearer than the tool point by more than this hide it. The gripper's own body (up to
// ~7 cm from the tool point) does not: a gripper seen from behind is still where it is.
constexpr double kOcclusionMargin = 0.07;  // m
std::string Vec(const Eigen::Vector3d& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "[%.2f, %.2f, %.2f]", v.x(), v.y(), v.z());
  return buf;
}

// The default view is the default arm's: a camera that does not see the end effector where the
// arm starts says so at once (collect would find it "almost never in view" after minutes), with
// an eye and a target that frame the arm's links from the same direction.
void WarnIfToolOutOfView(const ComponentContext& ctx, const BulletArm& arm, const View& view) {
  const Eigen::Vector3d tool = arm.EndEffectorPosition();
  ImagePoint seen;
  if (view.Project(tool, seen)) return;
  const bool in_front = view.DepthOf(tool) > 0;
  Eigen::AlignedBox3d box(tool, tool);
  for (size_t l = 0; l < arm.model().links.size(); ++l) box.extend(arm.world().LinkPose(static_cast<int>(l)).translation());
  const Eigen::Vector3d target = box.center();
  const double radius = std::max(0.05, 0.5 * box.diagonal().norm());
  Eigen::Vector3d from = view.eye - view.target;
  from = from.norm() > 1e-9 ? from.normalized() : Eigen::Vector3d(0.86, 0.0, 0.51);
  const double half_y = view.fov_y_deg * M_PI / 360.0;
  const double half = std::min(half_y, std::atan(std::tan(half_y) * view.width / view.height));
  const Eigen::Vector3d eye = target + from * (1.15 * radius / std::sin(half));
  char where[96];
  std::snprintf(where, sizeof where, in_front ? "outside the image, at (u, v) = (%.2f, %.2f)" : "behind the camera",
                seen.u, seen.v);
  const bool defaults = (view.eye - View().eye).norm() < 1e-9 && (view.target - View().target).norm() < 1e-9;
  spdlog::warn("camera '{}': the end effector of '{}' (link '{}', at {} m) is {} where the arm starts{}. To frame "
               "this arm give eye: {}, target: {} (its links fit the view from there)", ctx.name(),
               ctx.params().GetString("scene"), arm.Info().end_effector, Vec(tool), where,
               defaults ? ": 'eye' and 'target' are the default arm's" : "", Vec(eye), Vec(target));
}

BulletArm& ResolveArm(const ComponentContext& ctx) {
  Robot& robot = ctx.Resolve<Robot>("scene");
  auto* arm = dynamic_cast<BulletArm*>(&robot);
  if (arm == nullptr) {
    throw Error("component '" + ctx.name() + "': parameter 'scene' must name a bullet_arm (got '" +
                ctx.params().GetString("scene") + "')");
  }
  return *arm;
}
}  // namespace

ParamSchema SimCamera::Schema() {
  ParamSchema s;
  s.Component("scene", Interface::kRobot, "the bullet_arm whose world is rendered");
  AddViewParams(s);
  return s;
}

SimCamera::SimCamera(const ComponentContext& ctx)
    : arm_(ResolveArm(ctx)), settings_(ReadViewParams(ctx.params())) {
  renderer_ = std::make_unique<Renderer>(settings_.view.width, settings_.view.height,
                                         settings_.samples);
  WarnIfToolOutOfView(ctx, arm_, settings_.view);
  Reset(ctx.seed());
}

CameraInfo SimCamera::Info() const {
  return {settings_.view.width, settings_.view.height, 1.0 / arm_.Info().control_period_s, false};
}

void SimCamera::Reset(uint64_t seed) {
  rng_.seed(seed);
  index_ = 0;
}

Status SimCamera::Grab(Frame& out) {
  visuals_.clear();
  arm_.world().AppendVisuals(visuals_);
  renderer_->Render(visuals_, settings_.view, settings_.background, out.image);
  AddPixelNoise(out.image, settings_.noise, rng_, scratch_);
  out.index = index_++;
  out.stamp_s = arm_.elapsed_s();
  Label label;
  label.kind = LabelKind::kRobot;
  const Eigen::Vector3d tool = arm_.EndEffectorPosition();
  label.visible = settings_.view.Project(tool, label.point);
  // Hidden behind the arm (or anything else) counts as out of view.
  if (label.visible && renderer_->DepthAt(label.point, settings_.view) < settings_.view.DepthOf(tool) - kOcclusionMargin) {
    label.visible = false;
  }
  out.labels.assign(1, label);
  return Status::Ok();
}

}  // namespace mimic::sim
