#include "server/export/strand_obj.h"

#include <charconv>
#include <cstdio>
#include <sstream>

#include "common/io/file_util.h"

namespace hair {

std::string StrandObjText(const std::vector<Strand>& strands, const std::string& comment) {
  std::string out;
  std::istringstream lines(comment);
  for (std::string line; std::getline(lines, line);) out += "# " + line + "\n";
  size_t kept = 0;
  for (const Strand& s : strands) kept += s.points.size() >= 2;
  out += "# " + std::to_string(kept) + " strands as polylines (l records), metres\n";
  char buf[96];
  for (const Strand& s : strands) {
    if (s.points.size() < 2) continue;
    for (const auto& p : s.points) {
      const int n = std::snprintf(buf, sizeof buf, "v %.7g %.7g %.7g\n", double(p[0]), double(p[1]), double(p[2]));
      out.append(buf, size_t(n));
    }
  }
  size_t next = 1;
  for (const Strand& s : strands) {
    if (s.points.size() < 2) continue;
    out += "l";
    for (size_t i = 0; i < s.points.size(); ++i) out += " " + std::to_string(next + i);
    out += "\n";
    next += s.points.size();
  }
  return out;
}

Status WriteStrandObj(const std::filesystem::path& path, const std::vector<Strand>& strands, const std::string& comment) {
  return WriteFileAtomic(path, StrandObjText(strands, comment));
}

Result<std::vector<Strand>> ParseStrandObj(const std::string& text, const std::string& where) {
  std::vector<std::array<float, 3>> vertices;
  std::vector<std::vector<long>> lines;
  std::istringstream in(text);
  size_t line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    std::istringstream ls(line);
    std::string tag;
    if (!(ls >> tag) || tag[0] == '#') continue;
    const std::string at = where + ":" + std::to_string(line_no);
    if (tag == "v") {
      std::array<float, 3> p{};
      if (!(ls >> p[0] >> p[1] >> p[2])) return InvalidArgument(at + ": a 'v' record needs three numbers: '" + line + "'");
      vertices.push_back(p);
    } else if (tag == "l") {
      std::vector<long> idx;
      for (std::string tok; ls >> tok;) {
        long v = 0;
        const std::string head = tok.substr(0, tok.find('/'));  // "l v/vt" is allowed; the texture index is ignored
        const auto r = std::from_chars(head.data(), head.data() + head.size(), v);
        if (r.ec != std::errc() || v == 0) return InvalidArgument(at + ": an 'l' record's index '" + tok + "' is not a non-zero integer");
        idx.push_back(v < 0 ? long(vertices.size()) + v + 1 : v);
      }
      if (idx.size() < 2) return InvalidArgument(at + ": an 'l' record needs two or more vertices");
      lines.push_back(std::move(idx));
    }
  }
  std::vector<Strand> strands;
  strands.reserve(lines.size());
  for (const auto& idx : lines) {
    Strand s;
    for (long i : idx) {
      if (i < 1 || size_t(i) > vertices.size())
        return InvalidArgument(where + ": an 'l' record refers to vertex " + std::to_string(i) + " of " + std::to_string(vertices.size()));
      s.points.push_back(vertices[size_t(i - 1)]);
    }
    strands.push_back(std::move(s));
  }
  return strands;
}

Result<std::vector<Strand>> ReadStrandObj(const std::filesystem::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  return ParseStrandObj(text, path.string());
}

}  // namespace hair
