#include "sim_camera.h"

namespace mimic::sim {

namespace {
// Surfaces nearer than the tool point by more than this hide it. The gripper's own body (up to
// ~7 cm from the tool point) does not: a gripper seen from behind is still where it is.
constexpr double kOcclusionMargin = 0.07;  // m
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
