// PLY point clouds and meshes: binary little-endian writer, ascii and binary little-endian reader.
#pragma once

#include <filesystem>

#include "common/core/point_cloud.h"
#include "common/core/status.h"

namespace hair {

// Writes xyz (float), then rgb (uchar) and normals (float) when the cloud has them.
Status WritePly(const std::filesystem::path& path, const PointCloud& cloud);
Status WritePlyMesh(const std::filesystem::path& path, const TriangleMesh& mesh);

struct PlyData {
  PointCloud cloud;
  std::vector<std::array<int, 3>> triangles;  // faces with more than 3 vertices are fanned
};
// Reads vertices (x, y, z and, if present, red/green/blue and nx/ny/nz) and faces.
Result<PlyData> ReadPly(const std::filesystem::path& path);

}  // namespace hair
