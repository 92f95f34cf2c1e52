#include "server/export/point_cloud_file.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>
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
// the header declares before it reads a byte of the body, matches its keys by prefix, and writes
// through field layouts it never checks against the body (a fuzzed header corrupted the heap
// through it). So the header is read here first, strictly, as the PCD v0.7 format defines it:
// only its keys (or # comments), printable text, one SIZE, TYPE and COUNT per field, sizes that
// fit their types, POINTS equal to WIDTH x HEIGHT, and a body that can hold them (ascii: that
// many lines of that many values; binary: point_step a point; LZF (binary_compressed) cannot
// expand more than about 1:100). PCL then only ever reads a well-formed header.
Status CheckPcdHeaderText(const std::filesystem::path& path) {
  const std::string where = path.string();
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  auto words_of = [](const std::string& line) {
    std::vector<std::string> words;
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      const size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
      if (i > start) words.push_back(line.substr(start, i - start));
    }
    return words;
  };
  std::map<std::string, std::vector<std::string>> keys;
  std::string data;
  size_t pos = 0;
  while (data.empty()) {
    if (pos >= text.size() || pos > (1u << 16)) return DataLoss(where + ": not a PCD file (no DATA line in its first 64 kB)");
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    if (line.empty() || line[0] == '#') continue;
    for (unsigned char c : line)
      if (c != '\t' && c != '\r' && (c < 0x20 || c > 0x7e)) return DataLoss(where + ": the PCD header holds a byte that is not text (" + std::to_string(c) + ")");
    std::vector<std::string> words = words_of(line);
    if (words.empty()) continue;
    static const std::vector<std::string> kKeys = {"VERSION", "FIELDS", "COLUMNS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
    const std::string key = words[0] == "COLUMNS" ? "FIELDS" : words[0];
    if (std::find(kKeys.begin(), kKeys.end(), words[0]) == kKeys.end())
      return DataLoss(where + ": the PCD header line '" + line.substr(0, 40) + "' starts with no PCD key (VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, VIEWPOINT, POINTS, DATA)");
    if (keys.count(key)) return DataLoss(where + ": the PCD header has two " + key + " lines");
    words.erase(words.begin());
    if (key == "DATA") {
      if (words.size() != 1 || (words[0] != "ascii" && words[0] != "binary" && words[0] != "binary_compressed"))
        return DataLoss(where + ": PCD DATA must be ascii, binary or binary_compressed");
      data = words[0];
    }
    keys[key] = std::move(words);
  }
  auto whole = [&](const std::string& key, const std::string& w) -> Result<uint64_t> {
    uint64_t v = 0;
    auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
    if (ec != std::errc() || end != w.data() + w.size() || v == 0 || v > (1u << 31))
      return DataLoss(where + ": PCD " + key + " value '" + w + "' is not a whole number from 1 to 2^31");
    return v;
  };
  const auto& fields = keys["FIELDS"];
  const auto& sizes = keys["SIZE"];
  const auto& types = keys["TYPE"];
  if (fields.empty() || sizes.size() != fields.size() || types.size() != fields.size() || (keys.count("COUNT") && keys["COUNT"].size() != fields.size()))
    return DataLoss(where + ": the PCD header needs FIELDS and one SIZE, TYPE (and COUNT, if given) per field; it has " + std::to_string(fields.size()) +
                    " fields, " + std::to_string(sizes.size()) + " sizes and " + std::to_string(types.size()) + " types");
  if (keys["WIDTH"].size() != 1 || keys["HEIGHT"].size() != 1) return DataLoss(where + ": the PCD header needs one WIDTH and one HEIGHT");
  uint64_t step = 0, values = 0;
  for (size_t i = 0; i < fields.size(); ++i) {
    for (size_t j = 0; j < i; ++j)
      if (fields[j] == fields[i]) return DataLoss(where + ": the PCD field '" + fields[i] + "' is declared twice");
    HAIR_ASSIGN_OR_RETURN(const uint64_t size, whole("SIZE", sizes[i]));
    uint64_t n = 1;
    if (keys.count("COUNT")) {
      HAIR_ASSIGN_OR_RETURN(n, whole("COUNT", keys["COUNT"][i]));
    }
    const std::string& type = types[i];
    const bool fits = (type == "F" && (size == 4 || size == 8)) || ((type == "U" || type == "I") && (size == 1 || size == 2 || size == 4 || size == 8));
    if (!fits)
      return DataLoss(where + ": PCD field '" + fields[i] + "' has TYPE '" + type + "' and SIZE " + sizes[i] +
                      "; expected TYPE F with SIZE 4 or 8, or U or I with SIZE 1, 2, 4 or 8");
    step += size * n, values += n;
  }
  HAIR_ASSIGN_OR_RETURN(const uint64_t width, whole("WIDTH", keys["WIDTH"][0]));
  HAIR_ASSIGN_OR_RETURN(const uint64_t height, whole("HEIGHT", keys["HEIGHT"][0]));
  const uint64_t points = width * height;
  if (keys.count("POINTS")) {
    if (keys["POINTS"].size() != 1) return DataLoss(where + ": PCD POINTS needs one value");
    HAIR_ASSIGN_OR_RETURN(const uint64_t declared, whole("POINTS", keys["POINTS"][0]));
    if (declared != points)
      return DataLoss(where + ": PCD POINTS " + std::to_string(declared) + " is not WIDTH x HEIGHT (" + std::to_string(points) + ")");
  }
  const uint64_t body_bytes = text.size() - std::min<uint64_t>(pos, text.size());
  const bool fits = data == "ascii"    ? points * values * 2 <= body_bytes + 1
                    : data == "binary" ? points * step <= body_bytes
                                       : points * step <= 100 * body_bytes;
  if (!fits)
    return DataLoss(where + ": its header declares " + std::to_string(points) + " points of " + std::to_string(step) + " bytes, more than its " +
                    std::to_string(body_bytes) + " bytes of " + data + " data can hold");
  if (data == "ascii") {
    // Every point a line of its values.
    uint64_t line_no = 0;
    while (line_no < points) {
      if (pos >= text.size())
        return DataLoss(where + ": the ascii PCD body ends after " + std::to_string(line_no) + " of its " + std::to_string(points) + " points");
      size_t end = text.find('\n', pos);
      if (end == std::string::npos) end = text.size();
      const std::vector<std::string> words = words_of(text.substr(pos, end - pos));
      pos = end + 1;
      if (words.empty()) continue;
      if (words.size() != values)
        return DataLoss(where + ": ascii PCD point " + std::to_string(line_no) + " has " + std::to_string(words.size()) + " values; the header declares " +
                        std::to_string(values));
      ++line_no;
    }
  }
  return Status::Ok();
}

// The header as PCL reads it: fields and points, and a binary body as long as they need.
Status CheckPcdHeader(const std::filesystem::path& path, pcl::PCDReader& reader) {
  const std::string where = path.string();
  HAIR_RETURN_IF_ERROR(CheckPcdHeaderText(path));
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

// One 4-byte field of every point, checked against the blob before any point is read: PCL's
// fromPCLPointCloud2 copies whatever its field mapping says (a field with a COUNT or SIZE other
// than the point type's reads past the point), so the values are read here from the blob itself.
struct PcdField {
  uint32_t offset = 0;
  uint8_t datatype = 0;
};

Result<PcdField> FindFloatField(const pcl::PCLPointCloud2& c, const std::string& name, const std::string& where, bool rgb = false) {
  for (const pcl::PCLPointField& f : c.fields) {
    if (f.name != name) continue;
    const bool float32 = f.datatype == pcl::PCLPointField::FLOAT32;
    const bool packed = rgb && (f.datatype == pcl::PCLPointField::UINT32 || f.datatype == pcl::PCLPointField::INT32);
    if (!float32 && !packed)
      return DataLoss(where + ": PCD field '" + name + "' is not " + (rgb ? "a packed 4-byte colour (TYPE F or U, SIZE 4)" : "a float (TYPE F, SIZE 4)"));
    if (f.count < 1 || uint64_t(f.offset) + 4 > c.point_step)
      return DataLoss(where + ": PCD field '" + name + "' lies outside its " + std::to_string(c.point_step) + "-byte point");
    return PcdField{f.offset, f.datatype};
  }
  return NotFound(where + ": the PCD file has no field '" + name + "'");
}

Result<PointCloud> ReadPcdCloud(const std::filesystem::path& path) {
  const std::string where = path.string();
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  HAIR_RETURN_IF_ERROR(CheckPcdHeader(path, reader));
  if (reader.read(where, blob) < 0) return DataLoss(where + ": not a readable PCD file");
  if (!HasField(blob, "x") || !HasField(blob, "y") || !HasField(blob, "z")) return DataLoss(where + ": the PCD file has no x, y, z fields");
  const uint64_t points = uint64_t(blob.width) * blob.height;
  if (blob.point_step == 0 || blob.data.size() < points * blob.point_step)
    return DataLoss(where + ": the PCD body holds " + std::to_string(blob.data.size()) + " bytes, less than its " + std::to_string(points) +
                    " points of " + std::to_string(blob.point_step) + " bytes");
  HAIR_ASSIGN_OR_RETURN(const PcdField fx, FindFloatField(blob, "x", where));
  HAIR_ASSIGN_OR_RETURN(const PcdField fy, FindFloatField(blob, "y", where));
  HAIR_ASSIGN_OR_RETURN(const PcdField fz, FindFloatField(blob, "z", where));
  std::vector<PcdField> normal;
  if (HasField(blob, "normal_x") && HasField(blob, "normal_y") && HasField(blob, "normal_z"))
    for (const char* name : {"normal_x", "normal_y", "normal_z"}) {
      HAIR_ASSIGN_OR_RETURN(PcdField f, FindFloatField(blob, name, where));
      normal.push_back(f);
    }
  std::optional<PcdField> colour;
  for (const char* name : {"rgb", "rgba"})
    if (!colour && HasField(blob, name)) {
      HAIR_ASSIGN_OR_RETURN(colour, FindFloatField(blob, name, where, /*rgb=*/true));
    }
  auto value = [&](size_t i, const PcdField& f) {
    float v;
    std::memcpy(&v, blob.data.data() + i * blob.point_step + f.offset, sizeof v);
    return v;
  };
  PointCloud out;
  for (size_t i = 0; i < points; ++i) {
    const float x = value(i, fx), y = value(i, fy), z = value(i, fz);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
    out.points.emplace_back(x, y, z);
    if (!normal.empty()) out.normals.emplace_back(value(i, normal[0]), value(i, normal[1]), value(i, normal[2]));
    if (colour) {
      uint32_t packed;
      std::memcpy(&packed, blob.data.data() + i * blob.point_step + colour->offset, sizeof packed);
      out.colors.push_back({uint8_t(packed >> 16), uint8_t(packed >> 8), uint8_t(packed)});
    }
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
