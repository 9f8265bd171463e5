// Pipeline validation: one test per kind of error, each checking its message and where it
// points (line:column), plus a valid pipeline that round-trips through resolved.yaml.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "host/pipeline.h"
#include "host/registry.h"
#include "host/validate.h"

namespace mimic {
namespace {

using ::testing::HasSubstr;

const Registry& TestRegistry() {
  static const Registry* registry = [] {
    auto* r = new Registry();
    r->Scan({{MIMIC_TEST_GOOD_DIR, "test"}, {MIMIC_TEST_BROKEN_DIR, "test"}});
    return r;
  }();
  return *registry;
}

std::vector<Diagnostic> Check(const std::string& yaml, ValidatedPipeline* out = nullptr) {
  std::vector<Diagnostic> d;
  PipelineSpec spec = ParsePipelineText(yaml, "/configs/p.yaml", d);
  if (!d.empty()) return d;
  return Validate(spec, TestRegistry(), out);
}

// The one diagnostic expected, with its position.
void ExpectOne(const std::vector<Diagnostic>& d, int line, int column, const std::string& text) {
  ASSERT_EQ(d.size(), 1u) << (d.empty() ? "no error" : FormatDiagnostic(d[0]) + " ...");
  EXPECT_EQ(d[0].file, "/configs/p.yaml");
  EXPECT_EQ(d[0].mark.line, line) << FormatDiagnostic(d[0]);
  EXPECT_EQ(d[0].mark.column, column) << FormatDiagnostic(d[0]);
  EXPECT_THAT(d[0].message, HasSubstr(text));
}

const char* kValid = R"(name: demo
seed: 3
components:
  cam:
    interface: camera
    plugin: test_camera
    params: {frames: 10, gain: 0.5}
  est:
    interface: estimator
    plugin: brightest_cell
stages:
  - stage: preview
    params: {camera: cam, estimator: est, frames: 5}
)";

TEST(Pipeline, ValidPipelineResolvesWithDefaults) {
  ValidatedPipeline p;
  auto d = Check(kValid, &p);
  ASSERT_TRUE(d.empty()) << FormatDiagnostic(d[0]);
  ASSERT_EQ(p.components.size(), 2u);
  EXPECT_EQ(p.components[0].params.GetInt("frames"), 10);
  EXPECT_EQ(p.components[0].params.GetInt("size"), 40);  // default filled in
  EXPECT_EQ(p.stages[0].params.GetInt("frames"), 5);
  EXPECT_EQ(p.stages[0].params.GetBool("save_frames"), true);
  EXPECT_EQ(p.spec.name, "demo");
  EXPECT_EQ(p.spec.seed, 3u);
}

TEST(Pipeline, ResolvedYamlRoundTrips) {
  ValidatedPipeline p;
  ASSERT_TRUE(Check(kValid, &p).empty());
  const std::string resolved = ResolvedYaml(p);
  ValidatedPipeline again;
  auto d = Check(resolved, &again);
  ASSERT_TRUE(d.empty()) << FormatDiagnostic(d[0]) << "\n" << resolved;
  EXPECT_EQ(ResolvedYaml(again), resolved);
  ASSERT_EQ(again.components.size(), p.components.size());
  for (size_t i = 0; i < p.components.size(); ++i) {
    EXPECT_EQ(again.components[i].params.values(), p.components[i].params.values());
  }
}

// Lists of paths and maps: relative paths are the pipeline folder's (/configs), a map of numbers
// may also be given as a list, and every value is checked against the range.
TEST(Pipeline, PathListsAndMapsAreResolvedCheckedAndRoundTrip) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("gain: 0.5}"), 10,
               "gain: 0.5, dirs: [a/b, /abs], levels: {elbow: 1.5, wrist: -2}, places: {drake: ../share}}");
  ValidatedPipeline p;
  auto d = Check(yaml, &p);
  ASSERT_TRUE(d.empty()) << FormatDiagnostic(d[0]);
  const Params& params = p.components[0].params;
  const std::vector<std::filesystem::path> dirs = params.GetPaths("dirs");
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_EQ(dirs[0], "/configs/a/b");
  EXPECT_EQ(dirs[1], "/abs");
  EXPECT_FALSE(params.IsList("levels"));
  EXPECT_EQ(params.GetDoubleMap("levels"), (DoubleMap{{"elbow", 1.5}, {"wrist", -2.0}}));
  EXPECT_EQ(params.GetPathMap("places"), (StringMap{{"drake", "/share"}}));
  const std::string resolved = ResolvedYaml(p);
  ValidatedPipeline again;
  d = Check(resolved, &again);
  ASSERT_TRUE(d.empty()) << FormatDiagnostic(d[0]) << "\n" << resolved;
  EXPECT_EQ(again.components[0].params.values(), params.values());

  std::string as_list = kValid;
  as_list.replace(as_list.find("gain: 0.5}"), 10, "gain: 0.5, levels: [1, 2.5]}");
  ASSERT_TRUE(Check(as_list, &p).empty());
  EXPECT_TRUE(p.components[0].params.IsList("levels"));
  EXPECT_EQ(p.components[0].params.GetDoubles("levels"), (std::vector<double>{1.0, 2.5}));
}

TEST(Pipeline, BadMapsNameTheKeyAndTheValue) {
  const auto with = [](const std::string& extra) {
    std::string yaml = kValid;
    yaml.replace(yaml.find("gain: 0.5}"), 10, "gain: 0.5, " + extra + "}");
    return Check(yaml);
  };
  ExpectOne(with("levels: {elbow: high}"), 7, 45,
            "parameter 'levels' (map of double) must be a map {name: number}, but 'elbow' is 'high'");
  ExpectOne(with("levels: {elbow: 9}"), 7, 45, "parameter 'levels' (map of double) 'elbow' must be <= 5, got 9");
  ExpectOne(with("levels: 3"), 7, 45, "must be a map {name: number} or a list of numbers, got '3'");
  ExpectOne(with("levels: [1, x]"), 7, 45, "element 1 is 'x'");
  ExpectOne(with("places: [a]"), 7, 45, "parameter 'places' (map of path) must be a map {name: path}, got a list");
  ExpectOne(with("dirs: {a: b}"), 7, 43, "parameter 'dirs' (list of path) must be a list of paths, got a map");
}

TEST(Pipeline, YamlSyntaxError) {
  ExpectOne(Check("components:\n  cam: [1, 2\n"), 3, 1, "YAML syntax");
}

TEST(Pipeline, UnknownTopLevelKey) {
  ExpectOne(Check(std::string(kValid) + "stagse: []\n"), 14, 1,
            "unknown key 'stagse' in the pipeline (did you mean 'stages'?)");
}

TEST(Pipeline, UnknownPluginListsThePathsSearchedAndSuggests) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("test_camera"), 11, "test_camrea");
  auto d = Check(yaml);
  ExpectOne(d, 6, 13, "unknown plugin 'test_camrea' (did you mean 'test_camera'?)");
  const std::string notes = ::testing::PrintToString(d[0].notes);
  EXPECT_THAT(notes, HasSubstr(MIMIC_TEST_GOOD_DIR));
  EXPECT_THAT(notes, HasSubstr("not loaded:"));  // broken libraries are named too
}

TEST(Pipeline, WrongInterface) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("interface: camera"), 17, "interface: robot");
  ExpectOne(Check(yaml), 6, 13,
            "plugin 'test_camera' is a camera, but the component is declared as a robot");
}

TEST(Pipeline, UnknownInterfaceWord) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("interface: camera"), 17, "interface: camra");
  ExpectOne(Check(yaml), 5, 16, "unknown interface 'camra' (did you mean 'camera'?)");
}

TEST(Pipeline, UnknownParameterKey) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("gain:"), 5, "gian:");
  ExpectOne(Check(yaml), 7, 26, "unknown parameter 'gian' (did you mean 'gain'?)");
}

TEST(Pipeline, WrongType) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("frames: 10"), 10, "frames: ten");
  ExpectOne(Check(yaml), 7, 22, "parameter 'frames' (int) must be an integer, got 'ten'");
}

TEST(Pipeline, OutOfRange) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("gain: 0.5"), 9, "gain: 2.5");
  ExpectOne(Check(yaml), 7, 32, "parameter 'gain' (double, 1) must be <= 2, got 2.5");
}

TEST(Pipeline, MissingRequiredParameter) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("camera: cam, "), 13, "");
  ExpectOne(Check(yaml), 13, 13, "stage 'preview': missing required parameter 'camera'");
}

TEST(Pipeline, DanglingReference) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("camera: cam,"), 12, "camera: cma,");
  ExpectOne(Check(yaml), 13, 22,
            "names component 'cma', which is not declared (did you mean 'cam'?)");
}

TEST(Pipeline, ReferenceToTheWrongInterface) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("camera: cam,"), 12, "camera: est,");
  ExpectOne(Check(yaml), 13, 22, "needs a camera, but 'est' is an estimator");
}

TEST(Pipeline, ReferenceCycle) {
  const char* yaml = R"(components:
  a:
    interface: estimator
    plugin: needs_camera
    params: {source: cam, other: b}
  b:
    interface: estimator
    plugin: needs_camera
    params: {source: cam, other: a}
  cam:
    interface: camera
    plugin: test_camera
stages:
  - stage: preview
    params: {camera: cam}
)";
  auto d = Check(yaml);
  ExpectOne(d, 2, 3, "components form a cycle: a -> b -> a");
}

TEST(Pipeline, DependenciesAreBuiltFirst) {
  const char* yaml = R"(components:
  est:
    interface: estimator
    plugin: needs_camera
    params: {source: cam}
  cam:
    interface: camera
    plugin: test_camera
stages:
  - stage: preview
    params: {camera: cam, estimator: est}
)";
  ValidatedPipeline p;
  auto d = Check(yaml, &p);
  ASSERT_TRUE(d.empty()) << FormatDiagnostic(d[0]);
  ASSERT_EQ(p.components.size(), 2u);
  EXPECT_EQ(p.components[0].name, "cam");
  EXPECT_EQ(p.components[1].name, "est");
}

TEST(Pipeline, UnknownStage) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("stage: preview"), 14, "stage: preveiw");
  ExpectOne(Check(yaml), 12, 12, "unknown stage 'preveiw' (did you mean 'preview'?)");
}

TEST(Pipeline, StageNamingAMissingComponent) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("estimator: est,"), 15, "estimator: nope,");
  ExpectOne(Check(yaml), 13, 38, "names component 'nope', which is not declared");
}

TEST(Pipeline, MissingPluginKey) {
  ExpectOne(Check("components:\n  cam:\n    interface: camera\nstages: []\n"), 2, 3,
            "component 'cam' has no 'plugin'");
}

TEST(Pipeline, AllErrorsAreReportedAtOnce) {
  std::string yaml = kValid;
  yaml.replace(yaml.find("gain: 0.5"), 9, "gain: 9.0");
  yaml.replace(yaml.find("brightest_cell"), 14, "brightest_cel");
  yaml.replace(yaml.find("frames: 5"), 9, "frame: 5");
  auto d = Check(yaml);
  EXPECT_EQ(d.size(), 3u);
}

TEST(Pipeline, DiagnosticFormatIsFileLineColumn) {
  Diagnostic d{"/a/p.yaml", {3, 7}, "bad", {"note one"}};
  EXPECT_EQ(FormatDiagnostic(d), "/a/p.yaml:3:7: error: bad\n    note one");
}

TEST(Pipeline, ShippedConfigsAreValid) {
  Registry r;
  r.Scan({{MIMIC_BUILTIN_PLUGIN_DIR, "built-in"}});
  for (const char* name : {"preview.yaml", "sim_preview.yaml", "estimator.yaml", "push_button.yaml"}) {
    std::vector<Diagnostic> d;
    PipelineSpec spec =
        ParsePipelineFile(std::string(MIMIC_SOURCE_DIR) + "/configs/" + name, d);
    if (d.empty()) d = Validate(spec, r, nullptr);
    EXPECT_TRUE(d.empty()) << name << ": " << FormatDiagnostic(d[0]);
  }
}

}  // namespace
}  // namespace mimic
