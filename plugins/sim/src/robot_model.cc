#include "robot_model.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <sstream>

#include <console_bridge/console.h>
#include <mimic/error.h>
#include <mimic/files.h>
#include <urdf_parser/urdf_parser.h>

namespace mimic::sim {

namespace fs = std::filesystem;

int RobotModel::FindLink(const std::string& name) const {
  for (size_t i = 0; i < links.size(); ++i) {
    if (links[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int RobotModel::FindJoint(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<int> RobotModel::MovableJoints() const {
  std::vector<int> out;
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].kind != JointKind::kFixed) out.push_back(static_cast<int>(i));
  }
  return out;
}

std::vector<int> RobotModel::DrivableJoints() const {
  std::vector<int> out;
  for (int j : MovableJoints()) {
    if (joints[j].mimic_leader < 0) out.push_back(j);
  }
  return out;
}

std::vector<Eigen::Isometry3d> RobotModel::LinkPoses(const std::vector<double>& q) const {
  std::vector<Eigen::Isometry3d> poses(links.size(), Eigen::Isometry3d::Identity());
  for (size_t i = 0; i < joints.size(); ++i) {
    const JointModel& j = joints[i];
    Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
    const double x = i < q.size() ? q[i] : 0.0;
    if (j.kind == JointKind::kRevolute || j.kind == JointKind::kContinuous) {
      motion.linear() = Eigen::AngleAxisd(x, j.axis).toRotationMatrix();
    } else if (j.kind == JointKind::kPrismatic) {
      motion.translation() = x * j.axis;
    }
    poses[j.child_link] = poses[j.parent_link] * j.origin * motion;
  }
  return poses;
}

double DefaultEffort(const RobotModel& model, int joint) {
  constexpr double kG = 9.81;
  const JointModel& j = model.joints[joint];
  const std::vector<Eigen::Isometry3d> poses = model.LinkPoses({});
  const Eigen::Vector3d pivot = (poses[j.parent_link] * j.origin).translation();
  double load = 0.0;
  for (size_t l = 1; l < model.links.size(); ++l) {
    // Is link l carried by the joint (its child or below it)?
    int k = static_cast<int>(l);
    while (k > 0 && k != j.child_link) k = model.joints[model.links[k].parent_joint].parent_link;
    if (k != j.child_link) continue;
    const LinkModel& link = model.links[l];
    const double mass = link.mass > 0.0 ? link.mass : 1e-3;
    if (j.kind == JointKind::kPrismatic) {
      load += mass * kG;
    } else {
      load += mass * kG * ((poses[l] * link.inertial).translation() - pivot).norm();
    }
  }
  return std::max(1.0, 2.0 * load);
}

namespace {

// urdfdom reports its reasons through console_bridge (and sometimes drops an element it could
// not parse and goes on); catch them to word the error ourselves.
class CollectingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) messages.push_back(text);
  }
  std::vector<std::string> messages;
};

Eigen::Isometry3d ToIsometry(const urdf::Pose& pose) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  t.linear() =
      Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
          .normalized()
          .toRotationMatrix();
  return t;
}

std::string Number(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

// Beyond these a link is not a part of an arm (the heaviest industrial arms weigh ~4 t in all).
constexpr double kMaxMass = 1e5;     // kg
constexpr double kHeavyLink = 1e3;   // kg: above it, a warning
constexpr double kMaxInertia = 1e5;  // kg m^2

// urdfdom requires <limit effort velocity>; a URDF that leaves effort (or velocity) out is
// read as 0, which the model then fills in (DefaultEffort; a velocity of 1).
std::string AddMissingLimitAttributes(const std::string& text) {
  static const std::regex limit(R"(<limit\b[^>]*>)");
  std::string out;
  out.reserve(text.size() + 64);
  auto begin = std::sregex_iterator(text.begin(), text.end(), limit);
  size_t last = 0;
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    const std::smatch& m = *it;
    std::string tag = m.str();
    std::string extra;
    static const std::regex effort(R"(\beffort\s*=)"), velocity(R"(\bvelocity\s*=)");
    if (!std::regex_search(tag, effort)) extra += " effort=\"0\"";
    if (!std::regex_search(tag, velocity)) extra += " velocity=\"0\"";
    out.append(text, last, m.position() - last);
    out += extra.empty() ? tag : tag.substr(0, 6) + extra + tag.substr(6);
    last = m.position() + m.length();
  }
  out.append(text, last, std::string::npos);
  return out;
}

// The text with its XML comments blanked out (newlines kept, so that positions keep their line).
std::string WithoutComments(std::string text) {
  for (size_t a = 0; (a = text.find("<!--", a)) != std::string::npos;) {
    size_t b = text.find("-->", a + 4);
    b = b == std::string::npos ? text.size() : b + 3;
    for (size_t i = a; i < b; ++i) {
      if (text[i] != '\n') text[i] = ' ';
    }
    a = b;
  }
  return text;
}

size_t LineOf(const std::string& text, size_t pos) {
  return 1 + static_cast<size_t>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

// A xacro file, or a URDF with xacro left in it (a file expanded by hand, or half): what to do,
// or "". An expanded URDF may keep the xmlns:xacro attribute; only elements and ${...} / $(...)
// are xacro's.
std::string XacroLeftover(const std::string& text) {
  std::string t = WithoutComments(text);
  // urdfdom reads no <gazebo> nor <ros2_control> block: what is left in them is no matter here.
  for (const char* tag : {"gazebo", "ros2_control"}) {
    const std::string open = std::string("<") + tag, close = std::string("</") + tag + ">";
    for (size_t a = 0; (a = t.find(open, a)) != std::string::npos;) {
      const char after = a + open.size() < t.size() ? t[a + open.size()] : '>';
      if (after != '>' && after != ' ' && after != '\n' && after != '\t' && after != '/') {
        a += open.size();
        continue;
      }
      const size_t b = t.find(close, a);
      const size_t end = b == std::string::npos ? t.size() : b + close.size();
      for (size_t i = a; i < end; ++i) {
        if (t[i] != '\n') t[i] = ' ';
      }
      a = end;
    }
  }
  const std::string how = "expand it to a URDF first (ROS: `xacro FILE > arm.urdf`)";
  if (const size_t at = t.find("<xacro:"); at != std::string::npos) {
    const size_t end = t.find_first_of(" />", at + 1);
    return "line " + std::to_string(LineOf(t, at)) + ": <" + t.substr(at + 1, end - at - 1) +
           "> is a xacro element: this is a xacro file, not a URDF; " + how;
  }
  for (const char* open : {"${", "$("}) {
    if (const size_t at = t.find(open); at != std::string::npos) {
      const size_t close = t.find(open[1] == '{' ? '}' : ')', at);
      const std::string expr = t.substr(at, close == std::string::npos ? 24 : close + 1 - at);
      return "line " + std::to_string(LineOf(t, at)) + ": '" + expr +
             "' is a xacro expression left in it; " + how;
    }
  }
  return "";
}

// Revolute and prismatic joints' <limit lower upper>: the URDF format reads a missing one as 0.
// Both missing leave a joint that cannot move (an error); one, a warning that says 0 was taken.
void CheckLimitBounds(const std::string& text, std::vector<std::string>& errors, std::vector<std::string>& warnings) {
  // Plain searches (std::regex recurses per character: a long match would overflow the stack);
  // the regexes below see one opening tag each.
  static const std::regex name(R"(\bname\s*=\s*["']([^"']*)["'])"), type(R"(\btype\s*=\s*["']([^"']*)["'])");
  static const std::regex lower(R"(\blower\s*=)"), upper(R"(\bupper\s*=)");
  const std::string t = WithoutComments(text);
  const auto tag_at = [&](size_t at) {  // the tag that opens at `at`, at most 4096 characters
    const size_t end = t.find('>', at);
    return end == std::string::npos || end - at > 4096 ? std::string() : t.substr(at, end + 1 - at);
  };
  for (size_t at = 0; (at = t.find("<joint", at)) != std::string::npos; at += 6) {
    const std::string head = tag_at(at);
    std::smatch n, k;
    if (head.empty() || !std::regex_search(head, k, type) || (k[1] != "revolute" && k[1] != "prismatic")) continue;
    const size_t close = t.find("</joint>", at), next = t.find("<joint", at + 6);
    const size_t limit_at = t.find("<limit", at);
    if (limit_at == std::string::npos || limit_at > close || limit_at > next) continue;  // no <limit>: urdfdom says so
    const std::string tag = tag_at(limit_at);
    const std::string joint_name = std::regex_search(head, n, name) ? n[1].str() : "?";
    const bool has_lower = std::regex_search(tag, lower), has_upper = std::regex_search(tag, upper);
    const std::string where = "joint '" + joint_name + "' (line " + std::to_string(LineOf(t, limit_at)) + ")";
    if (!has_lower && !has_upper) {
      errors.push_back(where + ": its <limit> gives neither lower nor upper, so the " + k[1].str() +
                       " joint could not move (the URDF format reads both as 0): give its range");
    } else if (!has_lower || !has_upper) {
      warnings.push_back(where + ": its <limit> gives no '" + std::string(has_lower ? "upper" : "lower") +
                         "': 0 is taken, as the URDF format says");
    }
  }
}

// `text` with its %XX escapes decoded (RFC 3986); as it is when it holds none, or a bad one.
std::string PercentDecoded(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '%' && i + 2 < text.size() && std::isxdigit(static_cast<unsigned char>(text[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(text[i + 2]))) {
      out += static_cast<char>(std::stoi(text.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += text[i];
    }
  }
  return out;
}

// The <name> of a package.xml, or empty.
std::string PackageXmlName(const fs::path& xml) {
  std::ifstream in(xml);
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string text = buffer.str();
  for (size_t a; (a = text.find("<!--")) != std::string::npos;) {
    const size_t b = text.find("-->", a);
    text.erase(a, b == std::string::npos ? std::string::npos : b + 3 - a);
  }
  const size_t open = text.find("<name>");
  if (open == std::string::npos) return "";
  const size_t close = text.find("</name>", open);
  if (close == std::string::npos) return "";
  std::string name = text.substr(open + 6, close - open - 6);
  const auto space = [](unsigned char c) { return std::isspace(c); };
  name.erase(name.begin(), std::find_if_not(name.begin(), name.end(), space));
  name.erase(std::find_if_not(name.rbegin(), name.rend(), space).base(), name.end());
  return name;
}

// Package name -> folder, as ROS finds packages (see PackagePaths). Scanned on first use.
class PackageIndex {
 public:
  explicit PackageIndex(const PackagePaths& paths) : paths_(paths) {}

  // The package's folder, or empty; `how` tells how it was found.
  fs::path Find(const std::string& name, std::string& how) {
    if (auto it = paths_.packages.find(name); it != paths_.packages.end()) {
      how = "the 'packages' map";
      return it->second;
    }
    if (!scanned_) Scan();
    if (auto it = by_xml_.find(name); it != by_xml_.end()) {
      how = "its package.xml";
      return it->second;
    }
    std::error_code ec;
    for (const fs::path& dir : paths_.package_dirs) {
      const fs::path candidate = dir.filename() == name ? dir : dir / name;
      if (fs::is_directory(candidate, ec)) {
        how = "its folder's name";
        return candidate;
      }
    }
    return {};
  }

 private:
  void Scan() {
    scanned_ = true;
    for (const fs::path& dir : paths_.package_dirs) Visit(dir, 0);
  }
  void Visit(const fs::path& dir, int depth) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return;
    for (const char* ignore : {"CATKIN_IGNORE", "COLCON_IGNORE", "AMENT_IGNORE"}) {
      if (fs::exists(dir / ignore, ec)) return;
    }
    if (fs::is_regular_file(dir / "package.xml", ec)) {
      const std::string name = PackageXmlName(dir / "package.xml");
      if (!name.empty()) by_xml_.emplace(name, dir);  // the first found wins, as in ROS
      return;                                         // packages do not nest
    }
    if (depth >= 8) return;  // symbolic link loops end here
    fs::directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec);
    std::vector<fs::path> children;
    for (; !ec && it != fs::directory_iterator(); it.increment(ec)) {
      const std::string leaf = it->path().filename().string();
      if (leaf.empty() || leaf[0] == '.') continue;
      if (it->is_directory(ec)) children.push_back(it->path());
    }
    std::sort(children.begin(), children.end());  // the same answer on every file system
    for (const fs::path& child : children) Visit(child, depth + 1);
  }

  const PackagePaths& paths_;
  bool scanned_ = false;
  std::map<std::string, fs::path> by_xml_;
};

struct MeshEntry {
  std::shared_ptr<const Mesh> mesh;
  std::string error;  // why it could not be read
};

class Reader {
 public:
  Reader(const fs::path& file, const PackagePaths& packages, bool load_meshes)
      : file_(file), packages_(packages), index_(packages_), load_meshes_(load_meshes) {}

  [[noreturn]] void Fail(const std::string& why) const {
    throw Error("URDF " + file_.string() + ": " + why);
  }

  // The file a mesh URI names; empty (and a problem recorded) if it is missing or unreadable.
  // URIs may be percent-encoded (exporters write "My%20Robot"): a name that is not found as
  // written is tried decoded. Gazebo's model://NAME/... is looked up as package://NAME/... is.
  fs::path ResolveUri(const std::string& uri, const std::string& where) {
    const std::vector<std::string> before = problems_;
    fs::path p = ResolveOne(uri, where);
    const std::string decoded = PercentDecoded(uri);
    if (!p.empty() || decoded == uri) return p;
    std::vector<std::string> as_written = problems_;
    problems_ = before;
    p = ResolveOne(decoded, where);
    if (p.empty()) problems_ = std::move(as_written);  // not there decoded either: say what the URI says
    return p;
  }

  fs::path ResolveOne(const std::string& uri, const std::string& where) {
    const std::string kPackage = "package://", kModel = "model://", kFile = "file://";
    std::error_code ec;
    fs::path p;
    if (uri.rfind(kPackage, 0) == 0 || uri.rfind(kModel, 0) == 0) {
      const std::string rest = uri.substr(uri.rfind(kPackage, 0) == 0 ? kPackage.size() : kModel.size());
      const size_t slash = rest.find('/');
      const std::string package = rest.substr(0, slash);
      const std::string inside = slash == std::string::npos ? "" : rest.substr(slash + 1);
      std::string how;
      const fs::path folder = index_.Find(package, how);
      if (folder.empty()) {
        std::string dirs;
        for (const fs::path& d : packages_.package_dirs) dirs += (dirs.empty() ? "" : ", ") + d.string();
        problems_.push_back(
            where + ": mesh '" + uri + "' not found: package '" + package + "' is not in " +
            (packages_.package_dirs.empty() && packages_.packages.empty()
                 ? std::string("any package folder (set package_dirs or packages)")
                 : "the package folders (no package.xml names it and no folder is called so, "
                   "searched recursively under " + (dirs.empty() ? std::string("(none)") : dirs) +
                       ")"));
        return {};
      }
      p = folder / inside;
      if (!fs::is_regular_file(p, ec)) {
        problems_.push_back(where + ": mesh '" + uri + "' not found: package '" + package +
                            "' is at " + folder.string() + " (found by " + how +
                            "), but the file is missing there (tried " + p.string() + ")");
        return {};
      }
    } else {
      p = uri.rfind(kFile, 0) == 0 ? fs::path(uri.substr(kFile.size())) : fs::path(uri);
      if (p.is_relative()) p = file_.parent_path() / p;
      if (!fs::is_regular_file(p, ec)) {
        problems_.push_back(where + ": mesh file '" + uri + "' not found (tried " + p.string() + ")");
        return {};
      }
    }
    std::ifstream probe(p, std::ios::binary);
    if (!probe) {
      problems_.push_back(where + ": mesh file '" + uri + "' at " + p.string() +
                          " cannot be opened: " + std::strerror(errno));
      return {};
    }
    return p;
  }

  // Reads geometry `g`. Returns false if it names a mesh that cannot be used; `why` says why
  // (empty when the file itself is missing: that is recorded in problems_).
  bool ReadGeometry(const urdf::GeometrySharedPtr& g, const urdf::Pose& origin,
                    const std::string& where, Geometry& out, std::string& why) {
    if (!g) Fail(where + " has no geometry");
    out.origin = ToIsometry(origin);
    switch (g->type) {
      case urdf::Geometry::BOX: {
        const auto& b = static_cast<const urdf::Box&>(*g);
        out.shape.kind = Shape::Kind::kBox;
        out.shape.size = Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
        break;
      }
      case urdf::Geometry::SPHERE: {
        const double r = static_cast<const urdf::Sphere&>(*g).radius;
        out.shape.kind = Shape::Kind::kSphere;
        out.shape.size = Eigen::Vector3d(r, r, r);
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& c = static_cast<const urdf::Cylinder&>(*g);
        out.shape.kind = Shape::Kind::kCylinder;
        out.shape.size = Eigen::Vector3d(c.radius, c.radius, c.length);
        break;
      }
      case urdf::Geometry::MESH: {
        const auto& m = static_cast<const urdf::Mesh&>(*g);
        const fs::path path = ResolveUri(m.filename, where);
        if (path.empty()) return false;
        out.shape.kind = Shape::Kind::kMesh;
        out.shape.mesh_file = path.string();
        if (!load_meshes_) return true;
        const Eigen::Vector3d scale(m.scale.x, m.scale.y, m.scale.z);
        const std::string key = path.string() + "|" + Number(scale.x()) + "," +
                                Number(scale.y()) + "," + Number(scale.z());
        auto it = meshes_.find(key);
        if (it == meshes_.end()) {
          MeshEntry entry;
          try {
            entry.mesh = LoadMeshFile(path, scale);
          } catch (const Error& e) {
            entry.error = e.what();
          }
          it = meshes_.emplace(key, std::move(entry)).first;
        }
        if (!it->second.mesh) {
          why = it->second.error;
          return false;
        }
        out.shape.mesh = it->second.mesh;
        break;
      }
    }
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(out.shape.size[i]) || out.shape.size[i] < 0.0) {
        Fail(where + ": size " + Number(out.shape.size[i]) + " is not a length");
      }
    }
    return true;
  }

  void CheckInertial(const urdf::Inertial& in, const std::string& where, LinkModel& out) {
    if (!std::isfinite(in.mass)) Fail(where + ": mass " + Number(in.mass) + " is not finite");
    if (in.mass < 0.0) Fail(where + ": negative mass " + Number(in.mass) + " kg");
    if (in.mass > kMaxMass) {
      Fail(where + ": mass " + Number(in.mass) + " kg is beyond physical sense for a link (> " +
           Number(kMaxMass) + " kg)");
    }
    const std::pair<const char*, double> entries[] = {{"ixx", in.ixx}, {"ixy", in.ixy},
                                                      {"ixz", in.ixz}, {"iyy", in.iyy},
                                                      {"iyz", in.iyz}, {"izz", in.izz}};
    bool all_zero = true;
    for (const auto& [name, value] : entries) {
      if (!std::isfinite(value)) Fail(where + ": inertia " + name + " " + Number(value) + " is not finite");
      if (std::fabs(value) > kMaxInertia) {
        Fail(where + ": inertia " + name + " " + Number(value) +
             " kg m^2 is beyond physical sense for a link (|I| > " + Number(kMaxInertia) + ")");
      }
      all_zero &= value == 0.0;
    }
    for (const auto& [name, value] : {entries[0], entries[3], entries[5]}) {
      if (value < 0.0) Fail(where + ": inertia " + name + " " + Number(value) + " is negative");
    }
    if (all_zero && in.mass > 0.0) {
      out_warnings_.push_back(where + ": the inertia is all zero; the floor of 1e-05 kg m^2 per "
                              "principal axis is used");
    }
    // A link heavier than a car (the heaviest industrial arms weigh a few tonnes in all) is most
    // likely an export in grams, or a unit slip: simulated as given, with a warning.
    if (in.mass > kHeavyLink) {
      out_warnings_.push_back(where + ": mass " + Number(in.mass) + " kg is more than a link of an arm weighs (" +
                              Number(kHeavyLink) + " kg): grams written as kilograms? (default efforts and "
                              "the dynamics follow it)");
    }
    out.mass = in.mass;
    out.inertial = ToIsometry(in.origin);
    out.inertia << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  }

  LinkModel ReadLink(const urdf::Link& link) {
    LinkModel out;
    out.name = link.name;
    const std::string where = "link '" + link.name + "'";
    if (link.inertial) CheckInertial(*link.inertial, where, out);
    bool visual_lost = false;
    Eigen::Vector4f lost_rgba(0.7f, 0.7f, 0.7f, 1.0f);
    for (size_t i = 0; i < link.visual_array.size(); ++i) {
      const urdf::VisualSharedPtr& v = link.visual_array[i];
      const std::string place = where + " visual " + std::to_string(i);
      Geometry g;
      std::string why;
      if (v->material) {
        const urdf::Color& c = v->material->color;
        g.rgba = Eigen::Vector4f(c.r, c.g, c.b, c.a);
      }
      if (!ReadGeometry(v->geometry, v->origin, place, g, why)) {
        if (!why.empty()) {
          out_warnings_.push_back(place + ": " + why + "; the link is drawn with its collision shapes");
          visual_lost = true;
          lost_rgba = g.rgba;
        }
        continue;
      }
      out.visuals.push_back(std::move(g));
    }
    for (size_t i = 0; i < link.collision_array.size(); ++i) {
      const urdf::CollisionSharedPtr& c = link.collision_array[i];
      const std::string place = where + " collision " + std::to_string(i);
      Geometry g;
      std::string why;
      if (!ReadGeometry(c->geometry, c->origin, place, g, why)) {
        if (!why.empty()) problems_.push_back(place + ": " + why);
        continue;
      }
      out.collisions.push_back(std::move(g));
    }
    if (visual_lost) {
      for (Geometry g : out.collisions) {
        g.rgba = lost_rgba;
        out.visuals.push_back(std::move(g));
      }
      if (out.collisions.empty()) {  // nothing to draw it with: a 2 cm box at its origin
        Geometry box;
        box.shape.size = Eigen::Vector3d::Constant(0.02);
        box.rgba = lost_rgba;
        out.visuals.push_back(box);
      }
    }
    return out;
  }

  JointModel ReadJoint(const urdf::Joint& joint) {
    JointModel out;
    out.name = joint.name;
    const std::string where = "joint '" + joint.name + "'";
    switch (joint.type) {
      case urdf::Joint::FIXED: out.kind = JointKind::kFixed; break;
      case urdf::Joint::REVOLUTE: out.kind = JointKind::kRevolute; break;
      case urdf::Joint::CONTINUOUS: out.kind = JointKind::kContinuous; break;
      case urdf::Joint::PRISMATIC: out.kind = JointKind::kPrismatic; break;
      case urdf::Joint::FLOATING: Fail(where + ": floating joints are not supported");
      case urdf::Joint::PLANAR: Fail(where + ": planar joints are not supported");
      default: Fail(where + ": unknown joint type");
    }
    out.origin = ToIsometry(joint.parent_to_joint_origin_transform);
    if (out.kind != JointKind::kFixed) {
      const Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
      if (!(axis.norm() >= 1e-9)) Fail(where + ": the axis is zero");
      out.axis = axis.normalized();
    }
    if (out.kind == JointKind::kRevolute || out.kind == JointKind::kPrismatic) {
      if (!joint.limits) Fail(where + ": a " + (out.kind == JointKind::kRevolute ? "revolute" : "prismatic") + " joint needs <limit lower upper effort velocity>");
      out.lower = joint.limits->lower;
      out.upper = joint.limits->upper;
      if (!std::isfinite(out.lower) || !std::isfinite(out.upper)) {
        Fail(where + ": limits [" + Number(out.lower) + ", " + Number(out.upper) + "] are not finite");
      }
      if (!(out.lower <= out.upper)) {
        Fail(where + ": limit lower " + std::to_string(out.lower) + " is above upper " +
             std::to_string(out.upper));
      }
    }
    if (joint.limits) {
      out.max_velocity = std::isfinite(joint.limits->velocity) ? joint.limits->velocity : 0.0;
      out.max_effort = std::isfinite(joint.limits->effort) ? joint.limits->effort : 0.0;
    }
    if (joint.dynamics) out.damping = joint.dynamics->damping;
    return out;
  }

  // <mimic> followers: leader indices, with chains composed; a leader that is missing, fixed or
  // in a cycle is an error.
  void ResolveMimics(const urdf::ModelInterface& urdf, RobotModel& model) {
    for (size_t i = 0; i < model.joints.size(); ++i) {
      const urdf::JointConstSharedPtr j = urdf.getJoint(model.joints[i].name);
      if (!j || !j->mimic || model.joints[i].kind == JointKind::kFixed) continue;
      const std::string where = "joint '" + j->name + "': <mimic joint='" + j->mimic->joint_name + "'>";
      const int leader = model.FindJoint(j->mimic->joint_name);
      if (leader < 0) Fail(where + " names a joint the URDF does not have");
      if (model.joints[leader].kind == JointKind::kFixed) Fail(where + " names a fixed joint");
      if (leader == static_cast<int>(i)) Fail(where + " names itself");
      if (!std::isfinite(j->mimic->multiplier) || !std::isfinite(j->mimic->offset)) {
        Fail(where + ": multiplier and offset must be finite");
      }
      model.joints[i].mimic_leader = leader;
      model.joints[i].mimic_multiplier = j->mimic->multiplier;
      model.joints[i].mimic_offset = j->mimic->offset;
    }
    for (JointModel& joint : model.joints) {
      std::set<int> seen;
      while (joint.mimic_leader >= 0 && model.joints[joint.mimic_leader].mimic_leader >= 0) {
        if (!seen.insert(joint.mimic_leader).second) Fail("joint '" + joint.name + "': its <mimic> chain is a cycle");
        const JointModel& mid = model.joints[joint.mimic_leader];
        joint.mimic_offset += joint.mimic_multiplier * mid.mimic_offset;
        joint.mimic_multiplier *= mid.mimic_multiplier;
        joint.mimic_leader = mid.mimic_leader;
      }
    }
  }

  urdf::ModelInterfaceSharedPtr Parse(std::vector<std::string>& leftover) {
    // ReadFile says what the path is when it is no file (a folder, a FIFO, /dev/zero) and bounds
    // the size; a URDF of a real arm is well under a megabyte.
    if (const std::string why = WhyNotAFile(file_); !why.empty()) Fail(why);
    std::string content;
    try {
      content = ReadFile(file_, kMaxJsonBytes);
    } catch (const Error& e) {
      std::string why = e.what();
      const std::string prefix = file_.string() + ": ";
      if (why.rfind(prefix, 0) == 0) why = why.substr(prefix.size());
      Fail(why);
    }
    if (content.find("<robot") == std::string::npos) {
      Fail("not a URDF: it has no <robot> element (a URDF is the XML file of the arm's links and joints)");
    }
    if (const std::string x = XacroLeftover(content); !x.empty()) Fail(x);
    {
      std::vector<std::string> errors;
      CheckLimitBounds(content, errors, limit_warnings_);
      if (!errors.empty()) Fail(errors.front());
    }
    std::stringstream text;
    text << content;

    urdf::ModelInterfaceSharedPtr urdf;
    CollectingHandler handler;
    {
      static std::mutex mutex;  // console_bridge's handler is process-wide
      std::lock_guard<std::mutex> lock(mutex);
      console_bridge::useOutputHandler(&handler);
      try {
        // TinyXML 2.6.2 (under urdfdom) steps over a UTF-8 lead byte's length without looking
        // for the terminator, so a file that ends inside a multi-byte character makes it read on
        // past the text (fuzz_urdf found it: heap-buffer-overflow in TiXmlBase::ReadName). NUL
        // bytes after the text, more than the longest step, stop it where the text ends;
        // parseURDF reads the C string, so the padding changes nothing it parses.
        std::string xml = AddMissingLimitAttributes(text.str());
        xml.append(16, '\0');
        urdf = urdf::parseURDF(xml);
      } catch (const std::exception& e) {
        handler.messages.push_back(e.what());
      }
      console_bridge::restorePreviousOutputHandler();
    }
    if (!urdf) {
      std::string why;
      for (const std::string& m : handler.messages) why += (why.empty() ? "" : "; ") + m;
      Fail(why.empty() ? "urdfdom could not parse it" : why);
    }
    // urdfdom drops an inertial it cannot parse (mass "nan" or "abc") and goes on: refuse it.
    static const std::regex dropped_inertial(R"(Could not parse inertial element for Link \[(.*)\])");
    // It also drops a <visual> or <collision> it cannot parse, and with it the rest of the link
    // (a collision after a bad visual): refuse that too, with urdfdom's reason before it.
    static const std::regex dropped_geometry(R"(Could not parse (visual|collision) element for Link \[(.*)\])");
    std::string inertial_why, last_why;
    for (const std::string& m : handler.messages) {
      std::smatch match;
      if (std::regex_search(m, match, dropped_geometry)) {
        Fail("link '" + match[2].str() + "': its <" + match[1].str() + "> could not be read" +
             (last_why.empty() ? std::string() : " (" + last_why + ")"));
      }
      if (m.find("Could not parse") == std::string::npos) last_why = m;
      if (std::regex_search(m, match, dropped_inertial)) {
        Fail("link '" + match[1].str() + "': its <inertial> is not numbers" +
             (inertial_why.empty() ? std::string() : " (" + inertial_why + ")"));
      }
      if (m.find("Inertial") != std::string::npos || m.find("inertia") != std::string::npos) {
        inertial_why = m;
      } else {
        leftover.push_back(m);
      }
    }
    if (!urdf->getRoot()) Fail("it has no root link");
    return urdf;
  }

  RobotModel Read() {
    std::vector<std::string> leftover;
    const urdf::ModelInterfaceSharedPtr urdf = Parse(leftover);
    const urdf::LinkConstSharedPtr root = urdf->getRoot();

    RobotModel model;
    model.name = urdf->getName();
    model.file = file_;
    for (const std::string& m : leftover) out_warnings_.push_back("urdfdom: " + m);
    for (const std::string& m : limit_warnings_) out_warnings_.push_back(m);
    std::function<void(const urdf::Link&, int)> visit = [&](const urdf::Link& link, int parent_joint) {
      const int index = static_cast<int>(model.links.size());
      model.links.push_back(ReadLink(link));
      model.links.back().parent_joint = parent_joint;
      for (const urdf::JointSharedPtr& j : link.child_joints) {
        JointModel joint = ReadJoint(*j);
        joint.parent_link = index;
        const urdf::LinkSharedPtr child = urdf->links_.count(j->child_link_name)
                                              ? urdf->links_.at(j->child_link_name)
                                              : nullptr;
        if (!child) Fail("joint '" + j->name + "' names child link '" + j->child_link_name + "', which does not exist");
        model.joints.push_back(std::move(joint));
        const int joint_index = static_cast<int>(model.joints.size()) - 1;
        model.joints[joint_index].child_link = static_cast<int>(model.links.size());
        visit(*child, joint_index);
      }
    };
    visit(*root, -1);
    // joints[i] has child links[i + 1] by construction of the depth-first walk.
    for (size_t i = 0; i < model.joints.size(); ++i) {
      if (model.joints[i].child_link != static_cast<int>(i) + 1) Fail("internal: joint order");
    }
    if (!problems_.empty()) FailProblems();
    ResolveMimics(*urdf, model);
    for (size_t i = 0; i < model.joints.size(); ++i) {
      JointModel& j = model.joints[i];
      if (j.kind == JointKind::kFixed || j.max_effort > 0.0) continue;
      j.max_effort = DefaultEffort(model, static_cast<int>(i));
      j.effort_source = EffortSource::kDefault;
      out_warnings_.push_back("joint '" + j.name + "': the URDF gives no effort limit; using " +
                              Number(std::round(j.max_effort * 100) / 100) +
                              (j.kind == JointKind::kPrismatic ? " N" : " N m") +
                              " (twice the gravity load of the links it carries, at least 1)");
    }
    model.warnings = std::move(out_warnings_);
    return model;
  }

  [[noreturn]] void FailProblems() const {
    if (problems_.size() == 1) Fail(problems_[0]);
    std::string text = std::to_string(problems_.size()) + " files named by it are missing or unreadable:";
    for (const std::string& p : problems_) text += "\n  " + p;
    Fail(text);
  }

  // For CheckUrdfFiles: the problems, without failing on them.
  std::vector<std::string> Check() {
    std::vector<std::string> out;
    try {
      std::vector<std::string> leftover;
      const urdf::ModelInterfaceSharedPtr urdf = Parse(leftover);
      // What building would refuse in a joint (a floating or planar one, a zero axis, limits).
      for (const auto& [name, joint] : urdf->joints_) ReadJoint(*joint);
      for (const auto& [name, link] : urdf->links_) {
        for (size_t i = 0; i < link->visual_array.size(); ++i) {
          const auto& v = link->visual_array[i];
          if (v->geometry && v->geometry->type == urdf::Geometry::MESH) {
            ResolveUri(static_cast<const urdf::Mesh&>(*v->geometry).filename,
                       "link '" + name + "' visual " + std::to_string(i));
          }
        }
        for (size_t i = 0; i < link->collision_array.size(); ++i) {
          const auto& c = link->collision_array[i];
          if (c->geometry && c->geometry->type == urdf::Geometry::MESH) {
            ResolveUri(static_cast<const urdf::Mesh&>(*c->geometry).filename,
                       "link '" + name + "' collision " + std::to_string(i));
          }
        }
      }
    } catch (const Error& e) {
      out.push_back(e.what());
      return out;
    }
    for (const std::string& p : problems_) out.push_back("URDF " + file_.string() + ": " + p);
    return out;
  }

 private:
  fs::path file_;
  PackagePaths packages_;
  PackageIndex index_;
  bool load_meshes_;
  std::map<std::string, MeshEntry> meshes_;
  std::vector<std::string> problems_;      // missing or unreadable files, reported together
  std::vector<std::string> out_warnings_;  // RobotModel::warnings
  std::vector<std::string> limit_warnings_;  // from CheckLimitBounds, in Parse
};

}  // namespace

RobotModel LoadUrdf(const fs::path& file, const PackagePaths& packages) {
  return Reader(file, packages, true).Read();
}

RobotModel LoadUrdf(const fs::path& file, const std::vector<fs::path>& package_dirs) {
  PackagePaths paths;
  paths.package_dirs = package_dirs;
  return LoadUrdf(file, paths);
}

std::vector<std::string> CheckUrdfFiles(const fs::path& file, const PackagePaths& packages) {
  return Reader(file, packages, false).Check();
}

}  // namespace mimic::sim
