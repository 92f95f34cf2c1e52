// One station's cloud (thesis §3.2, §3.3.2): the filtered depth deprojected, flying pixels and
// outliers removed, normals, the Kinect colour through the registration (3.4)-(3.6) and the
// DSLR texture through the projective model.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/codec/jpeg_region.h"
#include "common/core/point_cloud.h"
#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/geometry/depth.h"

namespace hair::fusion {

// Decodes the rectangle (x0, y0, width, height) of a station's DSLR still at full resolution, RGB.
using DslrRegionReader = std::function<Result<JpegRegion>(int x0, int y0, int width, int height)>;

struct StationInput {
  int station_id = 0;
  DepthImage depth;       // the session's temporally filtered depth
  ColorImage kinect_rgb;  // empty: no Kinect colour
  DslrRegionReader dslr;  // empty: no DSLR still
};

// A station's points in its own (depth camera) frame. Per point: position, Kinect colour
// (`cloud.colors`), normal towards the camera, depth pixel, and the DSLR colour where the DSLR
// sees the point.
struct StationCloud {
  int station_id = 0;
  int width = 0, height = 0;
  PointCloud cloud;
  std::vector<int32_t> pixel;                       // v * width + u
  std::vector<float> roughness;                     // per point, metres (OrganizedNormals)
  std::vector<std::array<uint8_t, 3>> dslr_colors;  // empty, or one per point
  std::vector<uint8_t> dslr_seen;                   // 1 where dslr_colors holds the DSLR's colour
};

struct FlyingPixelOptions {
  // Neighbours whose depth differs by more than jump_per_m2 * z^2 + jump_min_m are across an edge.
  double jump_per_m2 = 0.006;
  double jump_min_m = 0.006;
  // A pixel with fewer neighbours on its side of every edge than this (of 8) is dropped too, 0..8.
  int min_support = 2;
  Status Validate() const;
};

// Drops a pixel that lies between a nearer and a farther neighbour on opposite sides (the
// mixed readings a temporal mean makes at a depth edge), or that has fewer than min_support
// neighbours at its own depth. Returns how many it dropped.
size_t RemoveFlyingPixels(const FlyingPixelOptions& options, OrganizedPoints& points);

// Normals from the principal axes of each pixel's (2r+1)^2 window, over the neighbours at its own
// depth, turned towards the camera. Zero where fewer than 5 neighbours are valid. `roughness`, if
// given, receives the RMS distance of the window's points from their plane, metres: skin is
// about the depth noise, hair several times it.
std::vector<Eigen::Vector3f> OrganizedNormals(const OrganizedPoints& points, int radius_px, const FlyingPixelOptions& edges,
                                              std::vector<float>* roughness = nullptr);

struct OutlierOptions {
  // Statistical outlier removal: a point whose mean distance to its `neighbours` nearest is more
  // than `std_ratio` standard deviations above the cloud's mean is dropped. 0 neighbours = off.
  int neighbours = 16;
  double std_ratio = 2.5;
  Status Validate() const;
};

// Indices of the points statistical outlier removal keeps (PCL StatisticalOutlierRemoval).
std::vector<int> StatisticalInliers(const std::vector<Eigen::Vector3f>& points, const OutlierOptions& options);

// Valid pixels of `organized` as a station cloud with Kinect colour (black where the
// registration falls outside the colour image) and the given normals.
StationCloud CollectStationCloud(int station_id, const OrganizedPoints& organized, const std::vector<Eigen::Vector3f>& normals,
                                 const std::vector<float>& roughness, const StationCalibration& calibration, const ColorImage& kinect_rgb);
// Keeps the points at `keep` (ascending indices).
void KeepPoints(StationCloud& cloud, const std::vector<int>& keep);

struct DslrTextureOptions {
  // The occlusion test's z-buffer has one cell per factor x factor DSLR pixels (1..64).
  int zbuffer_factor = 8;
  // A point farther from the DSLR than its cell's nearest point by more than this is hidden, metres.
  double occlusion_m = 0.01;
  Status Validate() const;
};
struct DslrTextureSummary : StageSummary {
  DslrTextureSummary() { message = "ProjectDslrTexture was not called."; }
  size_t seen = 0, hidden = 0, outside = 0;
  int region_x0 = 0, region_y0 = 0, region_width = 0, region_height = 0;
  std::string BriefReport() const;
};

// Projects every point into the DSLR (projective model through rgb_from_depth and
// dslr_from_rgb), decodes only the rectangle they cover, and samples its colour where the point
// is the nearest surface the DSLR sees.
Result<DslrTextureSummary> ProjectDslrTexture(const DslrTextureOptions& options, const StationCalibration& calibration, const DslrRegionReader& dslr,
                                              StationCloud& cloud);

}  // namespace hair::fusion
