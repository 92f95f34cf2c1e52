// Plain data the strand pipeline's stages pass to each other (thesis ch. 4): a mask, an
// orientation field and 2D strands in DSLR pixels. Images are row-major; (0, 0) is the top-left
// pixel's centre; x runs right and y down, as OpenCV's.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "common/core/summary.h"

namespace hair::strands {

// One byte per pixel, non-zero = inside (hair, for a hair mask).
struct Mask {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> data;
  Mask() = default;
  Mask(int w, int h, uint8_t value = 0) : width(w), height(h), data(size_t(w) * h, value) {}
  uint8_t& at(int x, int y) { return data[size_t(y) * width + x]; }
  uint8_t at(int x, int y) const { return data[size_t(y) * width + x]; }
  bool empty() const { return width == 0 || height == 0; }
};

// An axis-aligned pixel box: x, y of the top-left corner, width and height, px.
struct PixelBox {
  int x = 0, y = 0, width = 0, height = 0;
  bool empty() const { return width <= 0 || height <= 0; }
};

// What a 2D hair segmentation (segmentation.h's default, segmentation_thesis.h's thesis method)
// did with one photo.
struct SegmentationSummary : StageSummary {
  std::string method;          // "thesis" or "default"
  size_t hair_pixels = 0;      // non-zero pixels of the mask, at the photo's resolution
  PixelBox box;                // the box the method worked in, photo pixels
  double work_scale = 1;       // working image = photo scaled by this (<= 1)
  int seed_hair_px = 0;        // default: working pixels seeded as probable hair
  int seed_background_px = 0;  // default: working pixels seeded as (probable) background
  bool skin_test = false;      // default: the skin test vetoed hair (off when the hair is skin-coloured)
  bool backdrop_test = false;  // default: the backdrop test vetoed hair (off when the hair is backdrop-like)
  bool texture_seeds = false;  // default: textured pixels seeded hair, too few being oriented (kinky hair)
  int guided_radius_px = 0;     // default: the edge snap's window radius, photo px (0 = none)
};

struct SegmentationResult {
  Mask mask;  // the photo's size, 255 = hair, 0 = not
  SegmentationSummary summary;
};

// Per pixel the undirected orientation of the image's fine texture, radians in [0, pi) measured
// from +x toward +y (image down), and a confidence >= 0 (0 = no orientation).
struct OrientationField {
  int width = 0;
  int height = 0;
  std::vector<float> angle_rad;
  std::vector<float> confidence;
  float angle(int x, int y) const { return angle_rad[size_t(y) * width + x]; }
  float conf(int x, int y) const { return confidence[size_t(y) * width + x]; }
};

// A 2D strand: control points in one station's DSLR image, from root to tip, px.
struct Strand2d {
  std::vector<Eigen::Vector2d> points;
};

// A sphere in the rig frame, metres: the skull, and what roots attach to.
struct Sphere {
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  double radius_m = 0;
};

}  // namespace hair::strands
