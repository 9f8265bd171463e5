// Triangle meshes: read from STL, OBJ or DAE files (assimp), or made for the primitive shapes.
#pragma once

#include <filesystem>
#include <memory>
#include <vector>

#include <Eigen/Core>

namespace mimic::sim {

struct Mesh {
  std::vector<Eigen::Vector3f> positions;  // m, in the mesh's own frame
  std::vector<Eigen::Vector3f> normals;    // unit, one per position
  std::vector<uint32_t> indices;           // triangles, three per face
};

// All meshes of a file, node transforms applied and `scale` multiplied in. COLLADA's up axis is
// ignored, as ROS tools do (URDF meshes are in the link's frame). Throws mimic::Error naming the
// file and assimp's reason.
std::shared_ptr<const Mesh> LoadMeshFile(const std::filesystem::path& path,
                                         const Eigen::Vector3d& scale);

// Unit primitives, centred at the origin: a cube of side 1, a cylinder of radius 1 and length 1
// along z, a sphere of radius 1.
std::shared_ptr<const Mesh> UnitCube();
std::shared_ptr<const Mesh> UnitCylinder();
std::shared_ptr<const Mesh> UnitSphere();

}  // namespace mimic::sim
