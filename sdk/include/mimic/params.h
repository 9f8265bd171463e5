// Typed parameters and their schema.
//
// Every component and stage declares a ParamSchema: name, type, default (absent = required),
// range, unit, allowed words and a doc line per parameter. The host validates a pipeline's YAML
// against it before anything is built (unknown keys, wrong types, out-of-range values and missing
// required keys are all reported with file:line:column), fills in defaults, resolves relative
// paths against the pipeline file's folder, and hands the component a Params holding exactly the
// schema's keys. `mimic inspect NAME` prints the schema.
//
//   mimic::ParamSchema Schema() {
//     mimic::ParamSchema s;
//     s.Int("width", 64, "image width").Range(8, 4096).Unit("px");
//     s.Double("fov", 60.0, "vertical field of view").Range(1, 179).Unit("deg");
//     s.String("mode", "scripted", "how the hand moves").Choices({"scripted", "random"});
//     s.Path("urdf", "robot model").Required();
//     s.Component("scene", Interface::kRobot, "the arm whose world is rendered");
//     return s;
//   }
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "mimic/interface.h"

namespace mimic {

enum class ParamType {
  kBool,
  kInt,         // 64-bit integer
  kDouble,      // an integer literal is accepted too
  kString,
  kPath,        // a string; relative paths are resolved against the pipeline file's folder
  kDoubleList,  // [1.0, 2.0]; Range applies to every element
  kStringList,
  kComponent,   // the name of another component of the pipeline, of a given interface
  kComponentList,  // names of other components, each of a given interface (a list of strings)
  kPathList,    // [a, b]; each relative path resolved against the pipeline file's folder
  kDoubleMap,   // {name: number, ...}; Range applies to every value. With OrList(), a list of
                // numbers is accepted too (held as a kDoubleList value: Params::IsList)
  kPathMap,     // {name: path, ...}; relative paths resolved against the pipeline file's folder
};

const char* ToString(ParamType type);

using DoubleMap = std::map<std::string, double>;
using StringMap = std::map<std::string, std::string>;
using ParamValue = std::variant<bool, int64_t, double, std::string, std::vector<double>,
                                std::vector<std::string>, DoubleMap, StringMap>;

// Human-readable form of a value, as YAML would spell it ("0.5", "[1, 2]", "\"abc\"",
// "{elbow: 1.87}").
std::string FormatValue(const ParamValue& value);

struct ParamSpec {
  std::string name;
  ParamType type = ParamType::kDouble;
  std::string doc;
  std::optional<ParamValue> default_value;  // nullopt: the key is required
  std::optional<double> min;                // inclusive; numbers and number lists
  std::optional<double> max;                // inclusive
  std::string unit;                         // "px", "rad/s", "1" ...; shown by inspect
  std::vector<std::string> choices;         // allowed words of a kString (empty: any)
  std::optional<size_t> size;               // exact length of a list, if fixed
  Interface component_interface = Interface::kCamera;  // for kComponent and kComponentList
  bool or_list = false;                     // a kDoubleMap that also takes a list of numbers

  bool required() const { return !default_value.has_value(); }

  // Chainable refinements, used right after ParamSchema's adders.
  ParamSpec& Range(double lo, double hi);
  ParamSpec& Min(double lo);
  ParamSpec& Max(double hi);
  ParamSpec& Unit(std::string unit);
  ParamSpec& Choices(std::vector<std::string> words);
  ParamSpec& Size(size_t n);
  ParamSpec& Required();  // drop the default
  ParamSpec& Optional();  // a kComponent or kPath that may be left out (default: empty string)
  ParamSpec& OrList();    // a kDoubleMap that also takes a plain list of numbers
};

class Params;

class ParamSchema {
 public:
  // Each adder appends a spec and returns it for chaining; the reference is valid until the next
  // adder call.
  ParamSpec& Bool(const std::string& name, bool default_value, const std::string& doc);
  ParamSpec& Int(const std::string& name, int64_t default_value, const std::string& doc);
  ParamSpec& Double(const std::string& name, double default_value, const std::string& doc);
  ParamSpec& String(const std::string& name, const std::string& default_value,
                    const std::string& doc);
  ParamSpec& Path(const std::string& name, const std::string& doc);  // required by default
  ParamSpec& DoubleList(const std::string& name, std::vector<double> default_value,
                        const std::string& doc);
  ParamSpec& StringList(const std::string& name, std::vector<std::string> default_value,
                        const std::string& doc);
  ParamSpec& PathList(const std::string& name, const std::string& doc);  // default: empty
  ParamSpec& DoubleMap(const std::string& name, mimic::DoubleMap default_value,
                       const std::string& doc);
  ParamSpec& PathMap(const std::string& name, const std::string& doc);  // default: empty
  ParamSpec& Component(const std::string& name, Interface interface, const std::string& doc);
  // Names of components of `interface` (default: none); the host builds them first.
  ParamSpec& ComponentList(const std::string& name, Interface interface, const std::string& doc);

  const std::vector<ParamSpec>& specs() const { return specs_; }
  const ParamSpec* Find(const std::string& name) const;
  // Every default, plus `overrides` (each checked against its spec: mimic::Error names the key
  // and why). What a plugin's own unit tests build a component from, without a pipeline file.
  class Params Defaults(const std::vector<std::pair<std::string, ParamValue>>& overrides = {}) const;

 private:
  ParamSpec& Add(ParamSpec spec);
  std::vector<ParamSpec> specs_;
};

// A problem with one parameter's value found before anything is built (a file it names is
// missing, a pairing that cannot work): the host reports it at that parameter's line and column.
struct ParamProblem {
  std::string param;    // the parameter's key; empty: the component or stage as a whole
  std::string message;  // what is wrong, naming the value
};

// Why a value does not fit a spec ("must be >= 0, got -1"); empty when it fits.
std::string CheckValue(const ParamSpec& spec, const ParamValue& value);

// The validated values a component is built from: every key of its schema is present (defaults
// filled in), each with the schema's type. Getters throw mimic::Error naming the key on misuse.
class Params {
 public:
  void Set(const std::string& name, ParamValue value);
  bool Has(const std::string& name) const;

  bool GetBool(const std::string& name) const;
  int64_t GetInt(const std::string& name) const;
  double GetDouble(const std::string& name) const;
  const std::string& GetString(const std::string& name) const;
  std::filesystem::path GetPath(const std::string& name) const;
  const std::vector<double>& GetDoubles(const std::string& name) const;
  const std::vector<std::string>& GetStrings(const std::string& name) const;
  std::vector<std::filesystem::path> GetPaths(const std::string& name) const;  // a kPathList
  const DoubleMap& GetDoubleMap(const std::string& name) const;
  const StringMap& GetPathMap(const std::string& name) const;  // values are resolved paths
  // A kDoubleMap declared OrList() that was given as a list: read it with GetDoubles.
  bool IsList(const std::string& name) const;

  const std::map<std::string, ParamValue>& values() const { return values_; }

 private:
  const ParamValue& At(const std::string& name, const char* wanted) const;
  std::map<std::string, ParamValue> values_;
};

}  // namespace mimic
