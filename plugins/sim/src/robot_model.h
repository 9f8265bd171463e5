// RobotModel: a URDF read with urdfdom into what the Bullet builder and the renderer need.
// Every error names the file, the link or joint, and the reason.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mesh.h"

namespace mimic::sim {

struct Shape {
  enum class Kind { kBox, kSphere, kCylinder, kMesh };
  Kind kind = Kind::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Ones();  // box: full extents; sphere: (r, r, r);
                                                   // cylinder: (r, r, length along z); mesh: 1
  std::shared_ptr<const Mesh> mesh;                // kMesh: scaled vertices
  std::string mesh_file;                           // kMesh: the resolved file, for messages
};

struct Geometry {
  Shape shape;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // in the link's frame
  Eigen::Vector4f rgba = Eigen::Vector4f(0.7f, 0.7f, 0.7f, 1.0f);
};

struct LinkModel {
  std::string name;
  double mass = 0.0;                                          // kg
  Eigen::Isometry3d inertial = Eigen::Isometry3d::Identity();  // COM frame in the link frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();          // kg m^2, about the COM, in `inertial`
  std::vector<Geometry> visuals;
  std::vector<Geometry> collisions;
  int parent_joint = -1;  // index into RobotModel::joints; -1 for the root
};

enum class JointKind { kFixed, kRevolute, kContinuous, kPrismatic };

struct JointModel {
  std::string name;
  JointKind kind = JointKind::kFixed;
  int parent_link = -1;  // indices into RobotModel::links
  int child_link = -1;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // child link frame in the parent's
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();          // unit, in the child link frame
  double lower = 0.0, upper = 0.0;                          // rad or m
  double max_velocity = 0.0;                                // rad/s or m/s
  double max_effort = 0.0;                                  // N m or N
  double damping = 0.0;
};

struct RobotModel {
  std::string name;
  std::filesystem::path file;
  std::vector<LinkModel> links;    // the root first; every parent before its children
  std::vector<JointModel> joints;  // joints[i] has child link i + 1

  int FindLink(const std::string& name) const;
  int FindJoint(const std::string& name) const;
  // Indices of the movable joints, in tree order.
  std::vector<int> MovableJoints() const;
};

// Reads `file`. Mesh URIs may be relative to the URDF's folder, absolute, file://, or
// package://NAME/rest, where NAME is looked up in each of `package_dirs` (a folder that is the
// package itself, i.e. ends in NAME, or that contains NAME/). Throws mimic::Error.
RobotModel LoadUrdf(const std::filesystem::path& file,
                    const std::vector<std::filesystem::path>& package_dirs);

}  // namespace mimic::sim
