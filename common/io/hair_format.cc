#include "common/io/hair_format.h"

#include <cstring>

#include "common/io/file_util.h"

namespace hair {
namespace {

constexpr size_t kHeaderBytes = 128;

template <typename T>
T Load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}
template <typename T>
void Append(std::vector<uint8_t>& out, const T* data, size_t count) {
  const uint8_t* p = reinterpret_cast<const uint8_t*>(data);
  out.insert(out.end(), p, p + count * sizeof(T));
}

}  // namespace

std::vector<Strand> HairFile::ToStrands(float scale) const {
  std::vector<Strand> out(num_strands);
  size_t p = 0;
  for (size_t s = 0; s < num_strands; ++s) {
    uint32_t n = SegmentsOf(s) + 1;
    out[s].points.resize(n);
    for (uint32_t i = 0; i < n; ++i, ++p) out[s].points[i] = {points[3 * p] * scale, points[3 * p + 1] * scale, points[3 * p + 2] * scale};
  }
  return out;
}

HairFile HairFile::FromStrands(std::span<const Strand> strands, const std::string& info, float scale) {
  HairFile h;
  h.arrays = 3;
  h.num_strands = uint32_t(strands.size());
  std::strncpy(h.info.data(), info.c_str(), h.info.size() - 1);
  for (const Strand& s : strands) {
    h.segments.push_back(uint16_t(s.points.empty() ? 0 : s.points.size() - 1));
    for (const auto& p : s.points)
      for (float c : p) h.points.push_back(c * scale);
  }
  return h;
}

Result<HairFile> ParseHair(std::span<const uint8_t> b, const std::string& where) {
  if (b.size() < kHeaderBytes) return DataLoss(where + ": " + std::to_string(b.size()) + " bytes is shorter than the 128-byte HAIR header");
  if (std::memcmp(b.data(), "HAIR", 4) != 0) return DataLoss(where + ": does not start with 'HAIR'; not a HAIR file");
  HairFile h;
  h.num_strands = Load<uint32_t>(&b[4]);
  uint32_t num_points = Load<uint32_t>(&b[8]);
  h.arrays = Load<uint32_t>(&b[12]);
  h.default_segments = Load<uint32_t>(&b[16]);
  h.default_thickness = Load<float>(&b[20]);
  h.default_transparency = Load<float>(&b[24]);
  for (int i = 0; i < 3; ++i) h.default_color[i] = Load<float>(&b[28 + 4 * i]);
  std::memcpy(h.info.data(), &b[40], 88);
  if (!(h.arrays & 2)) return DataLoss(where + ": HAIR file has no point array (bit 2 of the arrays field)");
  if (h.arrays & ~31u) return DataLoss(where + ": HAIR arrays field " + std::to_string(h.arrays) + " has unknown bits");
  uint64_t expect = kHeaderBytes + ((h.arrays & 1) ? 2ull * h.num_strands : 0) + 12ull * num_points + ((h.arrays & 4) ? 4ull * num_points : 0) +
                    ((h.arrays & 8) ? 4ull * num_points : 0) + ((h.arrays & 16) ? 12ull * num_points : 0);
  if (b.size() != expect)
    return DataLoss(where + ": " + std::to_string(b.size()) + " bytes, but the header (" + std::to_string(h.num_strands) + " strands, " +
                    std::to_string(num_points) + " points, arrays " + std::to_string(h.arrays) + ") needs " + std::to_string(expect) +
                    (b.size() < expect ? " (truncated)" : " (trailing bytes)"));
  size_t off = kHeaderBytes;
  if (h.arrays & 1) {
    h.segments.resize(h.num_strands);
    if (h.num_strands > 0) std::memcpy(h.segments.data(), &b[off], 2 * h.num_strands);
    off += 2 * h.num_strands;
  }
  // In 64 bits: a default of 2^32 - 1 segments must not wrap to strands of no points.
  uint64_t total = 0;
  if (h.arrays & 1) {
    for (size_t s = 0; s < h.num_strands; ++s) total += uint64_t(h.segments[s]) + 1;
  } else {
    total = uint64_t(h.num_strands) * (uint64_t(h.default_segments) + 1);
  }
  if (total != num_points)
    return DataLoss(where + ": segment counts add up to " + std::to_string(total) + " points, the header says " + std::to_string(num_points));
  auto read_floats = [&](std::vector<float>& v, size_t n) {
    v.resize(n);
    if (n > 0) std::memcpy(v.data(), &b[off], 4 * n);
    off += 4 * n;
  };
  read_floats(h.points, 3 * size_t(num_points));
  if (h.arrays & 4) read_floats(h.thickness, num_points);
  if (h.arrays & 8) read_floats(h.transparency, num_points);
  if (h.arrays & 16) read_floats(h.colors, 3 * size_t(num_points));
  return h;
}

std::vector<uint8_t> SerializeHair(const HairFile& h) {
  std::vector<uint8_t> out;
  out.reserve(kHeaderBytes + h.points.size() * 4);
  out.insert(out.end(), {'H', 'A', 'I', 'R'});
  uint32_t np = uint32_t(h.num_points());
  Append(out, &h.num_strands, 1);
  Append(out, &np, 1);
  Append(out, &h.arrays, 1);
  Append(out, &h.default_segments, 1);
  Append(out, &h.default_thickness, 1);
  Append(out, &h.default_transparency, 1);
  Append(out, h.default_color.data(), 3);
  Append(out, h.info.data(), 88);
  if (h.arrays & 1) Append(out, h.segments.data(), h.segments.size());
  Append(out, h.points.data(), h.points.size());
  if (h.arrays & 4) Append(out, h.thickness.data(), h.thickness.size());
  if (h.arrays & 8) Append(out, h.transparency.data(), h.transparency.size());
  if (h.arrays & 16) Append(out, h.colors.data(), h.colors.size());
  return out;
}

Result<HairFile> ReadHairFile(const std::filesystem::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(path));
  return ParseHair(bytes, path.string());
}

Status WriteHairFile(const std::filesystem::path& path, const HairFile& hair) { return WriteFileAtomic(path, SerializeHair(hair)); }

Result<std::vector<Strand>> ParseUscData(std::span<const uint8_t> b, const std::string& where) {
  if (b.size() < 4) return DataLoss(where + ": shorter than the 4-byte strand count");
  int32_t n = Load<int32_t>(b.data());
  if (n < 0) return DataLoss(where + ": negative strand count " + std::to_string(n));
  std::vector<Strand> out;
  size_t off = 4;
  for (int32_t s = 0; s < n; ++s) {
    if (off + 4 > b.size()) return DataLoss(where + ": truncated before strand " + std::to_string(s) + " of " + std::to_string(n));
    int32_t np = Load<int32_t>(&b[off]);
    off += 4;
    if (np < 0 || off + 12ull * np > b.size())
      return DataLoss(where + ": strand " + std::to_string(s) + " claims " + std::to_string(np) + " points; the file ends first");
    Strand st;
    st.points.resize(size_t(np));
    for (int32_t i = 0; i < np; ++i, off += 12) st.points[i] = {Load<float>(&b[off]), Load<float>(&b[off + 4]), Load<float>(&b[off + 8])};
    out.push_back(std::move(st));
  }
  if (off != b.size()) return DataLoss(where + ": " + std::to_string(b.size() - off) + " trailing bytes after " + std::to_string(n) + " strands");
  return out;
}

Result<std::vector<Strand>> ReadUscDataFile(const std::filesystem::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(path));
  return ParseUscData(bytes, path.string());
}

std::vector<uint8_t> SerializeUscData(std::span<const Strand> strands) {
  std::vector<uint8_t> out;
  int32_t n = int32_t(strands.size());
  Append(out, &n, 1);
  for (const Strand& s : strands) {
    int32_t np = int32_t(s.points.size());
    Append(out, &np, 1);
    for (const auto& p : s.points) Append(out, p.data(), 3);
  }
  return out;
}

Result<std::vector<Strand>> ReadStrandFile(const std::filesystem::path& path, float scale) {
  std::string ext = path.extension().string();
  if (ext == ".hair") {
    HAIR_ASSIGN_OR_RETURN(HairFile h, ReadHairFile(path));
    return h.ToStrands(scale);
  }
  if (ext == ".data") {
    HAIR_ASSIGN_OR_RETURN(std::vector<Strand> s, ReadUscDataFile(path));
    for (auto& st : s)
      for (auto& p : st.points)
        for (float& c : p) c *= scale;
    return s;
  }
  return InvalidArgument(path.string() + ": unknown strand file type '" + ext + "'; expected .hair or .data");
}

}  // namespace hair
