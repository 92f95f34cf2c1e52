// Self-shadowing for the simulator's photos: per directional light, an opacity volume of the hair
// (opacity shadow maps, Kim & Neumann 2001: uniform slices along the light, accumulated front to back)
// and a depth map of the opaque occluders (head, body). Built once per scene, read by every camera.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/status.h"
#include "common/core/types.h"

namespace hair::sim {

struct Lighting;

struct ShadowMapOptions {
  // Edge of one opacity voxel, metres, 0.0005..0.02.
  double voxel_m = 0.0025;
  // The maps cover the hair's bounding box grown by this on every side, metres, 0..0.5.
  double margin_m = 0.03;
  // Share of a wisp's projected width (2 x wisp radius) that stops light, 0..1. At the default a
  // 30,000-strand head passes about 40 % of a light 1 cm inside the crown and 12 % at 2 cm.
  double strand_opacity = 0.25;
  // Texel of the opaque occluders' depth map, metres, 0.0002..0.02.
  double occluder_texel_m = 0.0015;
  // A surface point is shadowed by an occluder that lies more than this in front of it, metres, 0..0.1.
  double occluder_bias_m = 0.006;
  // Most voxels of one light's volume (memory guard), 1e4..1e9.
  double max_voxels = 6e7;
  Status Validate() const;
};

// One light's maps. Light frame: x, y across the light, z along it away from the light.
struct ShadowMap {
  Eigen::Matrix3f light_from_rig = Eigen::Matrix3f::Identity();
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();  // light-frame corner of voxel (0, 0, 0)
  float voxel_m = 0.0025f;
  int nx = 0, ny = 0, nz = 0;
  // Optical depth from the light to the centre of each voxel, x fastest, then y, then z.
  std::vector<float> tau;
  // Light-frame z of the nearest opaque occluder per texel (+inf where none), over the same area.
  float texel_m = 0.0015f;
  int mx = 0, my = 0;
  std::vector<float> occluder_z;
  float occluder_bias_m = 0.006f;
  // Share of this light that reaches rig point p: 1 outside the maps.
  float Transmittance(const Eigen::Vector3f& p_rig, bool test_occluders = true) const;
  // Optical depth of the hair alone in front of p (0 outside the maps).
  float OpticalDepth(const Eigen::Vector3f& p_rig) const;
};

struct ShadowMaps {
  std::vector<ShadowMap> lights;  // parallel to Lighting::lights
  // The Transmittance of every light at every point of the strands the maps were built from, light
  // fastest: the hair's shadowing does not depend on the camera, so it is looked up once per scene.
  std::vector<float> point_transmittance;
  std::vector<uint32_t> strand_offset;  // first point of each strand, and the total at the end
  // Strand i's transmittances (points x lights), or null when it does not have `points` points here.
  const float* StrandTransmittance(size_t strand, size_t points) const;
};

// The maps of every light of `lighting` over the strands' bounding box (nothing when there are no
// strands). Strands are wisps of wisp_radius_m; occluders are opaque meshes in the rig frame. The
// lights are built on threads of their own; the result does not depend on them.
Result<ShadowMaps> BuildShadowMaps(const ShadowMapOptions& options, const Lighting& lighting, const std::vector<Strand>& strands,
                                   double wisp_radius_m, const std::vector<const TriangleMesh*>& occluders);

// A scene's shadow maps, built by the first render that asks and shared read-only with every later
// one, on any thread. The inputs are fingerprinted, so a changed scene gets new maps; a few recent
// sets are kept.
class ShadowMapCache {
 public:
  Result<std::shared_ptr<const ShadowMaps>> Get(const ShadowMapOptions& options, const Lighting& lighting, const std::vector<Strand>& strands,
                                                double wisp_radius_m, const std::vector<const TriangleMesh*>& occluders);
  // How many times maps were built (for tests).
  int builds() const;

 private:
  mutable std::mutex mu_;
  std::vector<std::pair<uint64_t, std::shared_ptr<const ShadowMaps>>> entries_;
  int builds_ = 0;
};

}  // namespace hair::sim
