// The person below the head: neck, shoulders and upper torso, lofted from superellipse
// cross-sections. Wide left to right and thin front to back, as people are, so that a turn of
// the rig about the vertical axis shows in the depth data.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/core/status.h"
#include "common/sim/simulator.h"

namespace hair::sim {

struct BodyOptions {
  // Shoulder width, outside to outside, metres, 0.30..0.55.
  double shoulder_width_m = 0.41;
  // Chest depth, front to back, metres, 0.15..0.35.
  double chest_depth_m = 0.225;
  // Neck half-width and half-depth at the throat, metres, 0.035..0.08 (the ICT head's neck is 0.062 x 0.060).
  double neck_half_width_m = 0.058;
  double neck_half_depth_m = 0.054;
  // Top of the neck, inside the head mesh, and the bottom of the torso, rig frame y in metres
  // (the rig origin is the cranium centre; the ICT head's chin is at -0.12, its neck ends at -0.19..-0.23).
  double neck_top_y_m = -0.105;
  double bottom_y_m = -0.65;
  // Where the skin of the neck ends and the clothing (a crew neck) begins, rig frame y, metres.
  double collar_y_m = -0.18;
  // Linear RGB albedo of the clothing (a dark blue knit) and of the neck skin, 0..1.
  Eigen::Vector3d clothing_albedo{0.05, 0.07, 0.14};
  Eigen::Vector3d skin_albedo{0.62, 0.45, 0.36};
  // Tessellation: points around each cross-section (8..512) and cross-sections per 10 cm of profile (1..100).
  int segments = 96;
  int rings_per_10cm = 12;
  Status Validate() const;
};

// One horizontal cross-section: |x/a|^n + |(z - zc)/b|^n = 1 at height y.
struct BodySection {
  double y = 0, a = 0, b = 0, zc = 0, n = 2;
};

struct Body {
  SceneMesh neck;   // Material::kSkin
  SceneMesh torso;  // Material::kClothing
  // The profile, top to bottom, densely sampled; Section() interpolates it.
  std::vector<BodySection> sections;
  // The cross-section at height y (clamped to the body's extent).
  BodySection Section(double y) const;
  double TopY() const { return sections.front().y; }
  double BottomY() const { return sections.back().y; }
};

Result<Body> MakeBody(const BodyOptions& options);

// Pushes p out of the body inflated by margin_m, along its cross-section; true if it moved.
bool PushOutOfBody(const Body& body, double margin_m, Eigen::Vector3d* p);

}  // namespace hair::sim
