// The pictures of report.html (issue 14 item 4): photos shrunk for a page and a cloud drawn from one side.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

// The image shrunk (area filter) to at most max_width_px wide; unchanged when it is narrower or max_width_px <= 0.
ColorImage ShrinkImage(const ColorImage& image, int max_width_px);

// The image with the pixels of a mask of its size (non-zero = inside) blended half-way toward rgb,
// no outline (a render's silhouette on its photo). Error: a mask not of the image's size.
Result<ColorImage> TintMask(const ColorImage& image, const std::vector<uint8_t>& mask, int mask_width, int mask_height,
                            const std::array<uint8_t, 3>& rgb);

// The part of the image in [x, x + width) x [y, y + height), clipped to the image (empty when nothing is left).
ColorImage CropImage(const ColorImage& image, int x, int y, int width, int height);

// The points seen along view_from_cloud's +Z (orthographic, x right, y down in the image), each a
// 2x2 px splat in its colour (grey without colours), nearer points over farther ones, on a dark
// background, the cloud fitted into width_px x height_px with a margin. Error: no points or a bad size.
Result<ColorImage> DrawCloudView(const PointCloud& cloud, const Eigen::Matrix3d& view_from_cloud, int width_px, int height_px);

}  // namespace hair
