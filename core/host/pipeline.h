// Pipeline files: the YAML a user writes, read into a PipelineSpec with the source position of
// every key and value, so that validation can point at file:line:column.
//
//   name: preview                 # names the run folder
//   seed: 7                       # every random choice derives from it
//   plugin_path: [../build/plugins]   # optional, relative to this file
//   record_mcap: true             # optional: the run's streams into <run folder>/streams.mcap
//   components:
//     cam:                        # instance name, referred to by stages and other components
//       interface: camera         # camera | estimator | policy | explorer | robot
//       plugin: pattern_camera    # the component kind (see `mimic plugins`)
//       params: {width: 64, height: 64}
//   stages:
//     - stage: preview            # a stage kind (see `mimic inspect`)
//       name: look                # optional; names the stage's folder
//       params: {camera: cam, estimator: marker, frames: 20}
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace mimic {

struct SourceMark {
  int line = 0;    // 1-based; 0 when unknown
  int column = 0;  // 1-based
};

struct Diagnostic {
  std::string file;
  SourceMark mark;
  std::string message;
  std::vector<std::string> notes;  // further lines: paths searched, what is available
};

// "file:line:column: error: message" and one indented line per note.
std::string FormatDiagnostic(const Diagnostic& diagnostic);

struct ParamEntry {
  std::string key;
  SourceMark key_mark;
  YAML::Node value;
  SourceMark value_mark;
};

struct ComponentDecl {
  std::string name;
  SourceMark mark;
  std::string interface_word;  // empty if missing
  SourceMark interface_mark;
  std::string plugin;  // empty if missing
  SourceMark plugin_mark;
  std::vector<ParamEntry> params;
  SourceMark params_mark;
};

struct StageDecl {
  std::string type;
  SourceMark mark;
  std::string name;  // defaults to the type, made unique with a suffix
  SourceMark name_mark;
  std::vector<ParamEntry> params;
  SourceMark params_mark;
};

struct PipelineSpec {
  std::filesystem::path file;  // as given
  std::filesystem::path base_dir;  // its folder: relative paths are resolved against it
  std::string text;                // the file's text, copied into the run folder
  std::string name;
  uint64_t seed = 0;
  std::vector<std::filesystem::path> plugin_path;  // resolved against base_dir
  bool record_mcap = false;  // record the run's streams into <run>/streams.mcap (core/streams)
  std::vector<ComponentDecl> components;
  std::vector<StageDecl> stages;
};

// Reads `file`; every syntax or structure problem is appended to `diagnostics` (all of them, not
// just the first), and the spec holds whatever could be read.
PipelineSpec ParsePipelineFile(const std::filesystem::path& file,
                               std::vector<Diagnostic>& diagnostics);
// The same from text; `file` is only used in messages and to resolve relative paths.
PipelineSpec ParsePipelineText(const std::string& text, const std::filesystem::path& file,
                               std::vector<Diagnostic>& diagnostics);

}  // namespace mimic
