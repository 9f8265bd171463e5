// mimic_test_shadow: offers a component name that mimic_test_good offers too.
#include <mimic/plugin.h>

namespace {
class OtherCamera : public mimic::Camera {
 public:
  explicit OtherCamera(const mimic::ComponentContext&) {}
  mimic::CameraInfo Info() const override { return {}; }
  void Reset(uint64_t) override {}
  mimic::Status Grab(mimic::Frame&) override { return mimic::Status::EndOfStream(); }
};
}  // namespace

MIMIC_PLUGIN("mimic_test_shadow", "0.0.1") {
  registrar.Add<OtherCamera>("test_camera", "the same name again", mimic::ParamSchema());
}
