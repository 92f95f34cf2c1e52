// Test JPEGs for the still-camera tests: OpenCV's own encodings of a noisy gradient, and the
// marker segments and Huffman tables inside them.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <vector>

namespace hair::node::test_jpeg {

using Bytes = std::vector<uint8_t>;

// A colour image with gradients and seeded noise, so every Huffman table is exercised.
inline cv::Mat TestImage(int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      cv::Vec3b& p = image.at<cv::Vec3b>(v, u);
      p[0] = uint8_t((p[0] / 4) + u * 191 / width);
      p[1] = uint8_t((p[1] / 4) + v * 191 / height);
    }
  return image;
}

inline Bytes Encode(const cv::Mat& image, const std::vector<int>& params = {cv::IMWRITE_JPEG_QUALITY, 90}) {
  Bytes out;
  EXPECT_TRUE(cv::imencode(".jpg", image, out, params));
  return out;
}

inline cv::Mat Decode(const Bytes& jpeg) {
  return cv::imdecode(cv::Mat(1, int(jpeg.size()), CV_8U, const_cast<uint8_t*>(jpeg.data())), cv::IMREAD_COLOR);
}

struct Segment {
  uint8_t marker;
  size_t offset, length;  // offset of the 0xFF; length counts the marker's two bytes too
};

// Marker segments of a well-formed JPEG up to and including the first SOS.
inline std::vector<Segment> SegmentsUpToScan(const Bytes& j) {
  std::vector<Segment> out;
  for (size_t pos = 2; pos + 4 <= j.size();) {
    const size_t len = size_t(j[pos + 2]) << 8 | j[pos + 3];
    out.push_back({j[pos + 1], pos, len + 2});
    if (j[pos + 1] == 0xDA) break;
    pos += len + 2;
  }
  return out;
}

inline Bytes StripHuffmanTables(const Bytes& j) {
  Bytes out(j.begin(), j.begin() + 2);
  size_t end = 2;
  for (const auto& s : SegmentsUpToScan(j)) {
    if (s.marker != 0xC4) out.insert(out.end(), j.begin() + std::ptrdiff_t(s.offset), j.begin() + std::ptrdiff_t(s.offset + s.length));
    end = s.offset + s.length;
  }
  out.insert(out.end(), j.begin() + std::ptrdiff_t(end), j.end());
  return out;
}

// Every Huffman table before the first scan, keyed by its class/id byte: 16 counts, then symbols.
inline std::map<uint8_t, Bytes> HuffmanTables(const Bytes& j) {
  std::map<uint8_t, Bytes> tables;
  for (const auto& s : SegmentsUpToScan(j)) {
    if (s.marker != 0xC4) continue;
    for (size_t p = s.offset + 4; p < s.offset + s.length;) {
      const uint8_t id = j[p];
      size_t symbols = 0;
      for (int i = 1; i <= 16; ++i) symbols += j[p + size_t(i)];
      tables[id] = Bytes(j.begin() + std::ptrdiff_t(p + 1), j.begin() + std::ptrdiff_t(p + 17 + symbols));
      p += 17 + symbols;
    }
  }
  return tables;
}

inline void WriteFile(const std::filesystem::path& path, const Bytes& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

}  // namespace hair::node::test_jpeg
