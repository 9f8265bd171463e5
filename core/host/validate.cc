#include "validate.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <unordered_map>

#include "text.h"

namespace mimic {

namespace fs = std::filesystem;

namespace {

bool ParseInt(const std::string& s, int64_t& out) {
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end;
}

bool ParseDouble(const std::string& s, double& out) {
  if (s == ".inf" || s == "+.inf") return out = INFINITY, true;
  if (s == "-.inf") return out = -INFINITY, true;
  if (s == ".nan") return out = NAN, true;
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

bool ParseBool(const std::string& s, bool& out) {
  static const std::set<std::string> kTrue = {"true", "True", "TRUE", "yes", "Yes", "on", "On"};
  static const std::set<std::string> kFalse = {"false", "False", "FALSE", "no", "No", "off", "Off"};
  if (kTrue.count(s)) return out = true, true;
  if (kFalse.count(s)) return out = false, true;
  return false;
}

std::string Show(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a map";
  return "nothing";
}

// "a camera", "an estimator".
std::string Article(Interface i) {
  const std::string word = ToString(i);
  return (word[0] == 'e' ? "an " : "a ") + word;
}

}  // namespace

std::optional<ParamValue> ConvertParam(const ParamSpec& spec, const YAML::Node& node,
                                       const fs::path& base_dir, std::string& why) {
  const auto fail = [&](const std::string& wanted) -> std::optional<ParamValue> {
    why = "must be " + wanted + ", got " + Show(node);
    return std::nullopt;
  };
  std::optional<ParamValue> value;
  switch (spec.type) {
    case ParamType::kBool: {
      bool b;
      if (!node.IsScalar() || !ParseBool(node.Scalar(), b)) return fail("true or false");
      value = b;
      break;
    }
    case ParamType::kInt: {
      int64_t i;
      if (!node.IsScalar() || !ParseInt(node.Scalar(), i)) return fail("an integer");
      value = i;
      break;
    }
    case ParamType::kDouble: {
      double d;
      if (!node.IsScalar() || !ParseDouble(node.Scalar(), d)) return fail("a number");
      value = d;
      break;
    }
    case ParamType::kString:
    case ParamType::kComponent:
      if (!node.IsScalar()) return fail(spec.type == ParamType::kString ? "a string"
                                                                          : "a component name");
      value = node.Scalar();
      break;
    case ParamType::kPath: {
      if (!node.IsScalar()) return fail("a path");
      const fs::path p(node.Scalar());
      value = (p.empty() || p.is_absolute()) ? p.string() : (base_dir / p).lexically_normal().string();
      break;
    }
    case ParamType::kDoubleList: {
      if (!node.IsSequence()) return fail("a list of numbers");
      std::vector<double> list;
      for (const YAML::Node& item : node) {
        double d;
        if (!item.IsScalar() || !ParseDouble(item.Scalar(), d)) {
          why = "must be a list of numbers, but element " + std::to_string(list.size()) + " is " +
                Show(item);
          return std::nullopt;
        }
        list.push_back(d);
      }
      value = std::move(list);
      break;
    }
    case ParamType::kDoubleMap: {
      if (spec.or_list && node.IsSequence()) {
        ParamSpec as_list = spec;
        as_list.type = ParamType::kDoubleList;
        return ConvertParam(as_list, node, base_dir, why);
      }
      if (!node.IsMap()) {
        return fail(spec.or_list ? "a map {name: number} or a list of numbers"
                                 : "a map {name: number}");
      }
      DoubleMap map;
      for (const auto& item : node) {
        const std::string key = item.first.IsScalar() ? item.first.Scalar() : std::string();
        double d;
        if (key.empty()) {
          why = "must be a map {name: number}, but a key is " + Show(item.first);
          return std::nullopt;
        }
        if (!item.second.IsScalar() || !ParseDouble(item.second.Scalar(), d)) {
          why = "must be a map {name: number}, but '" + key + "' is " + Show(item.second);
          return std::nullopt;
        }
        if (!map.emplace(key, d).second) {
          why = "names '" + key + "' twice";
          return std::nullopt;
        }
      }
      value = std::move(map);
      break;
    }
    case ParamType::kPathMap: {
      if (!node.IsMap()) return fail("a map {name: path}");
      StringMap map;
      for (const auto& item : node) {
        const std::string key = item.first.IsScalar() ? item.first.Scalar() : std::string();
        if (key.empty()) {
          why = "must be a map {name: path}, but a key is " + Show(item.first);
          return std::nullopt;
        }
        if (!item.second.IsScalar() || item.second.Scalar().empty()) {
          why = "must be a map {name: path}, but '" + key + "' is " + Show(item.second);
          return std::nullopt;
        }
        const fs::path p(item.second.Scalar());
        if (!map.emplace(key, p.is_absolute() ? p.string() : (base_dir / p).lexically_normal().string()).second) {
          why = "names '" + key + "' twice";
          return std::nullopt;
        }
      }
      value = std::move(map);
      break;
    }
    case ParamType::kStringList:
    case ParamType::kComponentList:
    case ParamType::kPathList: {
      std::vector<std::string> list;
      if (node.IsScalar()) {
        list.push_back(node.Scalar());  // a single word is a list of one
      } else if (node.IsSequence()) {
        for (const YAML::Node& item : node) {
          if (!item.IsScalar()) {
            why = "must be a list of strings, but element " + std::to_string(list.size()) +
                  " is " + Show(item);
            return std::nullopt;
          }
          list.push_back(item.Scalar());
        }
      } else {
        return fail(spec.type == ParamType::kPathList ? "a list of paths" : "a list of strings");
      }
      if (spec.type == ParamType::kPathList) {
        for (std::string& item : list) {
          const fs::path p(item);
          if (!p.empty() && !p.is_absolute()) item = (base_dir / p).lexically_normal().string();
        }
      }
      value = std::move(list);
      break;
    }
  }
  why = CheckValue(spec, *value);
  if (!why.empty()) return std::nullopt;
  return value;
}

uint64_t DeriveSeed(uint64_t seed, const std::string& name) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
  uint64_t z = seed ^ h;
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

namespace {

class Validator {
 public:
  Validator(const PipelineSpec& spec, const Registry& registry)
      : spec_(spec), registry_(registry), file_(spec.file.string()) {}

  void Error(SourceMark mark, std::string message, std::vector<std::string> notes = {}) {
    diagnostics_.push_back({file_, mark, std::move(message), std::move(notes)});
  }

  std::vector<std::string> ComponentNames() const {
    std::vector<std::string> names;
    for (const ComponentDecl& d : spec_.components) names.push_back(d.name);
    return names;
  }

  const ComponentDecl* Decl(const std::string& name) {
    if (decls_.empty()) {
      for (const ComponentDecl& d : spec_.components) decls_.emplace(d.name, &d);  // the first wins
    }
    const auto it = decls_.find(name);
    return it == decls_.end() ? nullptr : it->second;
  }

  // The interface a declared component will have: its plugin's, else its declared word.
  std::optional<Interface> InterfaceOf(const ComponentDecl& d) const {
    if (const RegisteredComponent* r = registry_.Find(d.plugin)) return r->info->interface;
    return ParseInterface(d.interface_word);
  }

  std::vector<std::string> UnknownPluginNotes() const {
    std::vector<std::string> notes;
    notes.push_back("searched, in order:");
    for (const SearchDir& d : registry_.search_path()) {
      std::error_code ec;
      const bool exists = fs::is_directory(d.dir, ec);
      notes.push_back("  " + d.dir.string() + "  (" + d.origin + (exists ? "" : ", missing") + ")");
    }
    notes.push_back("available: " + JoinNames(registry_.ComponentNames()));
    for (const BrokenPlugin& b : registry_.broken()) {
      notes.push_back("not loaded: " + b.path.string() + ": " + b.reason);
    }
    return notes;
  }

  // Checks `entries` against `schema`; `owner` names the component or stage in messages.
  Params CheckParams(const std::string& owner, const ParamSchema& schema,
                     const std::vector<ParamEntry>& entries, SourceMark owner_mark,
                     std::vector<std::string>* depends_on) {
    Params params;
    std::vector<std::string> keys;
    for (const ParamSpec& s : schema.specs()) keys.push_back(s.name);
    std::set<std::string> given;
    for (const ParamEntry& e : entries) {
      if (!given.insert(e.key).second) {
        Error(e.key_mark, owner + ": parameter '" + e.key + "' is given twice");
        continue;
      }
      const ParamSpec* spec = schema.Find(e.key);
      if (spec == nullptr) {
        Error(e.key_mark, owner + ": unknown parameter '" + e.key + "'" + DidYouMean(e.key, keys),
              {"parameters: " + JoinNames(keys)});
        continue;
      }
      std::string why;
      std::optional<ParamValue> value = ConvertParam(*spec, e.value, spec_.base_dir, why);
      if (!value) {
        std::string message = owner + ": parameter '" + e.key + "' (" + ToString(spec->type) +
                              (spec->unit.empty() ? "" : ", " + spec->unit) + ") " + why;
        Error(e.value_mark, message);
        continue;
      }
      if (spec->type == ParamType::kComponent) {
        const std::string& target = std::get<std::string>(*value);
        if (!target.empty() && !CheckReference(owner, *spec, target, e.value_mark)) continue;
        if (!target.empty() && depends_on) depends_on->push_back(target);
      }
      if (spec->type == ParamType::kComponentList) {
        bool ok = true;
        for (const std::string& target : std::get<std::vector<std::string>>(*value)) {
          ok = CheckReference(owner, *spec, target, e.value_mark) && ok;
          if (depends_on) depends_on->push_back(target);
        }
        if (!ok) continue;
      }
      params.Set(e.key, std::move(*value));
    }
    for (const ParamSpec& s : schema.specs()) {
      if (given.count(s.name)) continue;
      if (s.required()) {
        Error(owner_mark, owner + ": missing required parameter '" + s.name + "' (" +
                              ToString(s.type) + "): " + s.doc);
      } else {
        params.Set(s.name, *s.default_value);
      }
    }
    return params;
  }

  // One diagnostic per problem, at the value of the parameter it names (else at `mark`).
  void Report(const std::string& owner, const std::vector<ParamProblem>& problems,
              const std::vector<ParamEntry>& entries, SourceMark mark) {
    for (const ParamProblem& p : problems) {
      SourceMark at = mark;
      for (const ParamEntry& e : entries) {
        if (e.key == p.param) at = e.value_mark;
      }
      Error(at, owner + ": " + (p.param.empty() ? "" : "parameter '" + p.param + "': ") + p.message);
    }
  }

  bool CheckReference(const std::string& owner, const ParamSpec& spec, const std::string& target,
                      SourceMark mark) {
    const ComponentDecl* d = Decl(target);
    if (d == nullptr) {
      Error(mark, owner + ": parameter '" + spec.name + "' names component '" + target +
                      "', which is not declared" + DidYouMean(target, ComponentNames()),
            {"components: " + JoinNames(ComponentNames())});
      return false;
    }
    const std::optional<Interface> i = InterfaceOf(*d);
    if (i && *i != spec.component_interface) {
      Error(mark, owner + ": parameter '" + spec.name + "' needs " +
                      Article(spec.component_interface) + ", but '" + target + "' is " +
                      Article(*i));
      return false;
    }
    return true;
  }

  void Components(ValidatedPipeline* out) {
    for (const ComponentDecl& d : spec_.components) {
      const std::string owner = "component '" + d.name + "'";
      std::optional<Interface> declared;
      if (!d.interface_word.empty()) {
        declared = ParseInterface(d.interface_word);
        if (!declared) {
          std::vector<std::string> words;
          for (Interface i : AllInterfaces()) words.push_back(ToString(i));
          Error(d.interface_mark,
                owner + ": unknown interface '" + d.interface_word + "'" + DidYouMean(d.interface_word, words),
                {"interfaces: " + JoinNames(words)});
        }
      }
      if (d.plugin.empty()) continue;  // already reported by the parser
      const RegisteredComponent* kind = registry_.Find(d.plugin);
      if (kind == nullptr) {
        Error(d.plugin_mark,
              owner + ": unknown plugin '" + d.plugin + "'" +
                  DidYouMean(d.plugin, registry_.ComponentNames()),
              UnknownPluginNotes());
        continue;
      }
      if (declared && *declared != kind->info->interface) {
        Error(d.plugin_mark, owner + ": plugin '" + d.plugin + "' is " +
                               Article(kind->info->interface) + ", but the component is declared "
                               "as " + Article(*declared));
      }
      ResolvedComponent rc;
      rc.name = d.name;
      rc.kind = *kind;
      rc.seed = DeriveSeed(spec_.seed, d.name);
      const size_t errors_before = diagnostics_.size();
      rc.params = CheckParams(owner, kind->info->schema, d.params, d.params_mark, &rc.depends_on);
      for (const std::string& dep : rc.depends_on) {
        if (dep == d.name) Error(d.mark, owner + " names itself as a dependency");
      }
      if (kind->info->preflight && diagnostics_.size() == errors_before) {
        std::vector<ParamProblem> problems;
        try {
          problems = kind->info->preflight(rc.params);
        } catch (const std::exception& e) {
          problems.push_back({"", e.what()});
        }
        Report(owner + " (" + d.plugin + ")", problems, d.params, d.plugin_mark);
      }
      resolved_.push_back(std::move(rc));
    }
  }

  // Depth-first topological order; a cycle is reported once, with its path.
  void Order(ValidatedPipeline* out) {
    std::unordered_map<std::string, int> state;  // 0 new, 1 on the stack, 2 done
    std::unordered_map<std::string, const ResolvedComponent*> by_name;
    for (const ResolvedComponent& r : resolved_) by_name[r.name] = &r;  // the last wins, as before
    std::vector<std::string> stack;
    std::vector<const ResolvedComponent*> order;
    bool cycle = false;
    std::function<void(const ResolvedComponent&)> visit = [&](const ResolvedComponent& c) {
      if (cycle) return;
      state[c.name] = 1;
      stack.push_back(c.name);
      for (const std::string& dep : c.depends_on) {
        if (dep == c.name) continue;
        const auto found = by_name.find(dep);
        const ResolvedComponent* target = found == by_name.end() ? nullptr : found->second;
        if (target == nullptr) continue;
        if (state[dep] == 1) {
          std::string path;
          auto from = std::find(stack.begin(), stack.end(), dep);
          for (auto it = from; it != stack.end(); ++it) path += *it + " -> ";
          path += dep;
          const ComponentDecl* d = Decl(dep);
          Error(d ? d->mark : SourceMark{}, "components form a cycle: " + path);
          cycle = true;
          return;
        }
        if (state[dep] == 0) visit(*target);
      }
      stack.pop_back();
      state[c.name] = 2;
      order.push_back(&c);
    };
    for (const ResolvedComponent& c : resolved_) {
      if (state[c.name] == 0) visit(c);
    }
    if (out && !cycle) {
      for (const ResolvedComponent* c : order) out->components.push_back(*c);
    }
  }

  void Stages(ValidatedPipeline* out) {
    if (spec_.stages.empty() && diagnostics_.empty()) {
      Error({}, "the pipeline has no stages to run");
    }
    std::set<std::string> named_by_earlier_stages;  // the Path parameters of the stages before
    const auto key = [](const Params& p, const std::string& param) { return p.GetPath(param).lexically_normal().string(); };
    for (const StageDecl& s : spec_.stages) {
      const StageInfo* info = FindStage(s.type);
      if (info == nullptr) {
        Error(s.mark, "unknown stage '" + s.type + "'" + DidYouMean(s.type, StageNames()),
              {"stages: " + JoinNames(StageNames())});
        continue;
      }
      ResolvedStage rs;
      rs.name = s.name;
      rs.info = info;
      rs.seed = DeriveSeed(spec_.seed, "stage:" + s.name);
      const size_t errors_before = diagnostics_.size();
      rs.params = CheckParams("stage '" + s.name + "'", info->schema, s.params, s.params_mark,
                              nullptr);
      for (const ParamEntry& e : s.params) rs.marks[e.key] = e.value_mark;
      rs.mark = s.mark;
      if (info->check && diagnostics_.size() == errors_before) {
        if (kinds_.empty()) {
          for (const ResolvedComponent& c : resolved_) kinds_.emplace(c.name, c.kind.info);
        }
        auto kind_of = [this](const std::string& component) -> const ComponentInfo* {
          const auto it = kinds_.find(component);
          return it == kinds_.end() ? nullptr : it->second;
        };
        // A file or folder an earlier stage names (a collect's `dataset:`, a record's folder) is
        // that stage's to make: a later stage's check that it is not there yet does not count.
        std::vector<ParamProblem> problems = info->check(rs.params, kind_of);
        problems.erase(std::remove_if(problems.begin(), problems.end(),
                                      [&](const ParamProblem& pr) {
                                        const ParamSpec* spec = info->schema.Find(pr.param);
                                        return spec != nullptr && spec->type == ParamType::kPath &&
                                               named_by_earlier_stages.count(key(rs.params, pr.param)) > 0;
                                      }),
                       problems.end());
        Report("stage '" + s.name + "' (" + s.type + ")", problems, s.params, s.mark);
      }
      if (diagnostics_.size() == errors_before) {
        for (const ParamSpec& spec : info->schema.specs()) {
          if (spec.type == ParamType::kPath && rs.params.Has(spec.name) && !rs.params.GetPath(spec.name).empty()) {
            named_by_earlier_stages.insert(key(rs.params, spec.name));
          }
        }
      }
      if (out) out->stages.push_back(std::move(rs));
    }
  }

  std::vector<Diagnostic> Run(ValidatedPipeline* out) {
    Components(out);
    Order(out);
    Stages(out);
    if (out) out->spec = spec_;
    return diagnostics_;
  }

 private:
  const PipelineSpec& spec_;
  const Registry& registry_;
  std::string file_;
  std::vector<Diagnostic> diagnostics_;
  std::vector<ResolvedComponent> resolved_;
  std::unordered_map<std::string, const ComponentDecl*> decls_;
  std::unordered_map<std::string, const ComponentInfo*> kinds_;
};

void EmitValue(YAML::Emitter& out, const ParamValue& value) {
  struct Visitor {
    YAML::Emitter& out;
    void operator()(bool b) const { out << b; }
    void operator()(int64_t i) const { out << i; }
    void operator()(double d) const { out << d; }
    void operator()(const std::string& s) const { out << s; }
    void operator()(const std::vector<double>& v) const {
      out << YAML::Flow << YAML::BeginSeq;
      for (double d : v) out << d;
      out << YAML::EndSeq;
    }
    void operator()(const std::vector<std::string>& v) const {
      out << YAML::Flow << YAML::BeginSeq;
      for (const std::string& s : v) out << s;
      out << YAML::EndSeq;
    }
    void operator()(const DoubleMap& m) const {
      out << YAML::Flow << YAML::BeginMap;
      for (const auto& [k, d] : m) out << YAML::Key << k << YAML::Value << d;
      out << YAML::EndMap;
    }
    void operator()(const StringMap& m) const {
      out << YAML::Flow << YAML::BeginMap;
      for (const auto& [k, s] : m) out << YAML::Key << k << YAML::Value << s;
      out << YAML::EndMap;
    }
  };
  std::visit(Visitor{out}, value);
}

void EmitParams(YAML::Emitter& out, const Params& params) {
  out << YAML::Key << "params" << YAML::Value << YAML::BeginMap;
  for (const auto& [key, value] : params.values()) {
    out << YAML::Key << key << YAML::Value;
    EmitValue(out, value);
  }
  out << YAML::EndMap;
}

}  // namespace

std::vector<Diagnostic> Validate(const PipelineSpec& spec, const Registry& registry,
                                 ValidatedPipeline* out) {
  ValidatedPipeline scratch;
  std::vector<Diagnostic> diagnostics = Validator(spec, registry).Run(&scratch);
  if (diagnostics.empty() && out) *out = std::move(scratch);
  return diagnostics;
}

std::string ResolvedYaml(const ValidatedPipeline& p) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << p.spec.name;
  out << YAML::Key << "seed" << YAML::Value << p.spec.seed;
  if (!p.spec.plugin_path.empty()) {
    out << YAML::Key << "plugin_path" << YAML::Value << YAML::BeginSeq;
    for (const auto& d : p.spec.plugin_path) out << d.string();
    out << YAML::EndSeq;
  }
  out << YAML::Key << "components" << YAML::Value << YAML::BeginMap;
  for (const ResolvedComponent& c : p.components) {
    out << YAML::Key << c.name << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "interface" << YAML::Value << ToString(c.kind.info->interface);
    out << YAML::Key << "plugin" << YAML::Value << c.kind.info->name;
    EmitParams(out, c.params);
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  out << YAML::Key << "stages" << YAML::Value << YAML::BeginSeq;
  for (const ResolvedStage& s : p.stages) {
    out << YAML::BeginMap;
    out << YAML::Key << "stage" << YAML::Value << s.info->name;
    out << YAML::Key << "name" << YAML::Value << s.name;
    EmitParams(out, s.params);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace mimic
