// The pictures of report.html and the render figures of the accuracy stage (issue 14): photos
// shrunk for a page, a render's hair silhouette, and a cloud drawn from one side.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

// The image shrunk (area filter) to at most max_width_px wide; unchanged when it is narrower or max_width_px <= 0.
ColorImage ShrinkImage(const ColorImage& image, int max_width_px);

// A render's hair pixels as a width x height mask (255 = hair), the render resized to that size
// (nearest): where its alpha exceeds threshold, or, for a render without alpha, where its
// brightest channel does. Error: an unreadable or undecodable file, named.
Result<std::vector<uint8_t>> ReadRenderSilhouette(const std::filesystem::path& png, int width, int height, int threshold = 0);

// The points seen along view_from_cloud's +Z (orthographic, x right, y down in the image), each a
// 2x2 px splat in its colour (grey without colours), nearer points over farther ones, on a dark
// background, the cloud fitted into width_px x height_px with a margin. Error: no points or a bad size.
Result<ColorImage> DrawCloudView(const PointCloud& cloud, const Eigen::Matrix3d& view_from_cloud, int width_px, int height_px);

}  // namespace hair
