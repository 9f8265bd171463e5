#include "pipeline.h"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <unordered_map>
#include <unordered_set>

#include <yaml-cpp/depthguard.h>
#include <mimic/files.h>

#include "text.h"

namespace mimic {

namespace fs = std::filesystem;

std::string FormatDiagnostic(const Diagnostic& d) {
  std::string out = d.file;
  if (d.mark.line > 0) {
    out += ":" + std::to_string(d.mark.line) + ":" + std::to_string(d.mark.column);
  }
  out += ": error: " + d.message;
  for (const std::string& note : d.notes) out += "\n    " + note;
  return out;
}

namespace {

SourceMark MarkOf(const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  if (m.line < 0) return {};
  return {m.line + 1, m.column + 1};
}

// How deep flow collections ([...], {...}) and block indentation may nest, and how much text the
// tree may hold once its aliases are expanded (plus four times the file's own size).
constexpr int kMaxDepth = 64;
constexpr uint64_t kMaxExpandedBytes = 64ull << 20;
constexpr uint64_t kMaxExpandedNodes = 20000000;

// The first place where brackets nest deeper than kMaxDepth (line 0: nowhere). Brackets inside
// quotes and comments are skipped; a rough scan, which is all a bound needs.
// The first byte that is not well-formed UTF-8 (or is NUL): where it stands (line, and column in
// characters) and its offset; line 0 if the text is UTF-8. A byte-order mark is well-formed.
struct BadByte {
  SourceMark mark;
  size_t offset = 0;
};

BadByte FirstInvalidUtf8(const std::string& text) {
  int line = 1, column = 0;
  for (size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    ++column;
    size_t n = 0;
    uint32_t cp = 0;
    if (c == 0) return {{line, column}, i};
    if (c < 0x80) {
      if (c == '\n') {
        ++line;
        column = 0;
      }
      ++i;
      continue;
    }
    if (c >= 0xC2 && c <= 0xDF) {
      n = 1, cp = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
      n = 2, cp = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      n = 3, cp = c & 0x07;
    } else {
      return {{line, column}, i};
    }
    for (size_t k = 1; k <= n; ++k) {
      if (i + k >= text.size() || (static_cast<unsigned char>(text[i + k]) & 0xC0) != 0x80) return {{line, column}, i};
      cp = (cp << 6) | (static_cast<unsigned char>(text[i + k]) & 0x3F);
    }
    // Overlong forms, surrogates and code points past U+10FFFF are not UTF-8.
    if ((n == 2 && cp < 0x800) || (n == 3 && cp < 0x10000) || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
      return {{line, column}, i};
    }
    i += n + 1;
  }
  return {};
}

SourceMark TooDeep(const std::string& text) {
  int depth = 0, line = 1, column = 0;
  char quote = 0;
  bool comment = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    ++column;
    if (c == '\n') {
      ++line;
      column = 0;
      comment = false;
      if (quote == 0) continue;
    }
    if (comment) continue;
    if (quote != 0) {
      if (c == quote) quote = 0;
      continue;
    }
    if ((c == '"' || c == '\'') && (i == 0 || std::strchr(" \t[{,:", text[i - 1]) != nullptr)) {
      quote = c;
    } else if (c == '#' && (i == 0 || text[i - 1] == ' ' || text[i - 1] == '\t' || text[i - 1] == '\n')) {
      comment = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxDepth) return {line, column};
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return {};
}

// The first tab in the leading whitespace of a line up to `last_line` (line 0: none).
SourceMark FirstIndentTab(const std::string& text, int last_line) {
  int line = 1;
  bool leading = true;
  int column = 0;
  for (char c : text) {
    if (line > last_line) break;
    ++column;
    if (c == '\n') {
      ++line;
      leading = true;
      column = 0;
    } else if (leading && c == '\t') {
      return {line, column};
    } else if (c != ' ') {
      leading = false;
    }
  }
  return {};
}

class Parser {
 public:
  Parser(const fs::path& file, std::vector<Diagnostic>& diagnostics)
      : file_(file.string()), diagnostics_(diagnostics) {}

  void Error(SourceMark mark, std::string message, std::vector<std::string> notes = {}) {
    diagnostics_.push_back({file_, mark, std::move(message), std::move(notes)});
  }

  // `node` must be a map; reports every key not in `allowed`.
  bool CheckMap(const YAML::Node& node, const std::string& what,
                const std::vector<std::string>& allowed) {
    if (!node.IsMap()) {
      Error(MarkOf(node), what + " must be a map of keys to values");
      return false;
    }
    for (const auto& kv : node) {
      const std::string key = kv.first.Scalar();
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        Error(MarkOf(kv.first), "unknown key '" + key + "' in " + what + DidYouMean(key, allowed),
              {"allowed keys: " + JoinNames(allowed)});
      }
    }
    return true;
  }

  struct Walk {
    uint64_t nodes = 0, bytes = 0, max_bytes = 0;
  };

  // Reports a key given twice in any map, and stops (false) once the expanded tree is larger
  // than the bounds.
  bool CheckTree(const YAML::Node& node, Walk& walk, int depth) {
    if (++walk.nodes > kMaxExpandedNodes || depth > kMaxDepth) {
      Error(MarkOf(node), depth > kMaxDepth ? "the YAML nests more than " + std::to_string(kMaxDepth) +
                                                  " levels deep; a pipeline needs only a few levels (components, params, a list)"
                                            : "the YAML expands (through its aliases) into more than " +
                                                  std::to_string(kMaxExpandedNodes) + " nodes; refused");
      return false;
    }
    if (node.IsScalar()) {
      walk.bytes += node.Scalar().size();
      if (walk.bytes > walk.max_bytes) {
        Error(MarkOf(node), "the YAML expands (through its aliases) into more than " +
                                std::to_string(walk.max_bytes >> 20) + " MiB of text; refused");
        return false;
      }
      return true;
    }
    if (node.IsSequence()) {
      for (const YAML::Node& item : node) {
        if (!CheckTree(item, walk, depth + 1)) return false;
      }
      return true;
    }
    if (!node.IsMap()) return true;
    std::unordered_map<std::string, SourceMark> seen;
    for (const auto& kv : node) {
      if (!kv.first.IsScalar()) {
        Error(MarkOf(kv.first), "a key must be a word, not a list or a map");
      } else if (const auto [it, fresh] = seen.emplace(kv.first.Scalar(), MarkOf(kv.first)); !fresh) {
        Error(MarkOf(kv.first), "key '" + kv.first.Scalar() + "' is given twice in the same map (first at line " +
                                    std::to_string(it->second.line) + "); YAML keys must be unique");
      }
      if (!CheckTree(kv.first, walk, depth + 1) || !CheckTree(kv.second, walk, depth + 1)) return false;
    }
    return true;
  }

  // Empty if `name` can name one folder (no '/', not "." or "..", no control characters).
  static std::string WhyNotAFolderName(const std::string& name) {
    if (name.empty()) return "is empty";
    if (name == "." || name == "..") return "is not a folder name";
    if (name == "latest") return "is taken: runs/latest links to the newest run";
    if (name.find('/') != std::string::npos) return "must not contain '/': it names one folder, not a path";
    if (name.size() > 200) return "is longer than 200 characters";
    for (unsigned char c : name) {
      if (c < 0x20 || c == 0x7f) return "must not contain control characters";
    }
    return "";
  }

  bool ScalarString(const YAML::Node& node, const std::string& what, std::string& out) {
    if (!node.IsScalar() || node.Scalar().empty()) {
      Error(MarkOf(node), what + " must be a non-empty string");
      return false;
    }
    out = node.Scalar();
    return true;
  }

  std::vector<ParamEntry> Params(const YAML::Node& node, const std::string& what) {
    std::vector<ParamEntry> entries;
    if (!node || node.IsNull()) return entries;
    if (!node.IsMap()) {
      Error(MarkOf(node), what + " must be a map of parameter names to values");
      return entries;
    }
    for (const auto& kv : node) {
      entries.push_back({kv.first.Scalar(), MarkOf(kv.first), kv.second, MarkOf(kv.second)});
    }
    return entries;
  }

  void Components(const YAML::Node& node, PipelineSpec& spec) {
    if (!node.IsMap()) {
      Error(MarkOf(node), "'components' must be a map of component names to declarations");
      return;
    }
    for (const auto& kv : node) {
      ComponentDecl decl;
      decl.name = kv.first.Scalar();
      decl.mark = MarkOf(kv.first);
      const std::string what = "component '" + decl.name + "'";
      if (!component_names_.insert(decl.name).second) Error(decl.mark, what + " is declared twice");
      const YAML::Node body = kv.second;
      if (!CheckMap(body, what, {"interface", "plugin", "params"})) continue;
      decl.params_mark = decl.mark;
      if (const YAML::Node i = body["interface"]) {
        decl.interface_mark = MarkOf(i);
        ScalarString(i, what + ": 'interface'", decl.interface_word);
      } else {
        Error(decl.mark, what + " has no 'interface' (camera, estimator, policy, explorer, robot, task)");
      }
      if (const YAML::Node p = body["plugin"]) {
        decl.plugin_mark = MarkOf(p);
        ScalarString(p, what + ": 'plugin'", decl.plugin);
      } else {
        Error(decl.mark, what + " has no 'plugin' (see `mimic plugins` for the kinds available)");
      }
      if (const YAML::Node p = body["params"]) {
        decl.params_mark = MarkOf(p);
        decl.params = Params(p, what + ": 'params'");
      }
      spec.components.push_back(std::move(decl));
    }
  }

  void Stages(const YAML::Node& node, PipelineSpec& spec) {
    if (!node.IsSequence()) {
      Error(MarkOf(node), "'stages' must be a list of stages (each '- stage: KIND')");
      return;
    }
    for (const YAML::Node& item : node) {
      StageDecl decl;
      decl.mark = MarkOf(item);
      decl.params_mark = decl.mark;
      if (!CheckMap(item, "a stage", {"stage", "name", "params"})) continue;
      if (const YAML::Node t = item["stage"]) {
        decl.mark = MarkOf(t);
        ScalarString(t, "'stage'", decl.type);
      } else {
        Error(decl.mark, "a stage has no 'stage' key naming its kind");
        continue;
      }
      if (const YAML::Node n = item["name"]) {
        decl.name_mark = MarkOf(n);
        ScalarString(n, "a stage's 'name'", decl.name);
      }
      if (const YAML::Node p = item["params"]) {
        decl.params_mark = MarkOf(p);
        decl.params = Params(p, "stage '" + decl.type + "': 'params'");
      }
      spec.stages.push_back(std::move(decl));
    }
    // Unique names: a stage's folder in the run folder is named after it.
    std::unordered_set<std::string> names;
    for (size_t i = 0; i < spec.stages.size(); ++i) {
      StageDecl& s = spec.stages[i];
      const bool explicit_name = !s.name.empty();
      if (!explicit_name) s.name = s.type;
      if (explicit_name) {
        const std::string why = WhyNotAFolderName(s.name);
        if (!why.empty()) Error(s.name_mark, "a stage's 'name' names its folder in the run folder: '" + s.name + "' " + why);
      }
      if (names.insert(s.name).second) continue;
      if (explicit_name) {
        Error(s.mark, "two stages are named '" + s.name + "'");
      } else {
        s.name = s.type + "_" + std::to_string(i + 1);
        names.insert(s.name);
      }
    }
  }

  PipelineSpec Parse(const std::string& text, const fs::path& file) {
    PipelineSpec spec;
    spec.file = file;
    spec.base_dir = file.has_parent_path() ? file.parent_path() : fs::path(".");
    spec.text = text;
    spec.name = file.stem().string();
    if (const BadByte bad = FirstInvalidUtf8(text); bad.mark.line > 0) {
      char byte[8];
      std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(text[bad.offset]));
      Error(bad.mark, text[bad.offset] == '\0'
                          ? std::string("a NUL byte (0x00): a pipeline is text, and YAML allows no NUL in it")
                          : std::string("the byte ") + byte + " is not UTF-8 text: YAML files are UTF-8 (save the file as UTF-8)");
      return spec;
    }
    if (const SourceMark deep = TooDeep(text); deep.line > 0) {
      Error(deep, "the YAML nests more than " + std::to_string(kMaxDepth) +
                      " levels deep; a pipeline needs only a few levels (components, params, a list)");
      return spec;
    }
    YAML::Node root;
    try {
      // One document: a second one (after a '---') would be dropped without a word.
      const std::vector<YAML::Node> documents = YAML::LoadAll(text);
      if (!documents.empty()) root = documents[0];
      for (size_t i = 1; i < documents.size(); ++i) {
        if (!documents[i] || documents[i].IsNull()) continue;
        const YAML::Mark m = documents[i].Mark();
        Error({m.line + 1, m.column + 1},
              "a second YAML document (after a '---'): a pipeline is one document; put everything in the first, "
              "or make another pipeline file");
        return spec;
      }
    } catch (const YAML::DeepRecursion& e) {
      Error({e.mark.line + 1, e.mark.column + 1},
            "the YAML nests too deeply (" + std::to_string(e.depth()) + " levels); a pipeline needs only a few");
      return spec;
    } catch (const YAML::ParserException& e) {
      const SourceMark tab = FirstIndentTab(text, e.mark.line + 1);
      if (tab.line > 0) {
        Error(tab, "a tab in the indentation: YAML does not allow tabs for indentation, use spaces");
      } else {
        Error({e.mark.line + 1, e.mark.column + 1}, "YAML syntax: " + e.msg);
      }
      return spec;
    }
    if (!root || root.IsNull()) {
      Error({}, "the pipeline is empty (it needs 'components' and 'stages')");
      return spec;
    }
    // Every map anywhere without a key given twice, and the tree as aliases expand it bounded:
    // a small file must not expand into gigabytes (a billion laughs, or many aliases of one big
    // string).
    Walk walk;
    walk.max_bytes = kMaxExpandedBytes + 4 * static_cast<uint64_t>(text.size());
    if (!CheckTree(root, walk, 0)) return spec;
    if (!CheckMap(root, "the pipeline", {"name", "seed", "plugin_path", "record_mcap", "components", "stages"})) {
      return spec;
    }
    if (const YAML::Node n = root["name"]) {
      if (ScalarString(n, "'name'", spec.name)) {
        const std::string why = WhyNotAFolderName(spec.name);
        if (!why.empty()) Error(MarkOf(n), "'name' names the run folder: '" + spec.name + "' " + why);
      }
    } else if (!WhyNotAFolderName(spec.name).empty()) {
      spec.name = "pipeline";  // the file's name cannot name a folder (say, "..yaml")
    }
    if (const YAML::Node s = root["seed"]) {
      // Decimal digits only, as --seed takes it (YAML would also read 0x10 and 0o17).
      const std::string text = s.IsScalar() ? s.Scalar() : std::string();
      uint64_t value = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
      const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
      if (digits && ec == std::errc::result_out_of_range) {
        Error(MarkOf(s), "'seed' is " + text + ", more than the largest seed, 18446744073709551615 (2^64 - 1)");
      } else if (!digits || ec != std::errc() || end != text.data() + text.size()) {
        Error(MarkOf(s), "'seed' must be an integer from 0 to 18446744073709551615 written in decimal digits, got '" +
                             (s.IsScalar() ? text : std::string("a ") + (s.IsMap() ? "map" : "list")) + "'");
      } else {
        spec.seed = value;
      }
    }
    if (const YAML::Node r = root["record_mcap"]) {
      try {
        spec.record_mcap = r.as<bool>();
      } catch (const YAML::Exception&) {
        Error(MarkOf(r), "'record_mcap' must be true or false, got '" + r.Scalar() + "'");
      }
    }
    if (const YAML::Node p = root["plugin_path"]) {
      std::vector<YAML::Node> items;
      if (p.IsScalar()) {
        items.push_back(p);
      } else if (p.IsSequence()) {
        for (const YAML::Node& i : p) items.push_back(i);
      } else {
        Error(MarkOf(p), "'plugin_path' must be a folder or a list of folders");
      }
      for (const YAML::Node& i : items) {
        std::string dir;
        if (ScalarString(i, "an entry of 'plugin_path'", dir)) {
          fs::path d(dir);
          spec.plugin_path.push_back(d.is_absolute() ? d : (spec.base_dir / d).lexically_normal());
        }
      }
    }
    if (const YAML::Node c = root["components"]) {
      Components(c, spec);
    } else {
      Error({1, 1}, "the pipeline has no 'components'");
    }
    if (const YAML::Node s = root["stages"]) {
      Stages(s, spec);
    } else {
      Error({1, 1}, "the pipeline has no 'stages'");
    }
    return spec;
  }

 private:
  std::string file_;
  std::vector<Diagnostic>& diagnostics_;
  std::unordered_set<std::string> component_names_;
};

}  // namespace

PipelineSpec ParsePipelineText(const std::string& text, const fs::path& file,
                               std::vector<Diagnostic>& diagnostics) {
  return Parser(file, diagnostics).Parse(text, file);
}

PipelineSpec ParsePipelineFile(const fs::path& file, std::vector<Diagnostic>& diagnostics) {
  std::string text;
  try {
    text = ReadFile(file, kMaxPipelineBytes);
  } catch (const std::exception& e) {
    std::string why = e.what();
    const std::string prefix = file.string() + ": ";
    if (why.rfind(prefix, 0) == 0) why = why.substr(prefix.size());
    diagnostics.push_back({file.string(), {}, "cannot read the pipeline: " + why, {}});
    PipelineSpec spec;
    spec.file = file;
    return spec;
  }
  return ParsePipelineText(text, file, diagnostics);
}

}  // namespace mimic
