#include "describe.h"

#include <algorithm>
#include <sstream>

#include <mimic/camera.h>
#include <mimic/plugin.h>
#include <mimic/robot.h>

#include "text.h"

namespace mimic {

namespace {

std::string RangeText(const ParamSpec& s) {
  if (!s.min && !s.max) return "";
  std::ostringstream out;
  out.precision(10);
  out << "[";
  if (s.min) out << *s.min; else out << "-inf";
  out << ", ";
  if (s.max) out << *s.max; else out << "inf";
  out << "]";
  return out.str();
}

std::string TypeText(const ParamSpec& s) {
  if (s.type == ParamType::kComponent) {
    return std::string("component(") + ToString(s.component_interface) + ")";
  }
  if (s.type == ParamType::kComponentList) {
    return std::string("list of component(") + ToString(s.component_interface) + ")";
  }
  return ToString(s.type);
}

std::string Num(double x, int digits = 3) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(digits);
  out << x;
  return out.str();
}

}  // namespace

nlohmann::json BuiltJson(const ValidatedPipeline& pipeline, const ComponentSet& components) {
  nlohmann::json out = nlohmann::json::array();
  for (const ResolvedComponent& rc : pipeline.components) {
    Component* c = components.Find(rc.name);
    if (c == nullptr) continue;
    nlohmann::json j = {{"name", rc.name}, {"plugin", rc.kind.info->name},
                        {"interface", ToString(rc.kind.info->interface)}};
    if (auto* robot = dynamic_cast<Robot*>(c)) {
      const RobotInfo info = robot->Info();
      j["command"] = ToString(info.command);
      j["control_period_s"] = info.control_period_s;
      j["end_effector"] = info.end_effector;
      nlohmann::json joints = nlohmann::json::array();
      for (const JointInfo& ji : info.joints) {
        nlohmann::json jj = {{"name", ji.name}, {"type", ToString(ji.type)},
                             {"max_velocity", ji.max_velocity}, {"max_effort", ji.max_effort}};
        if (ji.type != JointType::kContinuous) {
          jj["lower"] = ji.lower;
          jj["upper"] = ji.upper;
        }
        if (!ji.note.empty()) jj["note"] = ji.note;
        joints.push_back(std::move(jj));
      }
      j["joints"] = std::move(joints);
    }
    if (auto* camera = dynamic_cast<Camera*>(c)) {
      const CameraInfo info = camera->Info();
      j["width"] = info.width;
      j["height"] = info.height;
      j["fps"] = info.fps;
      j["live"] = info.live;
    }
    out.push_back(std::move(j));
  }
  return out;
}

std::string DescribeBuilt(const ValidatedPipeline& pipeline, const ComponentSet& components) {
  std::ostringstream s;
  s << pipeline.spec.file.string() << ": " << pipeline.components.size() << " components, built\n";
  for (const nlohmann::json& c : BuiltJson(pipeline, components)) {
    s << "\n" << c["name"].get<std::string>() << "  (" << c["interface"].get<std::string>() << ", "
      << c["plugin"].get<std::string>() << ")\n";
    if (c.contains("joints")) {
      s << "  command " << c["command"].get<std::string>() << ", control period "
        << Num(c["control_period_s"].get<double>(), 4) << " s, tool link '"
        << c["end_effector"].get<std::string>() << "'\n";
      size_t name_w = 5;
      for (const auto& j : c["joints"]) name_w = std::max(name_w, j["name"].get<std::string>().size());
      const auto pad = [](std::string t, size_t w) { return t + std::string(w > t.size() ? w - t.size() : 0, ' '); };
      s << "  " << pad("joint", name_w + 2) << pad("type", 12) << pad("limits", 20) << pad("max speed", 14)
        << "max effort\n";
      for (const auto& j : c["joints"]) {
        const bool prismatic = j["type"] == "prismatic";
        const std::string limits = j.contains("lower")
            ? "[" + Num(j["lower"].get<double>()) + ", " + Num(j["upper"].get<double>()) + "]"
            : "none";
        std::string line = "  " + pad(j["name"].get<std::string>(), name_w + 2) + pad(j["type"].get<std::string>(), 12) +
                           pad(limits, 20) + pad(Num(j["max_velocity"].get<double>()) + (prismatic ? " m/s" : " rad/s"), 14) +
                           Num(j["max_effort"].get<double>(), 2) + (prismatic ? " N" : " N m");
        if (j.contains("note")) line += "  (" + j["note"].get<std::string>() + ")";
        s << line << "\n";
      }
    }
    if (c.contains("width")) {
      s << "  " << c["width"].get<int>() << "x" << c["height"].get<int>() << " px at "
        << Num(c["fps"].get<double>(), 1) << " fps" << (c["live"].get<bool>() ? ", live" : "") << "\n";
    }
  }
  return s.str();
}

std::string DescribeSchema(const ParamSchema& schema) {
  if (schema.specs().empty()) return "  (no parameters)\n";
  size_t name_w = 4, type_w = 4, def_w = 7;
  for (const ParamSpec& s : schema.specs()) {
    name_w = std::max(name_w, s.name.size());
    type_w = std::max(type_w, TypeText(s).size());
    def_w = std::max(def_w, s.required() ? 8 : FormatValue(*s.default_value).size());
  }
  std::ostringstream out;
  auto pad = [](const std::string& t, size_t w) { return t + std::string(w - std::min(w, t.size()) + 2, ' '); };
  out << "  " << pad("name", name_w) << pad("type", type_w) << pad("default", def_w) << "details\n";
  for (const ParamSpec& s : schema.specs()) {
    std::string details = s.doc;
    std::string extra;
    if (!s.unit.empty()) extra += "unit " + s.unit;
    if (const std::string r = RangeText(s); !r.empty()) extra += (extra.empty() ? "" : ", ") + std::string("range ") + r;
    if (!s.choices.empty()) extra += (extra.empty() ? "" : ", ") + std::string("one of ") + JoinNames(s.choices);
    if (s.size) extra += (extra.empty() ? "" : ", ") + std::to_string(*s.size) + " elements";
    if (!extra.empty()) details += " (" + extra + ")";
    out << "  " << pad(s.name, name_w) << pad(TypeText(s), type_w)
        << pad(s.required() ? "required" : FormatValue(*s.default_value), def_w) << details << "\n";
  }
  return out.str();
}

nlohmann::json SchemaJson(const ParamSchema& schema) {
  nlohmann::json out = nlohmann::json::array();
  for (const ParamSpec& s : schema.specs()) {
    nlohmann::json p = {{"name", s.name}, {"type", ToString(s.type)}, {"doc", s.doc},
                        {"required", s.required()}};
    if (!s.required()) p["default"] = FormatValue(*s.default_value);
    if (s.min) p["min"] = *s.min;
    if (s.max) p["max"] = *s.max;
    if (!s.unit.empty()) p["unit"] = s.unit;
    if (!s.choices.empty()) p["choices"] = s.choices;
    if (s.size) p["size"] = *s.size;
    if (s.type == ParamType::kComponent || s.type == ParamType::kComponentList) p["interface"] = ToString(s.component_interface);
    out.push_back(std::move(p));
  }
  return out;
}

std::string DescribePlugins(const Registry& registry) {
  std::ostringstream out;
  out << "Search path, in order:\n";
  for (const SearchDir& d : registry.search_path()) {
    std::error_code ec;
    out << "  " << d.dir.string() << "  (" << d.origin
        << (std::filesystem::is_directory(d.dir, ec) ? "" : ", missing") << ")\n";
  }
  out << "\n";
  for (const auto& p : registry.plugins()) {
    out << p->name << " " << p->version << "  (ABI " << kAbiVersion << ", SDK " << p->sdk_version
        << ")  " << p->path.string() << "\n";
    for (Interface i : AllInterfaces()) {
      for (const ComponentInfo& c : p->components) {
        if (c.interface != i) continue;
        const RegisteredComponent* r = registry.Find(c.name);
        const bool shadowed = r == nullptr || r->info != &c;
        out << "  " << ToString(i) << std::string(11 - std::string(ToString(i)).size(), ' ')
            << c.name << std::string(c.name.size() < 18 ? 18 - c.name.size() : 1, ' ')
            << c.summary << (shadowed ? "  [shadowed by an earlier plugin]" : "") << "\n";
      }
    }
    out << "\n";
  }
  if (registry.plugins().empty()) out << "No plugins found.\n\n";
  for (const BrokenPlugin& b : registry.broken()) {
    out << "not loaded: " << b.path.string() << "\n    " << b.reason << "\n";
  }
  out << "Stages (built in):\n";
  for (const StageInfo& s : Stages()) {
    out << "  " << s.name << std::string(s.name.size() < 18 ? 18 - s.name.size() : 1, ' ')
        << s.summary << "\n";
  }
  return out.str();
}

nlohmann::json PluginsJson(const Registry& registry) {
  nlohmann::json out;
  out["search_path"] = nlohmann::json::array();
  for (const SearchDir& d : registry.search_path()) {
    out["search_path"].push_back({{"dir", d.dir.string()}, {"origin", d.origin}});
  }
  out["plugins"] = nlohmann::json::array();
  for (const auto& p : registry.plugins()) {
    nlohmann::json plugin = {{"name", p->name},       {"version", p->version},
                             {"abi", kAbiVersion},    {"sdk_version", p->sdk_version},
                             {"path", p->path.string()}, {"components", nlohmann::json::array()}};
    for (const ComponentInfo& c : p->components) {
      const RegisteredComponent* r = registry.Find(c.name);
      plugin["components"].push_back({{"name", c.name},
                                      {"interface", ToString(c.interface)},
                                      {"summary", c.summary},
                                      {"shadowed", r == nullptr || r->info != &c}});
    }
    out["plugins"].push_back(std::move(plugin));
  }
  out["broken"] = nlohmann::json::array();
  for (const BrokenPlugin& b : registry.broken()) {
    out["broken"].push_back({{"path", b.path.string()}, {"reason", b.reason}});
  }
  out["stages"] = StageNames();
  return out;
}

bool DescribeComponentOrStage(const Registry& registry, const std::string& name, bool json,
                              std::string& out) {
  if (const RegisteredComponent* r = registry.Find(name)) {
    const ComponentInfo& c = *r->info;
    if (json) {
      out = nlohmann::json({{"name", c.name},
                            {"kind", "component"},
                            {"interface", ToString(c.interface)},
                            {"summary", c.summary},
                            {"plugin", r->plugin->name},
                            {"plugin_version", r->plugin->version},
                            {"path", r->plugin->path.string()},
                            {"params", SchemaJson(c.schema)},
                            {"details", c.details}})
                .dump(2) + "\n";
      return true;
    }
    std::ostringstream s;
    s << c.name << "  (" << ToString(c.interface) << ")\n  " << c.summary << "\n\n"
      << "Plugin: " << r->plugin->name << " " << r->plugin->version << "\n"
      << "Library: " << r->plugin->path.string() << "\n"
      << "Built with: mimic SDK " << r->plugin->sdk_version << ", " << r->plugin->compiler
      << "\n\nParameters:\n"
      << DescribeSchema(c.schema);
    if (c.interface == Interface::kTask) {
      const TaskNeeds& n = c.task_needs;
      std::string commands;
      for (CommandKind k : n.commands) commands += (commands.empty() ? "" : ", ") + std::string(ToString(k));
      s << "\nNeeds: camera " << (n.camera ? "yes" : "no") << ", estimator " << (n.estimator ? "yes" : "no")
        << ", demonstration " << (n.demonstration ? "yes" : "no") << "; robot commands: "
        << (commands.empty() ? "any" : commands) << "; joints: " << n.min_joints << " to "
        << (n.max_joints > 0 ? std::to_string(n.max_joints) : "any") << "\n";
    }
    if (!c.details.empty()) s << "\n" << c.details << (c.details.back() == '\n' ? "" : "\n");
    out = s.str();
    return true;
  }
  if (const StageInfo* st = FindStage(name)) {
    if (json) {
      out = nlohmann::json({{"name", st->name},
                            {"kind", "stage"},
                            {"summary", st->summary},
                            {"params", SchemaJson(st->schema)}})
                .dump(2) + "\n";
      return true;
    }
    out = st->name + "  (stage, built in)\n  " + st->summary + "\n\nParameters:\n" +
          DescribeSchema(st->schema);
    return true;
  }
  return false;
}

}  // namespace mimic
