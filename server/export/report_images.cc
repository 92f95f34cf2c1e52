#include "server/export/report_images.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace hair {

ColorImage ShrinkImage(const ColorImage& image, int max_width_px) {
  if (max_width_px <= 0 || image.width <= max_width_px || image.height <= 0) return image;
  const double scale = double(max_width_px) / image.width;
  cv::Mat in(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.rgb.data())), out;
  cv::resize(in, out, cv::Size(max_width_px, std::max(1, int(std::lround(image.height * scale)))), 0, 0, cv::INTER_AREA);
  ColorImage result(out.cols, out.rows);
  cv::Mat view(out.rows, out.cols, CV_8UC3, result.rgb.data());
  out.copyTo(view);
  return result;
}

Result<ColorImage> TintMask(const ColorImage& image, const std::vector<uint8_t>& mask, int mask_width, int mask_height,
                            const std::array<uint8_t, 3>& rgb) {
  if (mask_width != image.width || mask_height != image.height || mask.size() != size_t(image.width) * image.height)
    return InvalidArgument("TintMask: the mask is " + std::to_string(mask_width) + "x" + std::to_string(mask_height) + " but the image " +
                           std::to_string(image.width) + "x" + std::to_string(image.height));
  ColorImage out = image;
  for (size_t i = 0; i < mask.size(); ++i)
    if (mask[i])
      for (int c = 0; c < 3; ++c) out.rgb[3 * i + c] = uint8_t((int(out.rgb[3 * i + c]) + int(rgb[c])) / 2);
  return out;
}

ColorImage CropImage(const ColorImage& image, int x, int y, int width, int height) {
  const int x0 = std::clamp(x, 0, image.width), y0 = std::clamp(y, 0, image.height);
  const int x1 = std::clamp(x + width, x0, image.width), y1 = std::clamp(y + height, y0, image.height);
  ColorImage out(x1 - x0, y1 - y0);
  for (int r = y0; r < y1; ++r)
    std::copy_n(image.rgb.begin() + (size_t(r) * image.width + x0) * 3, size_t(x1 - x0) * 3, out.rgb.begin() + size_t(r - y0) * out.width * 3);
  return out;
}

Result<ColorImage> DrawCloudView(const PointCloud& cloud, const Eigen::Matrix3d& view_from_cloud, int width_px, int height_px) {
  if (cloud.points.empty()) return InvalidArgument("DrawCloudView: the cloud has no points");
  if (width_px < 16 || height_px < 16) return InvalidArgument("DrawCloudView: the image must be at least 16x16 px");
  std::vector<Eigen::Vector3d> v(cloud.points.size());
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (size_t i = 0; i < v.size(); ++i) {
    v[i] = view_from_cloud * cloud.points[i].cast<double>();
    lo = lo.cwiseMin(v[i]);
    hi = hi.cwiseMax(v[i]);
  }
  const double margin = 0.05;
  const double span_x = std::max(hi.x() - lo.x(), 1e-6), span_y = std::max(hi.y() - lo.y(), 1e-6);
  const double scale = std::min(width_px * (1 - 2 * margin) / span_x, height_px * (1 - 2 * margin) / span_y);
  const double ox = 0.5 * (width_px - scale * span_x), oy = 0.5 * (height_px - scale * span_y);
  ColorImage out(width_px, height_px);
  for (size_t i = 0; i < out.rgb.size(); i += 3) out.rgb[i] = 24, out.rgb[i + 1] = 26, out.rgb[i + 2] = 30;
  std::vector<double> depth(size_t(width_px) * height_px, std::numeric_limits<double>::max());
  const bool coloured = cloud.colors.size() == cloud.points.size();
  for (size_t i = 0; i < v.size(); ++i) {
    const int x0 = int(ox + scale * (v[i].x() - lo.x())), y0 = int(oy + scale * (v[i].y() - lo.y()));
    const uint8_t shade = uint8_t(90 + 150 * (hi.z() - v[i].z()) / std::max(hi.z() - lo.z(), 1e-6));
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const int x = x0 + dx, y = y0 + dy;
        if (x < 0 || y < 0 || x >= width_px || y >= height_px) continue;
        const size_t k = size_t(y) * width_px + x;
        if (v[i].z() >= depth[k]) continue;
        depth[k] = v[i].z();
        for (int c = 0; c < 3; ++c) out.rgb[3 * k + c] = coloured ? cloud.colors[i][c] : shade;
      }
  }
  return out;
}

}  // namespace hair
