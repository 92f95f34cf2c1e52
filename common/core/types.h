// Plain data types shared by node and server: intrinsics, ids, depth and colour images.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace hair {

// 1-based station number around the rig (1 = front, then counter-clockwise seen from above).
using StationId = int;
using CaptureId = std::string;

// Pinhole intrinsics with OpenCV's 5-parameter distortion (k1, k2, p1, p2, k3).
struct Intrinsics {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 5> distortion{0, 0, 0, 0, 0};
  bool HasDistortion() const {
    for (double d : distortion)
      if (d != 0) return true;
    return false;
  }
  bool operator==(const Intrinsics&) const = default;
};

// Depth in integer counts of unit_m metres (0 = no reading), row-major.
struct DepthImage {
  int width = 0;
  int height = 0;
  double unit_m = 1e-3;
  std::vector<uint16_t> data;
  DepthImage() = default;
  DepthImage(int w, int h, double unit = 1e-3) : width(w), height(h), unit_m(unit), data(size_t(w) * h, 0) {}
  uint16_t& at(int u, int v) { return data[size_t(v) * width + u]; }
  uint16_t at(int u, int v) const { return data[size_t(v) * width + u]; }
};

// 8-bit interleaved RGB, row-major.
struct ColorImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;
  ColorImage() = default;
  ColorImage(int w, int h) : width(w), height(h), rgb(size_t(w) * h * 3, 0) {}
};

// One strand: an ordered polyline from root to tip, metres.
struct Strand {
  std::vector<std::array<float, 3>> points;
};

}  // namespace hair
