#include "robot_model.h"

#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <sstream>

#include <console_bridge/console.h>
#include <mimic/error.h>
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

namespace {

// urdfdom reports its reasons through console_bridge and returns null; catch them to word the
// error ourselves.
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

class Reader {
 public:
  Reader(const fs::path& file, const std::vector<fs::path>& package_dirs)
      : file_(file), package_dirs_(package_dirs) {}

  [[noreturn]] void Fail(const std::string& why) const {
    throw Error("URDF " + file_.string() + ": " + why);
  }

  fs::path ResolveUri(const std::string& uri, const std::string& where) const {
    const std::string kPackage = "package://", kFile = "file://";
    if (uri.rfind(kPackage, 0) == 0) {
      const std::string rest = uri.substr(kPackage.size());
      const size_t slash = rest.find('/');
      const std::string package = rest.substr(0, slash);
      const std::string inside = slash == std::string::npos ? "" : rest.substr(slash + 1);
      std::string searched;
      for (const fs::path& dir : package_dirs_) {
        for (const fs::path& candidate :
             {dir.filename() == package ? dir / inside : dir / package / inside}) {
          if (fs::exists(candidate)) return candidate;
          searched += " " + candidate.string();
        }
      }
      Fail(where + ": mesh '" + uri + "' not found: package '" + package + "' is not in " +
           (package_dirs_.empty() ? std::string("any package folder (set package_dirs)")
                                  : "the package folders; tried" + searched));
    }
    fs::path p = uri.rfind(kFile, 0) == 0 ? fs::path(uri.substr(kFile.size())) : fs::path(uri);
    if (p.is_relative()) p = file_.parent_path() / p;
    if (!fs::exists(p)) Fail(where + ": mesh file '" + uri + "' not found (looked at " + p.string() + ")");
    return p;
  }

  Geometry ReadGeometry(const urdf::GeometrySharedPtr& g, const urdf::Pose& origin,
                        const std::string& where) {
    if (!g) Fail(where + " has no geometry");
    Geometry out;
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
        const Eigen::Vector3d scale(m.scale.x, m.scale.y, m.scale.z);
        const std::string key = path.string() + "|" + std::to_string(scale.x()) + "," +
                                std::to_string(scale.y()) + "," + std::to_string(scale.z());
        auto it = meshes_.find(key);
        if (it == meshes_.end()) {
          try {
            it = meshes_.emplace(key, LoadMeshFile(path, scale)).first;
          } catch (const Error& e) {
            Fail(where + ": " + e.what());
          }
        }
        out.shape.kind = Shape::Kind::kMesh;
        out.shape.mesh = it->second;
        out.shape.mesh_file = path.string();
        break;
      }
    }
    return out;
  }

  LinkModel ReadLink(const urdf::Link& link) {
    LinkModel out;
    out.name = link.name;
    const std::string where = "link '" + link.name + "'";
    if (link.inertial) {
      out.mass = link.inertial->mass;
      if (!(out.mass >= 0.0)) Fail(where + ": negative mass " + std::to_string(out.mass));
      out.inertial = ToIsometry(link.inertial->origin);
      const auto& in = *link.inertial;
      out.inertia << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    }
    for (size_t i = 0; i < link.visual_array.size(); ++i) {
      const urdf::VisualSharedPtr& v = link.visual_array[i];
      Geometry g = ReadGeometry(v->geometry, v->origin, where + " visual " + std::to_string(i));
      if (v->material) {
        const urdf::Color& c = v->material->color;
        g.rgba = Eigen::Vector4f(c.r, c.g, c.b, c.a);
      }
      out.visuals.push_back(std::move(g));
    }
    for (size_t i = 0; i < link.collision_array.size(); ++i) {
      const urdf::CollisionSharedPtr& c = link.collision_array[i];
      out.collisions.push_back(
          ReadGeometry(c->geometry, c->origin, where + " collision " + std::to_string(i)));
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
      if (axis.norm() < 1e-9) Fail(where + ": the axis is zero");
      out.axis = axis.normalized();
    }
    if (out.kind == JointKind::kRevolute || out.kind == JointKind::kPrismatic) {
      if (!joint.limits) Fail(where + ": a " + (out.kind == JointKind::kRevolute ? "revolute" : "prismatic") + " joint needs <limit lower upper effort velocity>");
      out.lower = joint.limits->lower;
      out.upper = joint.limits->upper;
      if (!(out.lower <= out.upper)) {
        Fail(where + ": limit lower " + std::to_string(out.lower) + " is above upper " +
             std::to_string(out.upper));
      }
    }
    if (joint.limits) {
      out.max_velocity = joint.limits->velocity;
      out.max_effort = joint.limits->effort;
    }
    if (joint.dynamics) out.damping = joint.dynamics->damping;
    return out;
  }

  RobotModel Read() {
    std::error_code ec;
    if (!fs::is_regular_file(file_, ec)) Fail("the file does not exist");
    std::ifstream in(file_);
    std::stringstream text;
    text << in.rdbuf();

    urdf::ModelInterfaceSharedPtr urdf;
    CollectingHandler handler;
    {
      static std::mutex mutex;  // console_bridge's handler is process-wide
      std::lock_guard<std::mutex> lock(mutex);
      console_bridge::useOutputHandler(&handler);
      try {
        urdf = urdf::parseURDF(text.str());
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
    const urdf::LinkConstSharedPtr root = urdf->getRoot();
    if (!root) Fail("it has no root link");

    RobotModel model;
    model.name = urdf->getName();
    model.file = file_;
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
    return model;
  }

 private:
  fs::path file_;
  std::vector<fs::path> package_dirs_;
  std::map<std::string, std::shared_ptr<const Mesh>> meshes_;
};

}  // namespace

RobotModel LoadUrdf(const fs::path& file, const std::vector<fs::path>& package_dirs) {
  return Reader(file, package_dirs).Read();
}

}  // namespace mimic::sim
