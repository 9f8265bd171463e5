// mimic: the host. Loads the plugins a pipeline names, validates it, runs its stages.
#include <csignal>
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <mimic/files.h>
#include <mimic/stop.h>
#include <nlohmann/json.hpp>
#include <mimic/version.h>
#include <spdlog/spdlog.h>

#include "describe.h"
#include "pipeline.h"
#include "registry.h"
#include "runner.h"
#include "text.h"
#include "validate.h"

namespace {

namespace fs = std::filesystem;
using namespace mimic;

volatile std::sig_atomic_t g_signal = 0;

void OnSignal(int signal) {
  g_signal = signal;
  RequestStop();
  // A second Ctrl-C ends the process at once.
  std::signal(signal, SIG_DFL);
}

struct Globals {
  std::vector<fs::path> plugin_paths;
  bool verbose = false;
  bool quiet = false;
};

Registry ScanFor(const Globals& g, const std::vector<fs::path>& pipeline_dirs, bool load_all = false) {
  Registry registry;
  registry.Scan(PluginSearchPath(g.plugin_paths, pipeline_dirs), DefaultRegistryCache());
  if (load_all) registry.LoadAll();
  for (const BrokenPlugin& b : registry.broken()) {
    spdlog::debug("plugin not loaded: {}: {}", b.path.string(), b.reason);
  }
  for (const ShadowedComponent& s : registry.shadowed()) {
    spdlog::warn("component '{}' of {} is shadowed by the one in {}", s.name, s.ignored.string(),
                 s.used.string());
  }
  return registry;
}

// Parses and validates `file`; prints every error. True if valid.
bool Load(const Globals& g, const fs::path& file, Registry& registry, ValidatedPipeline& out) {
  std::vector<Diagnostic> diagnostics;
  PipelineSpec spec = ParsePipelineFile(file, diagnostics);
  registry = ScanFor(g, spec.plugin_path);
  if (diagnostics.empty()) diagnostics = Validate(spec, registry, &out);
  for (const Diagnostic& d : diagnostics) std::cerr << FormatDiagnostic(d) << "\n";
  if (!diagnostics.empty()) {
    std::cerr << file.string() << ": " << diagnostics.size() << " error"
              << (diagnostics.size() == 1 ? "" : "s") << "\n";
  }
  return diagnostics.empty();
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_pattern("[%H:%M:%S] [%^%l%$] %v");
  CLI::App app{"mimic: a robot arm learns to imitate a human hand seen by one camera.\n"
               "Compose a pipeline in YAML, then `mimic check` and `mimic run` it."};
  app.set_version_flag("--version", std::string("mimic ") + MIMIC_VERSION_STRING);
  app.require_subcommand(1);
  app.fallthrough();  // global options may follow the verb: `mimic plugins --plugin-path D`
  Globals g;
  app.add_option("--plugin-path", g.plugin_paths,
                 "a folder of plugins searched before all others (repeatable)")
      ->type_name("DIR")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_flag("-v,--verbose", g.verbose, "debug messages");
  app.add_flag("-q,--quiet", g.quiet, "warnings and errors only");

  // run
  fs::path run_file;
  RunOptions run_options;
  std::optional<uint64_t> seed;
  CLI::App* run = app.add_subcommand("run", "validate a pipeline, then run its stages");
  fs::path resume_dir;
  run->add_option("pipeline", run_file, "the pipeline YAML (with --resume: optional)");
  run->add_option("--resume", resume_dir,
                  "continue the run in this folder: finished stages are skipped, the interrupted "
                  "one picks up its checkpoint");
  run->add_option("--runs", run_options.runs_root, "where new run folders go")
      ->capture_default_str();
  run->add_option("--run-dir", run_options.run_dir, "write into exactly this folder");
  run->add_option("--seed", seed, "override the pipeline's seed");

  // check
  std::vector<fs::path> check_files;
  bool check_build = false;
  CLI::App* check = app.add_subcommand(
      "check", "validate pipelines without running anything; report every error");
  check->add_option("pipelines", check_files, "pipeline YAML files")->required();
  check->add_flag("--build", check_build, "also build every component (loads models, opens devices)");

  // plugins
  bool plugins_json = false;
  fs::path plugins_pipeline;
  CLI::App* plugins = app.add_subcommand("plugins", "list every plugin found, in search order");
  plugins->add_flag("--json", plugins_json, "machine-readable output");
  plugins->add_option("--pipeline", plugins_pipeline, "also search this pipeline's plugin_path");

  // inspect
  std::string inspect_name;
  bool inspect_json = false;
  CLI::App* inspect = app.add_subcommand(
      "inspect", "describe a component kind or a stage and its parameters");
  inspect->add_option("name", inspect_name, "e.g. bullet_arm, preview")->required();
  inspect->add_flag("--json", inspect_json, "machine-readable output");

  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(g.verbose ? spdlog::level::debug
                              : g.quiet ? spdlog::level::warn : spdlog::level::info);

  try {
    if (*run) {
      std::signal(SIGINT, OnSignal);
      std::signal(SIGTERM, OnSignal);
      if (!resume_dir.empty()) {
        run_options.resume = true;
        run_options.run_dir = resume_dir;
        if (run_file.empty()) {
          // The pipeline file the run was started from (relative paths in it stay valid).
          try {
            const auto j = nlohmann::json::parse(ReadFile(resume_dir / "summary.json"));
            run_file = j.at("pipeline_file").get<std::string>();
          } catch (const std::exception& e) {
            std::cerr << (resume_dir / "summary.json").string()
                      << ": error: cannot tell which pipeline this run used: " << e.what() << "\n";
            return kExitInvalid;
          }
        }
      }
      if (run_file.empty()) {
        std::cerr << "error: mimic run needs a pipeline file (or --resume RUN_FOLDER)\n";
        return kExitInvalid;
      }
      Registry registry;
      ValidatedPipeline pipeline;
      if (!Load(g, run_file, registry, pipeline)) return kExitInvalid;
      if (seed) {
        pipeline.spec.seed = *seed;
        for (ResolvedComponent& c : pipeline.components) c.seed = DeriveSeed(*seed, c.name);
        for (ResolvedStage& s : pipeline.stages) s.seed = DeriveSeed(*seed, "stage:" + s.name);
      }
      const int status = RunPipeline(pipeline, run_options);
      if (g_signal != 0) spdlog::warn("stopped by signal {}", static_cast<int>(g_signal));
      return status;
    }
    if (*check) {
      bool all_ok = true;
      for (const fs::path& f : check_files) {
        Registry registry;
        ValidatedPipeline pipeline;
        if (!Load(g, f, registry, pipeline)) {
          all_ok = false;
          continue;
        }
        if (check_build) {
          try {
            ComponentSet components;
            BuildComponents(pipeline, components);
          } catch (const std::exception& e) {
            std::cerr << f.string() << ": error: " << e.what() << "\n";
            all_ok = false;
            continue;
          }
        }
        std::cout << f.string() << ": ok (" << pipeline.components.size() << " components, "
                  << pipeline.stages.size() << " stages" << (check_build ? ", built" : "")
                  << ")\n";
      }
      return all_ok ? kExitOk : kExitInvalid;
    }
    if (*plugins) {
      std::vector<fs::path> extra;
      if (!plugins_pipeline.empty()) {
        std::vector<Diagnostic> ignored;
        extra = ParsePipelineFile(plugins_pipeline, ignored).plugin_path;
      }
      Registry registry = ScanFor(g, extra, /*load_all=*/true);
      if (plugins_json) {
        std::cout << PluginsJson(registry).dump(2) << "\n";
      } else {
        std::cout << DescribePlugins(registry);
      }
      return kExitOk;
    }
    if (*inspect) {
      Registry registry = ScanFor(g, {});
      std::string text;
      if (DescribeComponentOrStage(registry, inspect_name, inspect_json, text)) {
        std::cout << text;
        return kExitOk;
      }
      std::vector<std::string> names = registry.ComponentNames();
      for (const std::string& s : StageNames()) names.push_back(s);
      std::cerr << "error: no component kind or stage named '" << inspect_name << "'"
                << DidYouMean(inspect_name, names) << "\n    available: " << JoinNames(names)
                << "\n";
      return kExitInvalid;
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return kExitFailed;
  }
  return kExitOk;
}
