// Fuzzes the URDF-to-Bullet builder: urdfdom's parser, mimic's model checks, then a Bullet world
// built and stepped from whatever model came out. Bad models must be a mimic::Error.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <mimic/error.h>

#include "bullet_world.h"
#include "robot_model.h"

namespace fs = std::filesystem;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fs::path path = fs::temp_directory_path() / ("mimic_fuzz_" + std::to_string(::getpid()) + ".urdf");
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    auto model = std::make_shared<const mimic::sim::RobotModel>(mimic::sim::LoadUrdf(path, mimic::sim::PackagePaths{}));
    std::vector<double> q(model->joints.size(), 0.0);
    mimic::sim::WorldSpec spec;
    mimic::sim::BulletWorld world(model, spec, q);
    world.SetVelocityTargets(std::vector<double>(model->joints.size(), 0.1));
    for (int i = 0; i < 8; ++i) world.Step();
    for (size_t j = 0; j < model->joints.size(); ++j) (void)world.JointPosition(static_cast<int>(j));
  } catch (const mimic::Error&) {
  }
  return 0;
}
