// PointCloud and TriangleMesh: plain containers for clouds, meshes and their optional attributes.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace hair {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<std::array<uint8_t, 3>> colors;  // empty or one per point
  std::vector<Eigen::Vector3f> normals;        // empty or one per point
  size_t size() const { return points.size(); }
};

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<int, 3>> triangles;
};

}  // namespace hair
