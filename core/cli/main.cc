// mimic: the host. Loads the plugins a pipeline names, validates it, runs its stages.
#include <pthread.h>
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <csignal>
#include <limits>
#include <optional>
#include <cstdio>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>
#include <mimic/files.h>
#include <mimic/progress.h>
#include <mimic/stop.h>
#include <nlohmann/json.hpp>
#include <mimic/version.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <mimic/camera.h>
#include <mimic/position_estimator.h>

#include "cli/command_line.h"
#include "host/describe.h"
#include "workflow/labeling.h"
#include "workflow/recording.h"
#include "workflow/stages.h"
#include "host/pipeline.h"
#include "host/registry.h"
#include "host/job.h"
#include "host/run_folder.h"
#include "host/runner.h"
#include "host/text.h"
#include "host/validate.h"
#include "export/lerobot_export.h"
#include "streams/run_streams.h"

namespace {

namespace fs = std::filesystem;
using namespace mimic;

volatile std::sig_atomic_t g_signal = 0;
// Set once the process reaches code that polls StopRequested() (stages, recording, labelling):
// before that (start-up, parsing, `check`, `plugins`), a signal ends the process at once.
volatile std::sig_atomic_t g_cooperative = 0;

// A stop request from SIGINT or SIGTERM; the second ends the process at once (as the signal's
// default action would: killed by it).
void TakeSignal(int signal) {
  const bool again = g_signal != 0;
  g_signal = signal;
  RequestStop();
  if (!g_cooperative) ::_exit(kExitStopped);
  if (!again) return;
  std::signal(signal, SIG_DFL);
  sigset_t one;
  sigemptyset(&one);
  sigaddset(&one, signal);
  pthread_sigmask(SIG_UNBLOCK, &one, nullptr);
  ::raise(signal);
  ::_exit(128 + signal);
}
void OnSignal(int signal) { TakeSignal(signal); }  // async-signal-safe: a flag, an atomic, _exit

sigset_t StopSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

// SIGINT and SIGTERM reach no thread that computes: they are blocked in the thread that starts
// here (main's, before any other exists: every thread mimic, oneDNN and OpenMP start inherits
// the mask), and one thread of their own takes them (sigwait). oneDNN 2.6's AVX-512 sgemm
// (jit_avx512_common_gemm_f32, what every DDPG update and the CNN's fully connected layers run)
// points rsp into the heap while it runs, so a signal delivered to a thread inside it writes its
// frame there: the heap was corrupted, and Ctrl-C during train_policy aborted one run in three
// ("corrupted size vs. prev_size", "free(): invalid pointer"; uxlfoundation/oneDNN#4845, fixed in
// oneDNN 3.11, Debian 12 ships 2.6.3). The handler stays installed for a thread started before
// this ran (a library's own), which never runs that kernel.
// Signals are honoured from the first instruction of main (and before: this also runs as a
// static constructor, once the libraries' own have run).
[[gnu::constructor]] void InstallSignalHandlers() {
  static bool installed = false;
  if (installed) return;
  installed = true;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // A video encoder (ffmpeg) that dies must fail its writer, not kill mimic.
  std::signal(SIGPIPE, SIG_IGN);
  const sigset_t set = StopSignals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread([set] {
    for (;;) {
      int signal = 0;
      if (sigwait(&set, &signal) == 0) TakeSignal(signal);
    }
  }).detach();
}

Registry ScanFor(const Globals& g, const std::vector<fs::path>& pipeline_dirs, bool load_all = false) {
  const std::vector<SearchDir> search = PluginSearchPath(g.plugin_paths, pipeline_dirs);
  for (const SearchDir& d : search) {
    if (d.origin == "built-in") continue;  // absent in a build without plugins: nothing to say
    std::error_code ec;
    const fs::file_status st = fs::status(d.dir, ec);
    if (!fs::exists(st)) {
      spdlog::warn("{} {}: does not exist", d.origin, d.dir.string());
    } else if (!fs::is_directory(st)) {
      spdlog::warn("{} {}: is not a folder (it names a folder of plugins, not a library)", d.origin, d.dir.string());
    }
  }
  Registry registry;
  registry.Scan(search, DefaultRegistryCache());
  if (!registry.cache_problem().empty()) {
    if (registry.cache_problem_is_warning()) {
      spdlog::warn("{}", registry.cache_problem());
    } else {
      spdlog::debug("{}", registry.cache_problem());
    }
  }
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

// The components of `pipeline` of one interface, for "which camera?" messages.
std::vector<std::string> ComponentsOf(const ValidatedPipeline& pipeline, Interface interface) {
  std::vector<std::string> names;
  for (const ResolvedComponent& c : pipeline.components) {
    if (c.kind.info->interface == interface) names.push_back(c.name);
  }
  return names;
}

// A mistake on the command line or in the pipeline: exit status kExitInvalid.
struct UsageError : Error {
  using Error::Error;
};

// `name`, or the pipeline's only component of `interface` when name is empty.
std::string PickComponent(const ValidatedPipeline& pipeline, Interface interface, const std::string& name,
                          const std::string& option, const fs::path& file) {
  const std::vector<std::string> names = ComponentsOf(pipeline, interface);
  if (!name.empty()) {
    if (std::find(names.begin(), names.end(), name) != names.end()) return name;
    throw UsageError(file.string() + ": no " + ToString(interface) + " component named '" + name + "'" +
                DidYouMean(name, names) + " (" + option + "; the pipeline has: " + JoinNames(names) + ")");
  }
  if (names.size() == 1) return names.front();
  throw UsageError(file.string() + ": " + (names.empty() ? "has no " + std::string(ToString(interface)) + " component"
                                                     : "has several " + std::string(ToString(interface)) +
                                                           " components (" + JoinNames(names) + "): choose one with " +
                                                           option));
}

// Loads `file` and builds only the component of `interface` called `name` (or the only one),
// with what it depends on; the component's name, or empty if the pipeline is invalid (the
// errors are printed).
std::string BuildOne(const Globals& g, const fs::path& file, Interface interface, const std::string& name,
                     const std::string& option, ValidatedPipeline& pipeline, ComponentSet& components) {
  Registry registry;
  if (!Load(g, file, registry, pipeline)) return "";
  const std::string picked = PickComponent(pipeline, interface, name, option, file);
  BuildComponents(pipeline, components, std::vector<std::string>{picked});
  return picked;
}


int RunRecord(const Globals& g, RecordArgs& a) {
  ValidatedPipeline pipeline;
  ComponentSet components;
  const std::string camera_name = BuildOne(g, a.pipeline, Interface::kCamera, a.camera, "--camera", pipeline, components);
  if (camera_name.empty()) return kExitInvalid;
  Camera& camera = components.Get<Camera>(camera_name);
  std::unique_ptr<ui::Display> window;
  if (a.preview) window = ui::OpenWindow("mimic record: " + camera_name);
  a.options.preview = window.get();
  a.options.source = camera_name;
  uint64_t seed = pipeline.spec.seed;
  for (const ResolvedComponent& c : pipeline.components) {
    if (c.name == camera_name) seed = c.seed;
  }
  camera.Reset(a.seed.empty() ? seed : ParseSeed(a.seed, "--seed"));
  const RecordResult r = Record(camera, camera_name, a.options);
  std::cout << r.written << " frames written to " << a.options.out.string() << " (" << r.total << " in the folder"
            << (r.ended ? "; end of stream" : "") << (r.stopped ? "; stopped, every frame so far is kept" : "")
            << ")\n";
  if (r.video) std::cout << "video: " << a.options.video.string() << "\n";
  std::cout << "next: mimic label " << a.options.out.string() << "\n";
  return r.stopped && g_signal != 0 ? kExitStopped : kExitOk;
}


int RunLabel(const Globals& g, const LabelArgs& a) {
  const LabelKind kind = a.kind == "robot" ? LabelKind::kRobot : LabelKind::kHand;
  if (!a.auto_estimator.empty() || !a.pipeline.empty()) {
    if (a.pipeline.empty()) throw UsageError("--auto needs --pipeline FILE, the pipeline that declares the estimator");
    ValidatedPipeline pipeline;
    ComponentSet components;
    const std::string name =
        BuildOne(g, a.pipeline, Interface::kEstimator, a.auto_estimator, "--auto", pipeline, components);
    if (name.empty()) return kExitInvalid;
    const AutoLabelResult r =
        AutoLabel(a.dir, components.Get<PositionEstimator>(name), name, kind, a.min_confidence, a.overwrite);
    std::cout << a.dir.string() << ": " << r.labelled << " frames labelled by '" << name << "', " << r.kept
              << " already labelled, " << r.uncertain << " left (below " << a.min_confidence << " confidence)\n"
              << "check and correct them: mimic label " << a.dir.string() << "\n";
    return r.stopped ? kExitStopped : kExitOk;
  }
  LabelOptions options;
  options.kind = kind;
  options.advance_on_click = !a.no_advance;
  options.view_size = a.view_size;
  LabelSession session(a.dir, options);
  std::unique_ptr<ui::Display> display;
  if (!a.events.empty()) {
    display = std::make_unique<ui::ScriptDisplay>(a.events);
  } else {
    display = ui::OpenWindow("mimic label: " + a.dir.filename().string());
  }
  session.Run(*display);
  std::cout << a.dir.string() << ": " << session.frames() << " frames; hand " << session.Labelled(LabelKind::kHand)
            << " labelled, " << session.Skipped(LabelKind::kHand) << " absent; robot "
            << session.Labelled(LabelKind::kRobot) << " labelled, " << session.Skipped(LabelKind::kRobot)
            << " absent; next time it resumes at frame " << session.cursor() + 1 << "\n";
  return g_signal != 0 ? kExitStopped : kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  InstallSignalHandlers();
  RegisterWorkflowStages();
  // The log on stderr, as the progress lines: stdout carries what a command prints as its result
  // (`plugins --json`, `inspect --json`), which a warning must not break.
  spdlog::set_default_logger(spdlog::stderr_color_mt("mimic"));
  spdlog::set_pattern("[%H:%M:%S] [%^%l%$] %v");
  CommandLine cl;
  if (const int status = cl.Parse(argc, argv); status >= 0) return status;
  Globals& g = cl.g;
  fs::path& run_file = cl.run_file;
  RunOptions& run_options = cl.run_options;
  const std::string& seed_text = cl.seed_text;
  const fs::path& resume_dir = cl.resume_dir;
  const std::vector<fs::path>& check_files = cl.check_files;
  const bool check_build = cl.check_build;
  const bool plugins_json = cl.plugins_json;
  const fs::path& plugins_pipeline = cl.plugins_pipeline;
  const std::string& inspect_name = cl.inspect_name;
  const bool inspect_json = cl.inspect_json;
  RecordArgs& record_args = cl.record_args;
  LabelArgs& label_args = cl.label_args;
  CLI::App *run = cl.run, *check = cl.check, *plugins = cl.plugins, *inspect = cl.inspect, *record = cl.record,
           *label = cl.label;
  spdlog::set_level(g.verbose ? spdlog::level::debug
                              : g.quiet ? spdlog::level::warn : spdlog::level::info);
  Progress::SetQuiet(g.quiet);

  try {
    if (*run) {
      std::optional<uint64_t> seed;
      if (!seed_text.empty()) seed = ParseSeed(seed_text, "--seed");
      if (!resume_dir.empty()) {
        run_options.resume = true;
        run_options.run_dir = resume_dir;
        if (seed) {
          throw UsageError("--resume continues a run with the seed it started with; --seed cannot change it (start "
                           "a new run for another seed)");
        }
        // The seed the run started with, and the pipeline file it was started from (relative
        // paths in it stay valid).
        const fs::path summary_file = resume_dir / "summary.json";
        if (!WhyNotAFile(summary_file).empty() && run_file.empty()) {
          // A run killed before its first summary can be resumed (started afresh in its folder),
          // but only with its pipeline named.
          throw UsageError(summary_file.string() + " " + WhyNotAFile(summary_file) +
                           ": cannot tell which pipeline this run used (is " + resume_dir.string() +
                           " a run folder?); give it: mimic run PIPELINE --resume " + resume_dir.string());
        }
        if (WhyNotAFile(summary_file).empty()) {
          nlohmann::json j;
          try {
            j = nlohmann::json::parse(ReadFile(summary_file));
          } catch (const nlohmann::json::exception& e) {
            throw UsageError(summary_file.string() + ": not valid JSON (" + e.what() + ")");
          }
          if (!j.is_object()) throw UsageError(summary_file.string() + ": not a run summary (not a JSON object)");
          if (j.contains("seed")) {
            if (!j["seed"].is_number_unsigned() && !(j["seed"].is_number_integer() && j["seed"].get<int64_t>() >= 0)) {
              throw UsageError(summary_file.string() + ": 'seed' is not an integer from 0 to 2^64 - 1");
            }
            seed = j["seed"].get<uint64_t>();
          }
          if (run_file.empty()) {
            if (!j.contains("pipeline_file") || !j["pipeline_file"].is_string()) {
              throw UsageError(summary_file.string() + ": cannot tell which pipeline this run used (no 'pipeline_file'); "
                               "give it: mimic run PIPELINE --resume " + resume_dir.string());
            }
            run_file = j["pipeline_file"].get<std::string>();
            if (!WhyNotAFile(run_file).empty()) {
              throw UsageError("the run in " + resume_dir.string() + " was started from " + run_file.string() + ", which " +
                               WhyNotAFile(run_file) + "; if the pipeline moved, give it: mimic run PIPELINE --resume " +
                               resume_dir.string() + " (it must be the same as " +
                               (resume_dir / "pipeline.yaml").string() + ")");
            }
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
      g_cooperative = 1;  // from here on the stages poll StopRequested()
      if (StopRequested()) return kExitStopped;
      if (seed) {
        pipeline.spec.seed = *seed;
        for (ResolvedComponent& c : pipeline.components) c.seed = DeriveSeed(*seed, c.name);
        for (ResolvedStage& s : pipeline.stages) s.seed = DeriveSeed(*seed, "stage:" + s.name);
      }
      // Under mpirun: one rank of an MPI job (core/host/job.h); the job ends with this rank.
      const std::unique_ptr<Job> job = JoinJob();
      run_options.collective = job.get();
      if (job) run_options.collective_stats = [&job] { return job->TakeStats(); };
      bool agreed_end = false;  // every rank ends with the same status (runner.h)
      run_options.agreed_end = [&agreed_end] { agreed_end = true; };
      if (job && job->rank() != 0) Progress::SetQuiet(true);  // the console's progress is rank 0's
      // The streams (MCAP recording, live view) are rank 0's, as the run folder is.
      std::optional<RunStreams> streams;
      if (!job || job->rank() == 0) {
        RunStreamOptions stream_options = cl.stream_options;
        stream_options.record_mcap = stream_options.record_mcap || pipeline.spec.record_mcap;
        streams.emplace(stream_options);  // the live view listens from here on
        run_options.open_streams = [&streams](const fs::path& dir) { streams->Open(dir); };
      }
      int status = kExitFailed;
      try {
        status = RunPipeline(pipeline, run_options);
      } catch (const std::exception& e) {
        if (streams) streams->Close();
        if (!job) throw;
        spdlog::error("rank {}: {}", job->rank(), e.what());
        job->ReportFailure(e.what());
        job->End(StopRequested() ? kExitStopped : kExitFailed);
      }
      if (streams) streams->Close();
      if (g_signal != 0) spdlog::warn("stopped by signal {}", static_cast<int>(g_signal));
      if (job) job->End(agreed_end ? 0 : status);
      return status;
    }
    if (*cl.exporter) {
      g_cooperative = 1;
      const LeRobotExportResult r = ExportLeRobot(cl.export_source, cl.export_out);
      std::cout << cl.export_out.string() << ": LeRobotDataset v3.0, " << r.episodes << " episodes, " << r.frames
                << " frames" << (r.video ? ", video" : "") << " (from " << r.episodes_dir.string() << ")\n";
      return StopRequested() ? kExitStopped : kExitOk;
    }
    if (*record || *label) {
      g_cooperative = 1;
      return *record ? RunRecord(g, record_args) : RunLabel(g, label_args);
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
            const std::vector<Diagnostic> problems = CheckReady(pipeline, components);
            for (const Diagnostic& d : problems) std::cerr << FormatDiagnostic(d) << "\n";
            if (!problems.empty()) {
              all_ok = false;
              continue;
            }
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
        std::vector<Diagnostic> diagnostics;
        extra = ParsePipelineFile(plugins_pipeline, diagnostics).plugin_path;
        for (const Diagnostic& d : diagnostics) std::cerr << FormatDiagnostic(d) << "\n";
        if (!diagnostics.empty()) {
          std::cerr << "--pipeline " << plugins_pipeline.string() << ": its plugin_path cannot be read\n";
          return kExitInvalid;
        }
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
      const fs::path as_file(inspect_name);
      const std::string ext = as_file.extension().string();
      std::error_code ec;
      if (ext == ".yaml" || ext == ".yml" || fs::is_regular_file(as_file, ec)) {
        Registry registry;
        ValidatedPipeline pipeline;
        if (!Load(g, as_file, registry, pipeline)) return kExitInvalid;
        ComponentSet components;
        try {
          BuildComponents(pipeline, components);
        } catch (const std::exception& e) {
          std::cerr << as_file.string() << ": error: " << e.what() << "\n";
          return kExitInvalid;
        }
        if (inspect_json) {
          std::cout << BuiltJson(pipeline, components).dump(2) << "\n";
        } else {
          std::cout << DescribeBuilt(pipeline, components);
        }
        return kExitOk;
      }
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
  } catch (const UsageError& e) {
    spdlog::error("{}", e.what());
    return kExitInvalid;
  } catch (const RunFolderRefused& e) {  // a resume of a changed pipeline: nothing ran
    spdlog::error("{}", e.what());
    return kExitInvalid;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return kExitFailed;
  }
  return kExitOk;
}
