#include "common/io/obj_mesh.h"

#include <sstream>

#include "common/io/file_util.h"

namespace hair {

Result<TriangleMesh> ReadObjMesh(const std::filesystem::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  TriangleMesh m;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.size() < 2) continue;
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (kw == "v") {
      float x, y, z;
      if (!(ls >> x >> y >> z)) return DataLoss(path.string() + ":" + std::to_string(line_no) + ": vertex needs three numbers");
      m.vertices.emplace_back(x, y, z);
    } else if (kw == "f") {
      std::vector<int> idx;
      std::string tok;
      while (ls >> tok) {
        int i = std::atoi(tok.c_str());
        if (i < 0) i = int(m.vertices.size()) + i + 1;
        if (i <= 0) return DataLoss(path.string() + ":" + std::to_string(line_no) + ": bad face index '" + tok + "'");
        idx.push_back(i - 1);
      }
      if (idx.size() < 3) return DataLoss(path.string() + ":" + std::to_string(line_no) + ": face with fewer than 3 vertices");
      for (size_t k = 2; k < idx.size(); ++k) m.triangles.push_back({idx[0], idx[k - 1], idx[k]});
    }
  }
  for (const auto& t : m.triangles)
    for (int v : t)
      if (size_t(v) >= m.vertices.size())
        return DataLoss(path.string() + ": a face refers to vertex " + std::to_string(v + 1) + " of " + std::to_string(m.vertices.size()));
  if (m.triangles.empty()) return DataLoss(path.string() + ": no faces");
  return m;
}

}  // namespace hair
