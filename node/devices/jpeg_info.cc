#include "node/devices/jpeg_info.h"

#include <array>
#include <cstdio>
#include <string>

namespace hair::node {
namespace {

std::string Hex(uint8_t b) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "0x%02X", b);
  return buf;
}

std::string MarkerName(uint8_t m) {
  if (m == 0xC4) return "DHT";
  if (m == 0xCC) return "DAC";
  if (m >= 0xC0 && m <= 0xCF && m != 0xC8) return "SOF" + std::to_string(m - 0xC0);
  if (m >= 0xE0 && m <= 0xEF) return "APP" + std::to_string(m - 0xE0);
  switch (m) {
    case 0xDA: return "SOS";
    case 0xDB: return "DQT";
    case 0xDD: return "DRI";
    case 0xFE: return "COM";
    default: return "marker " + Hex(m);
  }
}

bool IsSof(uint8_t m) { return m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC; }

// What a file that is not a JPEG most likely is, from its first bytes.
std::string Sniff(std::span<const uint8_t> b) {
  if (b.size() >= 4 && b[0] == 0x89 && b[1] == 'P' && b[2] == 'N' && b[3] == 'G') return " (it is a PNG)";
  if (b.size() >= 4 && ((b[0] == 'I' && b[1] == 'I' && b[2] == 42 && b[3] == 0) || (b[0] == 'M' && b[1] == 'M' && b[2] == 0 && b[3] == 42)))
    return " (it is a TIFF or a TIFF-based camera raw file such as CR2 or NEF; set the camera to JPEG)";
  return "";
}

// T.81 Annex K.3, Tables K.3 to K.6: per table, the count of codes of each length 1..16 and
// the symbols in code order.
constexpr std::array<uint8_t, 16> kDcLuminanceBits = {0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0};
constexpr std::array<uint8_t, 16> kDcChrominanceBits = {0, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0};
constexpr std::array<uint8_t, 12> kDcValues = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};

constexpr std::array<uint8_t, 16> kAcLuminanceBits = {0, 2, 1, 3, 3, 2, 4, 3, 5, 5, 4, 4, 0, 0, 1, 0x7D};
constexpr std::array<uint8_t, 162> kAcLuminanceValues = {
    0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61, 0x07, 0x22, 0x71, 0x14, 0x32, 0x81, 0x91, 0xA1, 0x08,
    0x23, 0x42, 0xB1, 0xC1, 0x15, 0x52, 0xD1, 0xF0, 0x24, 0x33, 0x62, 0x72, 0x82, 0x09, 0x0A, 0x16, 0x17, 0x18, 0x19, 0x1A, 0x25, 0x26, 0x27, 0x28,
    0x29, 0x2A, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49, 0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59,
    0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68, 0x69, 0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x83, 0x84, 0x85, 0x86, 0x87, 0x88, 0x89,
    0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5, 0xA6, 0xA7, 0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6,
    0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3, 0xC4, 0xC5, 0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA, 0xE1, 0xE2,
    0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF1, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8, 0xF9, 0xFA};

constexpr std::array<uint8_t, 16> kAcChrominanceBits = {0, 2, 1, 2, 4, 4, 3, 4, 7, 5, 4, 4, 0, 1, 2, 0x77};
constexpr std::array<uint8_t, 162> kAcChrominanceValues = {
    0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61, 0x71, 0x13, 0x22, 0x32, 0x81, 0x08, 0x14, 0x42, 0x91,
    0xA1, 0xB1, 0xC1, 0x09, 0x23, 0x33, 0x52, 0xF0, 0x15, 0x62, 0x72, 0xD1, 0x0A, 0x16, 0x24, 0x34, 0xE1, 0x25, 0xF1, 0x17, 0x18, 0x19, 0x1A, 0x26,
    0x27, 0x28, 0x29, 0x2A, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49, 0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58,
    0x59, 0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68, 0x69, 0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x82, 0x83, 0x84, 0x85, 0x86, 0x87,
    0x88, 0x89, 0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5, 0xA6, 0xA7, 0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4,
    0xB5, 0xB6, 0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3, 0xC4, 0xC5, 0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA,
    0xE2, 0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8, 0xF9, 0xFA};

constexpr size_t SumBits(const std::array<uint8_t, 16>& bits) {
  size_t n = 0;
  for (uint8_t b : bits) n += b;
  return n;
}
static_assert(SumBits(kDcLuminanceBits) == kDcValues.size());
static_assert(SumBits(kDcChrominanceBits) == kDcValues.size());
static_assert(SumBits(kAcLuminanceBits) == kAcLuminanceValues.size());
static_assert(SumBits(kAcChrominanceBits) == kAcChrominanceValues.size());

template <size_t N>
void AppendTable(std::vector<uint8_t>& out, uint8_t class_and_id, const std::array<uint8_t, 16>& bits, const std::array<uint8_t, N>& values) {
  out.push_back(class_and_id);
  out.insert(out.end(), bits.begin(), bits.end());
  out.insert(out.end(), values.begin(), values.end());
}

}  // namespace

Result<JpegInfo> ReadJpegInfo(std::span<const uint8_t> b) {
  const size_t n = b.size();
  if (n == 0) return InvalidArgument("not a JPEG: no bytes");
  if (n < 2 || b[0] != 0xFF || b[1] != 0xD8) {
    std::string m = "not a JPEG: starts with ";
    m += Hex(b[0]);
    if (n > 1) m += ' ' + Hex(b[1]);
    return InvalidArgument(m + " instead of the SOI marker 0xFF 0xD8" + Sniff(b));
  }
  JpegInfo info;
  bool seen_sof = false;
  size_t pos = 2;
  while (true) {
    if (pos >= n) return DataLoss("truncated JPEG: " + std::to_string(n) + " bytes end before the start of scan (SOS)");
    if (b[pos] != 0xFF) return DataLoss("corrupt JPEG: expected a marker at offset " + std::to_string(pos) + ", found " + Hex(b[pos]));
    while (pos < n && b[pos] == 0xFF) ++pos;  // fill bytes
    if (pos >= n) return DataLoss("truncated JPEG: " + std::to_string(n) + " bytes end inside a marker");
    const size_t at = pos - 1;
    const uint8_t m = b[pos++];
    const std::string where = " at offset " + std::to_string(at);
    if (m == 0x00) return DataLoss("corrupt JPEG: stuffed byte 0xFF 0x00" + where + " outside a scan");
    if (m == 0xD8) return DataLoss("corrupt JPEG: a second SOI" + where);
    if (m == 0xD9) return DataLoss("corrupt JPEG: EOI" + where + " before any scan (SOS)");
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD7)) continue;  // TEM and RSTn stand alone
    if (pos + 2 > n) return DataLoss("truncated JPEG: " + MarkerName(m) + where + " has no length");
    const size_t len = size_t(b[pos]) << 8 | b[pos + 1];
    if (len < 2) return DataLoss("corrupt JPEG: " + MarkerName(m) + where + " has length " + std::to_string(len) + ", less than 2");
    if (pos + len > n)
      return DataLoss("truncated JPEG: " + MarkerName(m) + " segment" + where + " needs " + std::to_string(len) + " bytes, only " +
                      std::to_string(n - pos) + " remain");
    const uint8_t* p = &b[pos + 2];
    const size_t plen = len - 2;
    if (IsSof(m)) {
      if (seen_sof) return DataLoss("corrupt JPEG: a second frame header (" + MarkerName(m) + ")" + where);
      if (plen < 6) return DataLoss("corrupt JPEG: " + MarkerName(m) + where + " is " + std::to_string(len) + " bytes, too short for a frame header");
      info.sof_marker = m;
      info.precision_bits = p[0];
      info.height = p[1] << 8 | p[2];
      info.width = p[3] << 8 | p[4];
      info.components = p[5];
      if (info.components == 0 || plen < 6 + 3 * size_t(info.components))
        return DataLoss("corrupt JPEG: " + MarkerName(m) + where + " declares " + std::to_string(info.components) + " components in a " +
                        std::to_string(len) + "-byte segment");
      if (info.width == 0) return DataLoss("corrupt JPEG: " + MarkerName(m) + where + " gives width 0");
      if (info.height == 0) return InvalidArgument("unsupported JPEG: " + MarkerName(m) + where + " leaves the height to a later DNL marker");
      seen_sof = true;
    } else if (m == 0xC4) {
      info.has_huffman_tables = true;
    } else if (m == 0xDA) {
      if (!seen_sof) return DataLoss("corrupt JPEG: scan (SOS)" + where + " before any frame header (SOF)");
      info.first_scan_offset = at;
      // Entropy-coded data stuffs every 0xFF with 0x00, so 0xFF 0xD9 after the scan header is EOI.
      for (size_t i = n - 1; i > pos + len && !info.has_end_marker; --i) info.has_end_marker = b[i - 1] == 0xFF && b[i] == 0xD9;
      return info;
    }
    pos += len;
  }
}

std::vector<uint8_t> InsertDefaultHuffmanTables(std::span<const uint8_t> jpeg, const JpegInfo& info) {
  std::vector<uint8_t> out(jpeg.begin(), jpeg.end());
  if (info.has_huffman_tables || info.arithmetic_coding()) return out;
  HAIR_CHECK(info.first_scan_offset + 1 < jpeg.size() && jpeg[info.first_scan_offset] == 0xFF && jpeg[info.first_scan_offset + 1] == 0xDA);
  std::vector<uint8_t> dht = {0xFF, 0xC4, 0, 0};
  AppendTable(dht, 0x00, kDcLuminanceBits, kDcValues);
  AppendTable(dht, 0x10, kAcLuminanceBits, kAcLuminanceValues);
  AppendTable(dht, 0x01, kDcChrominanceBits, kDcValues);
  AppendTable(dht, 0x11, kAcChrominanceBits, kAcChrominanceValues);
  const size_t len = dht.size() - 2;
  dht[2] = uint8_t(len >> 8);
  dht[3] = uint8_t(len & 0xFF);
  out.insert(out.begin() + std::ptrdiff_t(info.first_scan_offset), dht.begin(), dht.end());
  return out;
}

}  // namespace hair::node
