// Point cloud files a user brings: PCD (PCL's format, ascii or binary) and PLY, by extension.
#pragma once

#include <filesystem>

#include "common/core/point_cloud.h"
#include "common/core/status.h"

namespace hair {

// Reads x, y, z and, where the file has them, rgb and normal_x/y/z. Points with a non-finite
// coordinate are dropped. A file that is missing, unreadable or holds no points is an error that
// names it.
Result<PointCloud> ReadPointCloudFile(const std::filesystem::path& path);

}  // namespace hair
