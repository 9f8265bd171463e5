#include "mimic/params.h"

#include <cmath>
#include <sstream>

#include "mimic/error.h"

namespace mimic {

const char* ToString(ParamType type) {
  switch (type) {
    case ParamType::kBool: return "bool";
    case ParamType::kInt: return "int";
    case ParamType::kDouble: return "double";
    case ParamType::kString: return "string";
    case ParamType::kPath: return "path";
    case ParamType::kDoubleList: return "list of double";
    case ParamType::kStringList: return "list of string";
    case ParamType::kComponent: return "component";
    case ParamType::kComponentList: return "list of component";
    case ParamType::kPathList: return "list of path";
    case ParamType::kDoubleMap: return "map of double";
    case ParamType::kPathMap: return "map of path";
  }
  return "?";
}

namespace {

std::string FormatNumber(double x) {
  std::ostringstream out;
  out.precision(10);
  out << x;
  return out.str();
}

}  // namespace

std::string FormatValue(const ParamValue& value) {
  struct Visitor {
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const { return FormatNumber(d); }
    std::string operator()(const std::string& s) const { return "\"" + s + "\""; }
    std::string operator()(const std::vector<double>& v) const {
      std::string out = "[";
      for (size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + FormatNumber(v[i]);
      return out + "]";
    }
    std::string operator()(const std::vector<std::string>& v) const {
      std::string out = "[";
      for (size_t i = 0; i < v.size(); ++i) out += (i ? ", \"" : "\"") + v[i] + "\"";
      return out + "]";
    }
    std::string operator()(const DoubleMap& m) const {
      std::string out = "{";
      for (const auto& [k, v] : m) out += (out.size() > 1 ? ", " : "") + k + ": " + FormatNumber(v);
      return out + "}";
    }
    std::string operator()(const StringMap& m) const {
      std::string out = "{";
      for (const auto& [k, v] : m) out += (out.size() > 1 ? ", " : "") + k + ": \"" + v + "\"";
      return out + "}";
    }
  };
  return std::visit(Visitor{}, value);
}

ParamSpec& ParamSpec::Range(double lo, double hi) {
  min = lo;
  max = hi;
  return *this;
}
ParamSpec& ParamSpec::Min(double lo) {
  min = lo;
  return *this;
}
ParamSpec& ParamSpec::Max(double hi) {
  max = hi;
  return *this;
}
ParamSpec& ParamSpec::Unit(std::string u) {
  unit = std::move(u);
  return *this;
}
ParamSpec& ParamSpec::Choices(std::vector<std::string> words) {
  choices = std::move(words);
  return *this;
}
ParamSpec& ParamSpec::Size(size_t n) {
  size = n;
  return *this;
}
ParamSpec& ParamSpec::Required() {
  default_value.reset();
  return *this;
}
ParamSpec& ParamSpec::Optional() {
  default_value = std::string();
  return *this;
}
ParamSpec& ParamSpec::OrList() {
  if (type != ParamType::kDoubleMap) throw Error("parameter '" + name + "': OrList() is for a DoubleMap");
  or_list = true;
  return *this;
}

namespace {
ParamSpec MakeSpec(const std::string& name, ParamType type, const std::string& doc,
                   std::optional<ParamValue> default_value) {
  ParamSpec spec;
  spec.name = name;
  spec.type = type;
  spec.doc = doc;
  spec.default_value = std::move(default_value);
  return spec;
}
}  // namespace

ParamSpec& ParamSchema::Add(ParamSpec spec) {
  if (Find(spec.name) != nullptr) throw Error("parameter '" + spec.name + "' declared twice");
  specs_.push_back(std::move(spec));
  return specs_.back();
}

ParamSpec& ParamSchema::Bool(const std::string& name, bool value, const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kBool, doc, ParamValue(value)));
}
ParamSpec& ParamSchema::Int(const std::string& name, int64_t value, const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kInt, doc, ParamValue(value)));
}
ParamSpec& ParamSchema::Double(const std::string& name, double value, const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kDouble, doc, ParamValue(value)));
}
ParamSpec& ParamSchema::String(const std::string& name, const std::string& value,
                               const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kString, doc, ParamValue(value)));
}
ParamSpec& ParamSchema::Path(const std::string& name, const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kPath, doc, std::nullopt));
}
ParamSpec& ParamSchema::DoubleList(const std::string& name, std::vector<double> value,
                                   const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kDoubleList, doc, ParamValue(std::move(value))));
}
ParamSpec& ParamSchema::StringList(const std::string& name, std::vector<std::string> value,
                                   const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kStringList, doc, ParamValue(std::move(value))));
}
ParamSpec& ParamSchema::PathList(const std::string& name, const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kPathList, doc, ParamValue(std::vector<std::string>{})));
}
ParamSpec& ParamSchema::DoubleMap(const std::string& name, mimic::DoubleMap value,
                                  const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kDoubleMap, doc, ParamValue(std::move(value))));
}
ParamSpec& ParamSchema::PathMap(const std::string& name, const std::string& doc) {
  return Add(MakeSpec(name, ParamType::kPathMap, doc, ParamValue(StringMap{})));
}
ParamSpec& ParamSchema::Component(const std::string& name, Interface interface,
                                  const std::string& doc) {
  ParamSpec spec = MakeSpec(name, ParamType::kComponent, doc, std::nullopt);
  spec.component_interface = interface;
  return Add(std::move(spec));
}

ParamSpec& ParamSchema::ComponentList(const std::string& name, Interface interface,
                                      const std::string& doc) {
  ParamSpec spec = MakeSpec(name, ParamType::kComponentList, doc, ParamValue(std::vector<std::string>{}));
  spec.component_interface = interface;
  return Add(std::move(spec));
}

const ParamSpec* ParamSchema::Find(const std::string& name) const {
  for (const ParamSpec& s : specs_) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

namespace {

// `what` names a list element ("element 2 ") or is empty for a single number.
std::string CheckNumber(const ParamSpec& spec, double x, const std::string& what) {
  if (!std::isfinite(x)) return what + "must be finite, got " + FormatNumber(x);
  if (spec.min && x < *spec.min) {
    return what + "must be >= " + FormatNumber(*spec.min) + ", got " + FormatNumber(x);
  }
  if (spec.max && x > *spec.max) {
    return what + "must be <= " + FormatNumber(*spec.max) + ", got " + FormatNumber(x);
  }
  return {};
}

}  // namespace

std::string CheckValue(const ParamSpec& spec, const ParamValue& value) {
  switch (spec.type) {
    case ParamType::kInt:
      if (auto* i = std::get_if<int64_t>(&value)) return CheckNumber(spec, double(*i), "");
      break;
    case ParamType::kDouble:
      if (auto* d = std::get_if<double>(&value)) return CheckNumber(spec, *d, "");
      break;
    case ParamType::kDoubleMap:
      if (auto* m = std::get_if<mimic::DoubleMap>(&value)) {
        for (const auto& [key, x] : *m) {
          std::string why = CheckNumber(spec, x, "'" + key + "' ");
          if (!why.empty()) return why;
        }
        break;
      }
      [[fallthrough]];  // OrList(): a list of numbers
    case ParamType::kDoubleList:
      if (auto* v = std::get_if<std::vector<double>>(&value)) {
        if (spec.size && v->size() != *spec.size) {
          return "list must have " + std::to_string(*spec.size) + " elements, got " +
                 std::to_string(v->size());
        }
        for (size_t i = 0; i < v->size(); ++i) {
          std::string why = CheckNumber(spec, (*v)[i], "element " + std::to_string(i) + " ");
          if (!why.empty()) return why;
        }
      }
      break;
    case ParamType::kStringList:
    case ParamType::kComponentList:
    case ParamType::kPathList:
      if (auto* v = std::get_if<std::vector<std::string>>(&value)) {
        if (spec.size && v->size() != *spec.size) {
          return "list must have " + std::to_string(*spec.size) + " elements, got " +
                 std::to_string(v->size());
        }
      }
      break;
    case ParamType::kString:
      if (auto* s = std::get_if<std::string>(&value); s && !spec.choices.empty()) {
        for (const std::string& c : spec.choices) {
          if (c == *s) return {};
        }
        std::string list;
        for (const std::string& c : spec.choices) list += (list.empty() ? "" : ", ") + c;
        return "must be one of " + list + "; got \"" + *s + "\"";
      }
      break;
    default:
      break;
  }
  return {};
}

Params ParamSchema::Defaults(const std::vector<std::pair<std::string, ParamValue>>& overrides) const {
  Params p;
  for (const ParamSpec& s : specs_) {
    if (s.default_value) p.Set(s.name, *s.default_value);
  }
  for (const auto& [name, value] : overrides) {
    const ParamSpec* spec = Find(name);
    if (spec == nullptr) throw Error("no parameter '" + name + "' in this schema");
    const std::string why = CheckValue(*spec, value);
    if (!why.empty()) throw Error("parameter '" + name + "' " + why);
    p.Set(name, value);
  }
  return p;
}

void Params::Set(const std::string& name, ParamValue value) { values_[name] = std::move(value); }

bool Params::Has(const std::string& name) const { return values_.count(name) != 0; }

const ParamValue& Params::At(const std::string& name, const char* wanted) const {
  auto it = values_.find(name);
  if (it == values_.end()) {
    throw Error("parameter '" + name + "' is not set (asked for a " + wanted +
                "); is it declared in the component's schema?");
  }
  return it->second;
}

namespace {
[[noreturn]] void WrongType(const std::string& name, const char* wanted, const ParamValue& v) {
  throw Error("parameter '" + name + "' is not a " + wanted + ": " + FormatValue(v));
}
}  // namespace

bool Params::GetBool(const std::string& name) const {
  const ParamValue& v = At(name, "bool");
  if (auto* b = std::get_if<bool>(&v)) return *b;
  WrongType(name, "bool", v);
}
int64_t Params::GetInt(const std::string& name) const {
  const ParamValue& v = At(name, "int");
  if (auto* i = std::get_if<int64_t>(&v)) return *i;
  WrongType(name, "int", v);
}
double Params::GetDouble(const std::string& name) const {
  const ParamValue& v = At(name, "double");
  if (auto* d = std::get_if<double>(&v)) return *d;
  if (auto* i = std::get_if<int64_t>(&v)) return static_cast<double>(*i);
  WrongType(name, "double", v);
}
const std::string& Params::GetString(const std::string& name) const {
  const ParamValue& v = At(name, "string");
  if (auto* s = std::get_if<std::string>(&v)) return *s;
  WrongType(name, "string", v);
}
std::filesystem::path Params::GetPath(const std::string& name) const {
  return std::filesystem::path(GetString(name));
}
const std::vector<double>& Params::GetDoubles(const std::string& name) const {
  const ParamValue& v = At(name, "list of double");
  if (auto* l = std::get_if<std::vector<double>>(&v)) return *l;
  WrongType(name, "list of double", v);
}
const std::vector<std::string>& Params::GetStrings(const std::string& name) const {
  const ParamValue& v = At(name, "list of string");
  if (auto* l = std::get_if<std::vector<std::string>>(&v)) return *l;
  WrongType(name, "list of string", v);
}
std::vector<std::filesystem::path> Params::GetPaths(const std::string& name) const {
  const ParamValue& v = At(name, "list of path");
  if (auto* l = std::get_if<std::vector<std::string>>(&v)) return {l->begin(), l->end()};
  WrongType(name, "list of path", v);
}
const DoubleMap& Params::GetDoubleMap(const std::string& name) const {
  const ParamValue& v = At(name, "map of double");
  if (auto* m = std::get_if<DoubleMap>(&v)) return *m;
  WrongType(name, "map of double", v);
}
const StringMap& Params::GetPathMap(const std::string& name) const {
  const ParamValue& v = At(name, "map of path");
  if (auto* m = std::get_if<StringMap>(&v)) return *m;
  WrongType(name, "map of path", v);
}
bool Params::IsList(const std::string& name) const {
  return std::holds_alternative<std::vector<double>>(At(name, "map or list"));
}

}  // namespace mimic
