// The `mimic` command line: its verbs and options, parsed into plain fields. Apart from main so
// that the parsing can be fuzzed (tests/fuzz/fuzz_cli.cc) and tested without running anything.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "host/runner.h"
#include "streams/run_streams.h"
#include "workflow/recording.h"

namespace mimic {

struct Globals {
  std::vector<std::filesystem::path> plugin_paths;
  bool verbose = false;
  bool quiet = false;
};

struct RecordArgs {
  std::filesystem::path pipeline;
  std::string camera;
  RecordOptions options;
  bool preview = false;
  std::string seed;
};

struct LabelArgs {
  std::filesystem::path dir;
  std::string kind = "hand";
  std::string auto_estimator;
  std::filesystem::path pipeline;
  double min_confidence = 0.5;
  bool overwrite = false;
  std::filesystem::path events;
  bool no_advance = false;
  int view_size = 480;
};

// The verbs, in the order `mimic --help` lists them.
extern const std::vector<std::string> kVerbs;

// A seed on the command line: a decimal integer from 0 to 2^64 - 1 (no sign, no wrap-around);
// throws CLI::ValidationError naming `option` otherwise.
uint64_t ParseSeed(const std::string& text, const std::string& option);

// The verb of a command line: its first word that is not an option or an option's value.
std::string FindVerb(int argc, const char* const* argv);

struct CommandLine {
  CommandLine();
  CommandLine(const CommandLine&) = delete;
  CommandLine& operator=(const CommandLine&) = delete;

  // Parses argv. -1: go on and run the verb; otherwise the exit status to end with (0 after
  // --help or --version; kExitInvalid, 2, after any mistake, reported on stderr, with the
  // unknown verb named).
  int Parse(int argc, const char* const* argv);

  CLI::App app;
  Globals g;
  std::filesystem::path run_file, resume_dir;
  RunOptions run_options;
  RunStreamOptions stream_options;  // --live, --record-mcap
  std::string seed_text;
  std::vector<std::filesystem::path> check_files;
  bool check_build = false;
  bool plugins_json = false;
  std::filesystem::path plugins_pipeline;
  std::string inspect_name;
  bool inspect_json = false;
  RecordArgs record_args;
  LabelArgs label_args;
  std::filesystem::path export_source, export_out;  // mimic export lerobot SOURCE -o OUT
  CLI::App *run = nullptr, *check = nullptr, *plugins = nullptr, *inspect = nullptr, *record = nullptr,
           *label = nullptr;
  CLI::App *exporter = nullptr, *export_lerobot = nullptr;
};

}  // namespace mimic
