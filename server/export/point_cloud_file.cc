#include "server/export/point_cloud_file.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "common/io/file_util.h"
#include "common/io/ply.h"

namespace hair {
namespace {

bool HasField(const pcl::PCLPointCloud2& c, const std::string& name) {
  return std::any_of(c.fields.begin(), c.fields.end(), [&](const pcl::PCLPointField& f) { return f.name == name; });
}

// PCL's reader trusts the header: it allocates WIDTH x HEIGHT points of the SIZE x COUNT bytes
// the header declares before it reads a byte of the body, and an empty file or a short binary body
// crashes it. So the header's numbers are read here first and checked against the file's size:
// ascii needs at least 2 bytes a value, binary its point_step a point, and LZF
// (binary_compressed) cannot expand more than about 1:100.
Status CheckPcdSizes(const std::filesystem::path& path) {
  const std::string where = path.string();
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  std::istringstream lines(text.substr(0, 1 << 16));
  std::map<std::string, std::vector<uint64_t>> numbers;
  std::string line, data;
  while (data.empty() && std::getline(lines, line)) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "DATA") {
      words >> data;
    } else if (key == "SIZE" || key == "COUNT" || key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      for (std::string w; words >> w;) {
        uint64_t v = 0;
        auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
        if (ec != std::errc() || end != w.data() + w.size() || v == 0 || v > (1u << 31))
          return DataLoss(where + ": PCD " + key + " value '" + w + "' is not a whole number from 1 to 2^31");
        numbers[key].push_back(v);
      }
    }
  }
  if (data.empty()) return DataLoss(where + ": not a PCD file (no DATA line in its header)");
  const auto& size = numbers["SIZE"];
  auto count = numbers["COUNT"];
  if (count.empty()) count.assign(size.size(), 1);
  if (size.empty() || count.size() != size.size() || numbers["WIDTH"].size() != 1 || numbers["HEIGHT"].size() != 1)
    return DataLoss(where + ": the PCD header needs one SIZE and COUNT per field, a WIDTH and a HEIGHT");
  uint64_t step = 0, values = 0;
  for (size_t i = 0; i < size.size(); ++i) step += size[i] * count[i], values += count[i];
  const uint64_t points = numbers["WIDTH"][0] * numbers["HEIGHT"][0];
  const uint64_t file_bytes = text.size();
  const bool fits = data == "ascii"    ? points * values * 2 <= file_bytes + 1
                    : data == "binary" ? points * step <= file_bytes
                                       : points * step <= 100 * file_bytes;
  if (!fits)
    return DataLoss(where + ": its header declares " + std::to_string(points) + " points of " + std::to_string(step) + " bytes, more than its " +
                    std::to_string(file_bytes) + " bytes of " + data + " data can hold");
  return Status::Ok();
}

// The header as PCL reads it: fields and points, and a binary body as long as they need.
Status CheckPcdHeader(const std::filesystem::path& path, pcl::PCDReader& reader) {
  const std::string where = path.string();
  HAIR_RETURN_IF_ERROR(CheckPcdSizes(path));
  pcl::PCLPointCloud2 header;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = 0;
  unsigned int data_idx = 0;
  if (reader.readHeader(where, header, origin, orientation, version, data_type, data_idx) < 0)
    return DataLoss(where + ": not a PCD file (its header does not read)");
  if (header.fields.empty() || header.point_step == 0) return DataLoss(where + ": the PCD header declares no FIELDS");
  const uint64_t points = uint64_t(header.width) * header.height;
  if (points == 0) return DataLoss(where + ": the PCD header declares no points (WIDTH x HEIGHT is 0)");
  std::error_code ec;
  const uint64_t file_bytes = std::filesystem::file_size(path, ec);
  if (ec) return DataLoss(where + ": cannot read its size: " + ec.message());
  if (data_type == 1 && file_bytes < data_idx + points * header.point_step)
    return DataLoss(where + ": " + std::to_string(file_bytes) + " bytes, but its header promises " + std::to_string(points) + " binary points of " +
                    std::to_string(header.point_step) + " bytes after a " + std::to_string(data_idx) + "-byte header (truncated)");
  if (data_type == 2 && file_bytes < data_idx + 8)
    return DataLoss(where + ": the compressed PCD body is cut before its 8-byte size header");
  return Status::Ok();
}

Result<PointCloud> ReadPcdCloud(const std::filesystem::path& path) {
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  HAIR_RETURN_IF_ERROR(CheckPcdHeader(path, reader));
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

// PCL reports some malformed headers (a COUNT it dropped) by throwing from the standard library.
Result<PointCloud> ReadPcd(const std::filesystem::path& path) {
  try {
    return ReadPcdCloud(path);
  } catch (const std::exception& e) {
    return DataLoss(path.string() + ": malformed PCD file (" + e.what() + ")");
  }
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
