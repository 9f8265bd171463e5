#include "sim_camera.h"

namespace mimic::sim {

namespace {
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
  out.stamp_s = arm_.State().stamp_s;
  Label label;
  label.kind = LabelKind::kRobot;
  label.visible = settings_.view.Project(arm_.EndEffectorPosition(), label.point);
  out.labels.assign(1, label);
  return Status::Ok();
}

}  // namespace mimic::sim
