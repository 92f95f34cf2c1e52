#include "common/io/ply.h"

#include <array>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>

#include "common/io/file_util.h"

namespace hair {
namespace {

template <typename T>
void Put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

struct Property {
  std::string name;
  std::string type;        // scalar type, or the item type of a list
  std::string count_type;  // set for lists
};
struct Element {
  std::string name;
  size_t count = 0;
  std::vector<Property> props;
};

int TypeSize(const std::string& t) {
  static const std::map<std::string, int> k{{"char", 1},  {"uchar", 1},   {"int8", 1},   {"uint8", 1},  {"short", 2}, {"ushort", 2},
                                            {"int16", 2}, {"uint16", 2},  {"int", 4},    {"uint", 4},   {"int32", 4}, {"uint32", 4},
                                            {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  auto it = k.find(t);
  return it == k.end() ? 0 : it->second;
}

double ReadScalar(const uint8_t* p, const std::string& t) {
  if (t == "char" || t == "int8") return *reinterpret_cast<const int8_t*>(p);
  if (t == "uchar" || t == "uint8") return *p;
  int16_t s;
  uint16_t us;
  int32_t i;
  uint32_t ui;
  float f;
  double d;
  if (t == "short" || t == "int16") {
    std::memcpy(&s, p, 2);
    return s;
  }
  if (t == "ushort" || t == "uint16") {
    std::memcpy(&us, p, 2);
    return us;
  }
  if (t == "int" || t == "int32") {
    std::memcpy(&i, p, 4);
    return i;
  }
  if (t == "uint" || t == "uint32") {
    std::memcpy(&ui, p, 4);
    return ui;
  }
  if (t == "float" || t == "float32") {
    std::memcpy(&f, p, 4);
    return f;
  }
  std::memcpy(&d, p, 8);
  return d;
}

class Cursor {
 public:
  Cursor(const std::vector<uint8_t>& b, size_t pos, bool ascii) : b_(b), pos_(pos), ascii_(ascii) {
    if (ascii_) text_.str(std::string(b.begin() + long(pos), b.end()));
  }
  bool Next(const std::string& type, double* v) {
    if (ascii_) return bool(text_ >> *v);
    int n = TypeSize(type);
    if (pos_ + size_t(n) > b_.size()) return false;
    *v = ReadScalar(&b_[pos_], type);
    pos_ += size_t(n);
    return true;
  }

 private:
  const std::vector<uint8_t>& b_;
  size_t pos_;
  bool ascii_;
  std::istringstream text_;
};

}  // namespace

static std::string VertexHeader(size_t n, bool rgb, bool normals) {
  std::string h = "ply\nformat binary_little_endian 1.0\ncomment hair-rig\nelement vertex " + std::to_string(n) +
                  "\nproperty float x\nproperty float y\nproperty float z\n";
  if (rgb) h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (normals) h += "property float nx\nproperty float ny\nproperty float nz\n";
  return h;
}

Status WritePly(const std::filesystem::path& path, const PointCloud& c) {
  bool rgb = !c.colors.empty(), nrm = !c.normals.empty();
  if (rgb && c.colors.size() != c.size()) return InvalidArgument("PLY: colour count differs from point count");
  if (nrm && c.normals.size() != c.size()) return InvalidArgument("PLY: normal count differs from point count");
  std::string out = VertexHeader(c.size(), rgb, nrm) + "end_header\n";
  out.reserve(out.size() + c.size() * 27);
  for (size_t i = 0; i < c.size(); ++i) {
    for (int k = 0; k < 3; ++k) Put(out, c.points[i][k]);
    if (rgb)
      for (int k = 0; k < 3; ++k) Put(out, c.colors[i][k]);
    if (nrm)
      for (int k = 0; k < 3; ++k) Put(out, c.normals[i][k]);
  }
  return WriteFileAtomic(path, out);
}

Status WritePlyMesh(const std::filesystem::path& path, const TriangleMesh& m) {
  std::string out = VertexHeader(m.vertices.size(), false, false) + "element face " + std::to_string(m.triangles.size()) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : m.vertices)
    for (int k = 0; k < 3; ++k) Put(out, v[k]);
  for (const auto& t : m.triangles) {
    Put(out, uint8_t(3));
    for (int k = 0; k < 3; ++k) Put(out, int32_t(t[k]));
  }
  return WriteFileAtomic(path, out);
}

Result<PlyData> ReadPly(const std::filesystem::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(path));
  const std::string where = path.string();
  const std::string marker = "end_header";
  std::string head(bytes.begin(), bytes.begin() + long(std::min<size_t>(bytes.size(), 65536)));
  size_t end = head.find(marker);
  if (head.rfind("ply", 0) != 0 || end == std::string::npos) return DataLoss(where + ": not a PLY file (no 'ply' ... 'end_header')");
  size_t body = head.find('\n', end);
  if (body == std::string::npos) return DataLoss(where + ": header has no line end after end_header");
  ++body;
  std::istringstream hs(head.substr(0, end));
  std::string line, format;
  std::vector<Element> elements;
  while (std::getline(hs, line)) {
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (kw == "format") {
      ls >> format;
    } else if (kw == "element") {
      Element e;
      ls >> e.name >> e.count;
      elements.push_back(e);
    } else if (kw == "property") {
      if (elements.empty()) return DataLoss(where + ": property before any element");
      Property p;
      std::string t;
      ls >> t;
      if (t == "list")
        ls >> p.count_type >> p.type >> p.name;
      else {
        p.type = t;
        ls >> p.name;
      }
      if (TypeSize(p.type) == 0 || (!p.count_type.empty() && TypeSize(p.count_type) == 0))
        return DataLoss(where + ": unknown PLY property type in '" + line + "'");
      elements.back().props.push_back(p);
    }
  }
  if (format != "ascii" && format != "binary_little_endian")
    return DataLoss(where + ": PLY format '" + format + "' is not supported; expected ascii or binary_little_endian");
  Cursor cur(bytes, body, format == "ascii");
  PlyData out;
  std::map<std::string, int> seen;
  for (const Element& e : elements) {
    bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    if ((is_vertex || is_face) && seen[e.name]++ > 0) return DataLoss(where + ": element '" + e.name + "' appears twice; expected one");
    if (e.props.empty() && e.count > 0)
      return DataLoss(where + ": element '" + e.name + "' has " + std::to_string(e.count) + " rows but no properties");
    std::map<std::string, int> idx;
    for (size_t i = 0; i < e.props.size(); ++i) idx[e.props[i].name] = int(i);
    bool has_rgb = idx.count("red") && idx.count("green") && idx.count("blue");
    bool has_n = idx.count("nx") && idx.count("ny") && idx.count("nz");
    if (is_vertex && !(idx.count("x") && idx.count("y") && idx.count("z"))) return DataLoss(where + ": vertex element lacks x, y or z");
    std::vector<double> vals(e.props.size());
    for (size_t r = 0; r < e.count; ++r) {
      std::vector<int> list;
      for (size_t i = 0; i < e.props.size(); ++i) {
        const Property& p = e.props[i];
        if (!p.count_type.empty()) {
          double n;
          if (!cur.Next(p.count_type, &n) || !(n >= 0 && n <= 1e6)) return DataLoss(where + ": truncated or bad list in element " + e.name);
          list.resize(size_t(n));
          for (auto& x : list) {
            double v;
            if (!cur.Next(p.type, &v)) return DataLoss(where + ": truncated in element " + e.name + " row " + std::to_string(r));
            if (!(v >= 0 && v <= double(std::numeric_limits<int>::max())))
              return DataLoss(where + ": element " + e.name + " row " + std::to_string(r) + " holds index " + std::to_string(v) +
                              ", expected a vertex index >= 0");
            x = int(v);
          }
        } else if (!cur.Next(p.type, &vals[i])) {
          return DataLoss(where + ": truncated in element " + e.name + " row " + std::to_string(r) + " of " + std::to_string(e.count));
        }
      }
      if (is_vertex) {
        out.cloud.points.emplace_back(float(vals[idx["x"]]), float(vals[idx["y"]]), float(vals[idx["z"]]));
        if (has_rgb) {
          std::array<uint8_t, 3> rgb{};
          for (int k = 0; k < 3; ++k) {
            const char* name = k == 0 ? "red" : k == 1 ? "green" : "blue";
            const double v = vals[idx[name]];
            if (!(v >= 0 && v <= 255))
              return DataLoss(where + ": vertex " + std::to_string(r) + " has " + name + " " + std::to_string(v) + ", expected 0..255");
            rgb[k] = uint8_t(v);
          }
          out.cloud.colors.push_back(rgb);
        }
        if (has_n) out.cloud.normals.emplace_back(float(vals[idx["nx"]]), float(vals[idx["ny"]]), float(vals[idx["nz"]]));
      } else if (is_face) {
        for (size_t k = 2; k < list.size(); ++k) out.triangles.push_back({list[0], list[k - 1], list[k]});
      }
    }
  }
  for (const auto& t : out.triangles)
    for (int v : t)
      if (v < 0 || size_t(v) >= out.cloud.size())
        return DataLoss(where + ": a face refers to vertex " + std::to_string(v) + " of " + std::to_string(out.cloud.size()));
  return out;
}

}  // namespace hair
