// Test helper: a pipeline from YAML text, validated against a registry and run into DIR/run.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <mimic/files.h>
#include <nlohmann/json.hpp>

#include "host/pipeline.h"
#include "host/registry.h"
#include "host/runner.h"
#include "host/validate.h"

namespace mimic::test {

// An empty folder in the temporary directory named after the running test ("PREFIX_TestName").
inline std::filesystem::path FreshTestDir(const std::string& prefix) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      (prefix + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
       std::to_string(::getpid()));  // two suites at once (Release and ASan) never share one
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// Writes `yaml` to dir/p.yaml and validates it into `out`; the diagnostics (empty: valid).
inline std::vector<Diagnostic> ValidateYaml(const std::filesystem::path& dir, const std::string& yaml,
                                            const Registry& registry, ValidatedPipeline& out) {
  std::ofstream(dir / "p.yaml") << yaml;
  std::vector<Diagnostic> d;
  PipelineSpec spec = ParsePipelineFile(dir / "p.yaml", d);
  if (d.empty()) d = Validate(spec, registry, &out);
  return d;
}

// Validates `yaml` and builds its components (only those of `only` and what they need, if
// given) into `components`; throws mimic::Error with the first diagnostic or the build error.
inline void BuildYaml(const std::filesystem::path& dir, const std::string& yaml, const Registry& registry,
                      ValidatedPipeline& pipeline, ComponentSet& components,
                      const std::vector<std::string>& only = {}) {
  const std::vector<Diagnostic> d = ValidateYaml(dir, yaml, registry, pipeline);
  if (!d.empty()) throw Error(FormatDiagnostic(d[0]));
  if (only.empty()) {
    BuildComponents(pipeline, components);
  } else {
    BuildComponents(pipeline, components, only);
  }
}

// Writes `yaml` to dir/p.yaml, validates it (a test failure names the first error) and runs it
// into dir/run; returns the exit status.
inline int RunYaml(const std::filesystem::path& dir, const std::string& yaml, const Registry& registry,
                   bool resume = false) {
  ValidatedPipeline p;
  const std::vector<Diagnostic> d = ValidateYaml(dir, yaml, registry, p);
  EXPECT_TRUE(d.empty()) << FormatDiagnostic(d[0]);
  if (!d.empty()) return kExitInvalid;
  RunOptions o;
  o.run_dir = dir / "run";
  o.resume = resume;
  // A new run needs a folder of its own (RunFolder refuses one that holds a run).
  if (!resume) std::filesystem::remove_all(o.run_dir);
  return RunPipeline(p, o);
}

inline nlohmann::json RunSummary(const std::filesystem::path& dir) {
  return nlohmann::json::parse(ReadFile(dir / "run/summary.json"));
}

// A fixture for tests that build components from YAML: a fresh folder per test (PREFIX_TestName)
// and a registry scanned in `plugin_dir`.
class ComponentsTest : public ::testing::Test {
 protected:
  ComponentsTest(std::string prefix, std::filesystem::path plugin_dir)
      : prefix_(std::move(prefix)), plugin_dir_(std::move(plugin_dir)) {}
  void SetUp() override {
    dir_ = FreshTestDir(prefix_);
    registry_.Scan({{plugin_dir_, "built-in"}});
  }
  void TearDown() override {
    components_.reset();
    std::filesystem::remove_all(dir_);
  }
  // Builds the components `components_yaml` declares (the lines under `components:`), as a whole
  // pipeline whose one stage, never run, previews `camera`; `only`: just those and what they need.
  void Build(const std::string& components_yaml, const std::string& camera = "cam",
             const std::vector<std::string>& only = {}) {
    components_ = std::make_unique<ComponentSet>();
    BuildYaml(dir_, "name: t\ncomponents:\n" + components_yaml + "stages:\n  - stage: preview\n    params: {camera: " +
                        camera + "}\n",
              registry_, pipeline_, *components_, only);
  }
  std::string BuildError(const std::string& components_yaml) {
    return ErrorOf([&] { Build(components_yaml); });
  }
  // What `f` throws, or "" if it does not.
  template <class F>
  static std::string ErrorOf(F f) {
    try {
      f();
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
  template <class T>
  T& Get(const std::string& name) {
    return components_->Get<T>(name);
  }

  std::filesystem::path dir_;
  Registry registry_;
  ValidatedPipeline pipeline_;
  std::unique_ptr<ComponentSet> components_;

 private:
  std::string prefix_;
  std::filesystem::path plugin_dir_;
};

}  // namespace mimic::test
