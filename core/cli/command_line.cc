#include "cli/command_line.h"

#include <arpa/inet.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>

#include <mimic/version.h>

#include "host/text.h"

namespace mimic {

namespace fs = std::filesystem;

const std::vector<std::string> kVerbs = {"run", "check", "plugins", "inspect", "record", "label", "export"};

std::string FindVerb(int argc, const char* const* argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--plugin-path") {
      ++i;
      continue;
    }
    if (a.empty() || a[0] == '-') continue;
    return a;
  }
  return "";
}

// The first argument before the verb that starts with '-' and is no global option ("" if none).
std::string UnknownGlobalOption(int argc, const char* const* argv) {
  static const char* const kGlobal[] = {"--plugin-path", "-v", "--verbose", "-q", "--quiet", "-h", "--help", "--version"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.empty() || a[0] != '-') return "";  // the verb: what follows is its own
    const std::string name = a.substr(0, a.find('='));
    if (std::find(std::begin(kGlobal), std::end(kGlobal), name) == std::end(kGlobal)) return a;
    if (a == "--plugin-path") ++i;
  }
  return "";
}

// The argument that follows `word` ("" if none, or if it is an option).
std::string ArgAfter(int argc, const char* const* argv, const std::string& word) {
  for (int i = 1; i + 1 < argc; ++i) {
    if (argv[i] == word) return argv[i + 1][0] == '-' ? "" : argv[i + 1];
  }
  return "";
}

uint64_t ParseSeed(const std::string& text, const std::string& option) {
  uint64_t value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || text[0] == '-' || text[0] == '+' || ec != std::errc() || ptr != end) {
    throw CLI::ValidationError(option, "must be an integer from 0 to 18446744073709551615, got '" + text + "'");
  }
  return value;
}

namespace {

// A number option that must be finite and >= `min`.
CLI::Validator AtLeast(double min) {
  return CLI::Validator(
      [min](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < min) {
          return "must be a number >= " + CLI::detail::to_string(min) + ", got '" + text + "'";
        }
        return "";
      },
      ">=" + CLI::detail::to_string(min));
}

// An integer option in [lo, hi]: "'abc' is not an integer" and "must be an integer from lo to
// hi" instead of CLI11's "Value abc not in range" (and no saturation of a huge value).
CLI::Validator IntegerIn(int64_t lo, int64_t hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        int64_t value = 0;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, value);
        if (text.empty() || ptr != end || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
          return "'" + text + "' is not an integer";
        }
        if (ec == std::errc::result_out_of_range || value < lo || value > hi) {
          return "must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi) + ", got " + text;
        }
        return "";
      },
      "INT in [" + std::to_string(lo) + " - " + std::to_string(hi) + "]");
}

// An IP address literal, as the live view binds it.
CLI::Validator IpAddress() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        unsigned char buf[sizeof(struct in6_addr)];
        if (::inet_pton(AF_INET, text.c_str(), buf) == 1 || ::inet_pton(AF_INET6, text.c_str(), buf) == 1) return "";
        return "'" + text + "' is not an IP address (for example 127.0.0.1, 0.0.0.0 for every interface, or ::1)";
      },
      "ADDRESS");
}

}  // namespace

CommandLine::CommandLine()
    : app("mimic: a robot arm learns to imitate a human hand seen by one camera.\n"
          "Compose a pipeline in YAML, then `mimic check` and `mimic run` it.") {
  app.set_version_flag("--version", std::string("mimic ") + MIMIC_VERSION_STRING);
  app.require_subcommand(1);
  app.fallthrough();  // global options may follow the verb: `mimic plugins --plugin-path D`
  app.add_option("--plugin-path", g.plugin_paths,
                 "a folder of plugins searched before all others (repeatable)")
      ->type_name("DIR")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_flag("-v,--verbose", g.verbose, "debug messages");
  app.add_flag("-q,--quiet", g.quiet, "warnings and errors only");

  // run
  run = app.add_subcommand("run", "validate a pipeline, then run its stages");
  run->add_option("pipeline", run_file, "the pipeline YAML (with --resume: optional)");
  run->add_option("--resume", resume_dir,
                  "continue the run in this folder: finished stages are skipped, the interrupted "
                  "one picks up its checkpoint");
  run->add_option("--runs", run_options.runs_root, "where new run folders go")
      ->capture_default_str();
  run->add_option("--run-dir", run_options.run_dir, "write into exactly this folder");
  run->add_option("--seed", seed_text, "override the pipeline's seed (0 to 2^64 - 1)")->type_name("N");
  run->add_option("--live", stream_options.live_port,
                  "serve a live view over the Foxglove WebSocket protocol on this port (0: any free one)")
      ->type_name("PORT")
      ->check(CLI::Range(0, 65535));
  run->add_option("--live-address", stream_options.live_address, "the live view's address (loopback unless changed)")
      ->check(IpAddress())
      ->capture_default_str();
  run->add_option("--live-wait", stream_options.live_wait_s,
                  "before the first stage, wait up to this long for a viewer to connect")
      ->type_name("SECONDS")
      ->check(CLI::Range(0.0, 86400.0));
  run->add_flag("--record-mcap", stream_options.record_mcap,
                "record the run's streams into <run folder>/streams.mcap (as `record_mcap: true` does)");
  run->add_option("--mcap-image-every", stream_options.image_every, "camera frames kept in the recording: one in N")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));

  // export
  exporter = app.add_subcommand("export", "write a run's episodes in another format");
  exporter->require_subcommand(1);
  export_lerobot = exporter->add_subcommand(
      "lerobot", "a LeRobotDataset v3.0 (parquet tables, mp4 video, JSON metadata) from a run whose evaluate stage "
                 "kept its episodes (save_episodes: true), such an episodes folder, or a recording (mimic record)");
  export_lerobot->add_option("source", export_source, "RUN_FOLDER, EPISODES_FOLDER or DATASET")->required();
  export_lerobot->add_option("-o,--out", export_out, "the dataset folder to write")->required();

  // check
  check = app.add_subcommand(
      "check", "validate pipelines without running anything; report every error");
  check->add_option("pipelines", check_files, "pipeline YAML files")->required();
  check->add_flag("--build", check_build, "also build every component (loads models, opens devices)");

  // plugins
  plugins = app.add_subcommand("plugins", "list every plugin found, in search order");
  plugins->add_flag("--json", plugins_json, "machine-readable output");
  plugins->add_option("--pipeline", plugins_pipeline, "also search this pipeline's plugin_path");

  // inspect
  inspect = app.add_subcommand(
      "inspect", "describe a component kind or a stage and its parameters; or, given a pipeline file, "
                 "build its components and show what they report (a robot's joints, limits and efforts)");
  inspect->add_option("name", inspect_name, "e.g. bullet_arm, preview, configs/push_button.yaml")->required();
  inspect->add_flag("--json", inspect_json, "machine-readable output");

  // record
  record = app.add_subcommand(
      "record", "record frames from a pipeline's camera into a dataset folder (PNG + frames.csv)");
  record->add_option("pipeline", record_args.pipeline, "the pipeline YAML that declares the camera")->required();
  record->add_option("--camera", record_args.camera, "which camera component (needed if there are several)");
  record->add_option("-o,--out", record_args.options.out, "the dataset folder to write (appended to if it exists)")
      ->required();
  record->add_option("--frames", record_args.options.frames, "frames to write; 0 = until the stream ends or Ctrl-C")
      ->check(IntegerIn(0, 1000000000000))
      ->capture_default_str();
  record->add_option("--seconds", record_args.options.seconds, "stop after this much stream time; 0 = no limit")
      ->check(AtLeast(0))
      ->capture_default_str();
  record->add_option("--every", record_args.options.every, "keep one frame in this many")
      ->check(IntegerIn(1, 100000))
      ->capture_default_str();
  record->add_option("--grid", record_args.options.grid, "the grid written into the manifest")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  record->add_option("--video", record_args.options.video, "also write an MP4 of the frames here (ffmpeg)");
  record->add_flag("--preview", record_args.preview, "show the frames in a window while recording (q stops)");
  record->add_option("--seed", record_args.seed, "seed for the camera's Reset (synthetic cameras; 0 to 2^64 - 1)")
      ->type_name("N");

  // label
  label = app.add_subcommand(
      "label", "label a recording by hand (click where the hand or gripper is), or pre-label it with --auto");
  label->add_option("dataset", label_args.dir, "the dataset folder (from mimic record)")->required();
  label->add_option("--kind", label_args.kind, "what a click labels at the start (k switches)")
      ->check(CLI::IsMember({"hand", "robot"}))
      ->capture_default_str();
  label->add_option("--auto", label_args.auto_estimator,
                    "non-interactive: label every unlabelled frame with this estimator component of --pipeline");
  label->add_option("--pipeline", label_args.pipeline, "the pipeline YAML that declares the --auto estimator");
  label->add_option("--min-confidence", label_args.min_confidence, "--auto leaves frames below this unlabelled")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  label->add_flag("--overwrite", label_args.overwrite, "--auto replaces earlier automatic labels (never a person's)");
  label->add_option("--events", label_args.events,
                    "replay clicks and keys from this file instead of opening a window (tests, scripts)");
  label->add_flag("--no-advance", label_args.no_advance, "stay on the frame after a click");
  label->add_option("--view-size", label_args.view_size, "frames are enlarged to at least this side (px)")
      ->check(CLI::Range(64, 4096))
      ->capture_default_str();

}

int CommandLine::Parse(int argc, const char* const* argv) {
  // Every command-line mistake exits with status 2 (docs/user-guide.md), the verb named if it
  // is the one that is unknown.
  try {
    app.parse(argc, argv);
    if (run->count("--seed") > 0) ParseSeed(seed_text, "--seed");  // `--seed ""` too
    if (record->count("--seed") > 0) ParseSeed(record_args.seed, "--seed");
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    const std::string verb = FindVerb(argc, argv);
    const std::string option = UnknownGlobalOption(argc, argv);
    if (!verb.empty() && std::find(kVerbs.begin(), kVerbs.end(), verb) == kVerbs.end() &&
        app.get_subcommands().empty()) {
      std::cerr << "error: unknown command '" << verb << "'" << DidYouMean(verb, kVerbs)
                << "\n    commands: " << JoinNames(kVerbs) << "\n    (mimic --help tells more)\n";
    } else if (!option.empty()) {
      std::cerr << "error: unknown option '" << option << "' before the command; options before it: --plugin-path, "
                << "-v, -q, --help, --version\n    (mimic --help tells more)\n";
    } else if (exporter->parsed() && exporter->get_subcommands().empty()) {
      const std::string format = ArgAfter(argc, argv, "export");
      std::cerr << "error: " << (format.empty() ? "export needs a format" : "unknown export format '" + format + "'")
                << "\n    formats: lerobot\n    (mimic export --help tells more)\n";
    } else {
      std::cerr << "error: " << e.what() << "\n    (mimic " << (app.get_subcommands().empty() ? std::string() : app.get_subcommands().front()->get_name() + " ")
                << "--help tells more)\n";
    }
    return kExitInvalid;
  }
  return -1;
}

}  // namespace mimic
