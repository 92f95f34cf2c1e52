// Sensor models: Kinect v1 depth through quantised disparity, the IR image, Kinect RGB and the DSLR photo.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"
#include "common/sim/raster.h"

namespace hair::sim {

struct KinectDepthOptions {
  // Baseline between IR projector and IR camera, metres (Kinect v1: 7.5 cm).
  double baseline_m = 0.075;
  // Disparity quantisation step, pixels (Kinect v1: 1/8).
  double disparity_step_px = 0.125;
  // Depth noise: sigma_z = noise_k * z^2 (Khoshelham & Elberink 2012: 1.4e-3 per metre).
  double noise_k = 1.4e-3;
  // Readings outside this range are dropped, metres.
  double min_depth_m = 0.5;
  double max_depth_m = 4.0;
  // Drop pixels whose surface is seen more obliquely than this, degrees.
  double max_incidence_deg = 78.0;
  // Relative depth jump to a neighbour that makes a pixel a hole (the far side of an edge).
  double edge_jump_ratio = 0.03;
  // Random dropout per pixel on surfaces and on hair.
  double dropout = 0.01;
  double hair_dropout = 0.06;
  Status Validate() const;
};

// What does not change from frame to frame of a still scene: per depth pixel the true depth, or 0
// where range, incidence or a depth edge rule it out, and whether it sees hair.
struct KinectStatic {
  int width = 0, height = 0;
  double bf = 0;  // baseline times focal length, metre-pixels
  std::vector<float> z_m;
  std::vector<uint8_t> hair;
};
KinectStatic PrepareKinectDepth(const Frame& ir_render, double ir_fx, const Eigen::Vector2i& ir_to_depth_offset_px,
                                const KinectDepthOptions& options);
// One noisy frame from the static part: dropout, disparity noise and quantisation.
DepthImage SimulateKinectDepth(const KinectStatic& prepared, const KinectDepthOptions& options, double unit_m, std::mt19937_64& rng);

// One noisy Kinect depth frame (counts of unit_m) from a noise-free render in the IR camera's geometry.
// The render must carry normals. The frame is moved by the IR-to-depth offset: depth pixel (u, v)
// holds what IR pixel (u + offset.x, v + offset.y) saw.
DepthImage SimulateKinectDepth(const Frame& ir_render, double ir_fx, const Eigen::Vector2i& ir_to_depth_offset_px, const KinectDepthOptions& options,
                               double unit_m, std::mt19937_64& rng);

// The IR camera's image with the projector covered: the board's pattern under an on-axis lamp.
std::vector<uint8_t> SimulateIrImage(const Frame& ir_render, std::mt19937_64& rng);

struct ColorSensorOptions {
  // Gaussian sensor noise, in 8-bit counts.
  double noise_counts = 2.0;
  // Exposure multiplier before the sRGB-like gamma, (0, 16].
  double exposure = 1.6;
  Status Validate() const;
};
// Linear render to an 8-bit gamma-encoded RGB image with sensor noise.
ColorImage DevelopColor(const Frame& render, const ColorSensorOptions& options, std::mt19937_64& rng);

}  // namespace hair::sim
