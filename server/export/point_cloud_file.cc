#include "server/export/point_cloud_file.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>

#include "common/io/ply.h"

namespace hair {
namespace {

bool HasField(const pcl::PCLPointCloud2& c, const std::string& name) {
  return std::any_of(c.fields.begin(), c.fields.end(), [&](const pcl::PCLPointField& f) { return f.name == name; });
}

Result<PointCloud> ReadPcd(const std::filesystem::path& path) {
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  if (reader.read(path.string(), blob) < 0) return DataLoss(path.string() + ": not a readable PCD file");
  if (!HasField(blob, "x") || !HasField(blob, "y") || !HasField(blob, "z")) return DataLoss(path.string() + ": the PCD file has no x, y, z fields");
  pcl::PointCloud<pcl::PointXYZ> xyz;
  pcl::fromPCLPointCloud2(blob, xyz);
  const bool normals = HasField(blob, "normal_x") && HasField(blob, "normal_y") && HasField(blob, "normal_z");
  const bool colour = HasField(blob, "rgb") || HasField(blob, "rgba");
  pcl::PointCloud<pcl::Normal> n;
  pcl::PointCloud<pcl::PointXYZRGB> rgb;
  if (normals) pcl::fromPCLPointCloud2(blob, n);
  if (colour) pcl::fromPCLPointCloud2(blob, rgb);
  PointCloud out;
  for (size_t i = 0; i < xyz.size(); ++i) {
    const auto& p = xyz[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    out.points.emplace_back(p.x, p.y, p.z);
    if (normals) out.normals.push_back(n[i].getNormalVector3fMap());
    if (colour) out.colors.push_back({rgb[i].r, rgb[i].g, rgb[i].b});
  }
  return out;
}

}  // namespace

Result<PointCloud> ReadPointCloudFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return NotFound(path.string() + ": no such file");
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  PointCloud cloud;
  if (ext == ".pcd") {
    HAIR_ASSIGN_OR_RETURN(cloud, ReadPcd(path));
  } else if (ext == ".ply") {
    HAIR_ASSIGN_OR_RETURN(PlyData ply, ReadPly(path));
    cloud = std::move(ply.cloud);
  } else {
    return InvalidArgument(path.string() + ": unknown point cloud format '" + ext + "', expected .pcd or .ply");
  }
  if (cloud.size() == 0) return DataLoss(path.string() + ": the file holds no points");
  return cloud;
}

}  // namespace hair
