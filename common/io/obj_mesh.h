// Wavefront OBJ reader for head meshes: vertices and faces (quads and polygons fanned).
#pragma once

#include <filesystem>

#include "common/core/point_cloud.h"
#include "common/core/status.h"

namespace hair {

Result<TriangleMesh> ReadObjMesh(const std::filesystem::path& path);

}  // namespace hair
