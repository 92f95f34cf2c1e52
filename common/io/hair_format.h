// Strand files: Cem Yuksel's HAIR format (read and write) and USC-HairSalon .data (read and write).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

// Everything a HAIR file holds, kept exactly so that a read-then-write is byte-identical.
struct HairFile {
  // Header bit array: 1 segments, 2 points, 4 thickness, 8 transparency, 16 colour.
  uint32_t arrays = 0;
  uint32_t default_segments = 0;
  float default_thickness = 1.0f;
  float default_transparency = 0.0f;
  std::array<float, 3> default_color{1, 1, 1};
  std::array<char, 88> info{};
  std::vector<uint16_t> segments;   // per strand, when arrays & 1
  std::vector<float> points;        // 3 per point
  std::vector<float> thickness;     // per point, when arrays & 4
  std::vector<float> transparency;  // per point, when arrays & 8
  std::vector<float> colors;        // 3 per point, when arrays & 16
  uint32_t num_strands = 0;

  size_t num_points() const { return points.size() / 3; }
  // Segment count of strand i (from the array or the default).
  uint32_t SegmentsOf(size_t strand) const { return (arrays & 1) ? segments[strand] : default_segments; }
  std::vector<Strand> ToStrands(float scale = 1.0f) const;
  static HairFile FromStrands(std::span<const Strand> strands, const std::string& info, float scale = 1.0f);
};

Result<HairFile> ParseHair(std::span<const uint8_t> bytes, const std::string& where);
std::vector<uint8_t> SerializeHair(const HairFile& hair);
Result<HairFile> ReadHairFile(const std::filesystem::path& path);
Status WriteHairFile(const std::filesystem::path& path, const HairFile& hair);

// USC-HairSalon .data: int32 strand count, then per strand an int32 point count and float xyz.
Result<std::vector<Strand>> ParseUscData(std::span<const uint8_t> bytes, const std::string& where);
Result<std::vector<Strand>> ReadUscDataFile(const std::filesystem::path& path);
std::vector<uint8_t> SerializeUscData(std::span<const Strand> strands);

// Reads .hair or .data by extension.
Result<std::vector<Strand>> ReadStrandFile(const std::filesystem::path& path, float scale = 1.0f);

}  // namespace hair
