// The components the loop benchmarks run (bench_loop, bench_streams): the arm, its camera, the
// imitation CNN, DDPG's 128-128 networks, the heuristic and the imitate task, loaded and built by
// the host's own code from a pipeline as `mimic run` does, and a straight 150-step demonstration.
#pragma once

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <mimic/demonstration.h>
#include <mimic/error.h>

#include "host/pipeline.h"
#include "host/registry.h"
#include "host/runner.h"
#include "host/validate.h"
#include "workflow/stages.h"

namespace mimic::bench {

struct World {
  Registry registry;
  ValidatedPipeline pipeline;
  ComponentSet components;
  Demonstration demo;
};

// `arm_params`: bullet_arm's parameters after its urdf, e.g. "initial: [0.0, 0.5, 1.2, 0.0, 0.9, 0.0]";
// `cnn_params`: imitation_cnn's, e.g. "grid: 5, inference: bf16".
inline std::unique_ptr<World> MakeWorld(const std::string& name, const std::string& arm_params,
                                        const std::string& cnn_params = "grid: 5") {
  auto w = std::make_unique<World>();
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("mimic_" + name);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "p.yaml") << "name: " << name << "\nseed: 1\ncomponents:\n"
                                   "  arm: {interface: robot, plugin: bullet_arm, params: {urdf: "
                                << MIMIC_SOURCE_DIR << "/configs/urdf/mimic_arm.urdf, " << arm_params << "}}\n"
                                   "  camera: {interface: camera, plugin: sim_camera, params: {scene: arm, noise: 3.0}}\n"
                                   "  cnn: {interface: estimator, plugin: imitation_cnn, params: {"
                                << cnn_params << "}}\n"
                                   "  ddpg: {interface: policy, plugin: ddpg, params: {actor_hidden: [128, 128], "
                                   "critic_hidden: [128, 128], batch: 128, warmup: 200}}\n"
                                   "  heuristic: {interface: explorer, plugin: heuristic}\n"
                                   "  imitate: {interface: task, plugin: imitate}\n"
                                   "stages:\n  - stage: preview\n    params: {camera: camera}\n";
  std::vector<Diagnostic> d;
  PipelineSpec spec = ParsePipelineFile(dir / "p.yaml", d);
  RegisterWorkflowStages();
  w->registry.Scan({{MIMIC_PLUGIN_DIR, "built-in"}});
  if (d.empty()) d = Validate(spec, w->registry, &w->pipeline);
  if (!d.empty()) throw Error(FormatDiagnostic(d[0]));
  BuildComponents(w->pipeline, w->components);
  w->demo.grid = 5;
  for (int t = 0; t <= 150; ++t) {
    w->demo.stamp_s.push_back(t / 30.0);
    w->demo.estimate.push_back({0.3 + 0.4 * t / 150.0, 0.6});
    w->demo.confidence.push_back(1.0);
  }
  return w;
}

}  // namespace mimic::bench
