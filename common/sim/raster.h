// A small software renderer for the simulator: z-buffered triangles, the chessboard by ray casting,
// and hair strands as z-tested lines (depth) or anti-aliased, Marschner-shaded (or, as the baseline,
// Kajiya-Kay-shaded) fibres (colour), self-shadowed through the scene's ShadowMaps.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/rigid_transform.h"
#include "common/core/types.h"
#include "common/sim/board.h"
#include "common/sim/hair_shading.h"

namespace hair::sim {

// What a pixel sees. kBackdrop is any part of the studio (walls, floor, stands, props).
enum class Material : uint8_t { kNone = 0, kBackdrop = 1, kSkin = 2, kHair = 3, kBoard = 4, kClothing = 5 };

// A camera to render through. Pixel centres sit at integer coordinates (OpenCV's convention).
class RenderCamera {
 public:
  RenderCamera(const Intrinsics& k, const RigidTransform& cam_from_rig);
  const Intrinsics& intrinsics() const { return k_; }
  const RigidTransform& cam_from_rig() const { return cam_from_rig_; }
  // Ideal (undistorted) normalised coordinates of the ray through continuous pixel (u, v).
  Eigen::Vector2d Ray(double u, double v) const;
  // Camera-frame point to continuous pixel, with distortion; false behind the camera.
  bool ToPixel(const Eigen::Vector3d& p_cam, Eigen::Vector2d* px) const;

 private:
  Intrinsics k_;
  RigidTransform cam_from_rig_;
  std::vector<Eigen::Vector2f> ray_map_;  // coarse grid, only when the lens has distortion
  double max_radius2_ = 1e30;
};

struct Light {
  Eigen::Vector3d direction_to_light;  // rig frame, unit
  double intensity = 1.0;
};

struct Lighting {
  std::vector<Light> lights;
  double ambient = 0.25;
  // Light carried with the camera, towards the scene.
  double camera_fill = 0.35;
  // A photo studio: key from front-left above (1.0), fill from front-right (0.4), rim from behind
  // above (0.8), little ambient, so that shadows read.
  static Lighting Studio();
  // Board captures: the same lights with the room lit flat (ambient 0.25, camera fill 0.35), as an
  // operator lights calibration, so a board turned away from the key light still reads.
  static Lighting Calibration();
};

struct ShadowMaps;

struct SurfaceMaterial {
  Eigen::Vector3d albedo;
  // Triangles flagged here take alt_albedo instead (the scalp, darkened by the hair roots on it).
  const std::vector<uint8_t>* alt_triangles = nullptr;
  Eigen::Vector3d alt_albedo = Eigen::Vector3d::Zero();
};

// What one render produced, per pixel.
struct Frame {
  int width = 0, height = 0;
  std::vector<float> z_m;  // camera z, +inf where nothing was hit
  std::vector<Material> material;
  std::vector<Eigen::Vector3f> normal;  // camera frame, only for RenderOptions::normals
  std::vector<Eigen::Vector3f> color;   // linear RGB, only for RenderOptions::shade
  std::vector<float> hair_alpha;        // accumulated strand coverage, colour renders only
  std::vector<float> board_albedo;      // box-filtered board reflectance where material is board
  size_t Index(int u, int v) const { return size_t(v) * width + u; }
};

struct RenderOptions {
  bool shade = true;          // compute colour
  bool normals = false;       // keep camera-frame normals
  int board_supersample = 4;  // board samples per pixel along each axis (1 = centre only)
  Lighting lighting = Lighting::Studio();
  // Fibre model of DrawStrandsShaded; kKajiyaKay is the original renderer, without shadows.
  HairShading hair_shading = HairShading::kMarschner;
  MarschnerOptions marschner;
  // Per light of `lighting`, read by DrawMesh and the Marschner strands; null: nothing is shadowed.
  const ShadowMaps* shadows = nullptr;
  Status Validate() const;
};

Frame MakeFrame(const RenderCamera& cam, const RenderOptions& options);
void DrawMesh(const RenderCamera& cam, const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& vertex_normals, Material material,
              const SurfaceMaterial& surface, const RenderOptions& options, Frame* frame);
void DrawBoard(const RenderCamera& cam, const Board& board, const RenderOptions& options, Frame* frame);
// Depth-style strands: each segment as a z-tested line at least one pixel wide ("outer strands within the footprint").
void DrawStrandsSolid(const RenderCamera& cam, const std::vector<Strand>& strands, double fibre_radius_m, Frame* frame);
// Photo-style strands: anti-aliased fibres of sub-pixel width blended back to front. kMarschner shades
// each strand point (R, TT, TRT and diffuse under the shadow maps) and interpolates along segments
// binned into screen tiles; kKajiyaKay is the original per-segment shading and global sort.
// strand_albedo, when given and parallel to strands, overrides albedo per strand.
void DrawStrandsShaded(const RenderCamera& cam, const std::vector<Strand>& strands, double fibre_radius_m, const Eigen::Vector3d& albedo,
                       const RenderOptions& options, Frame* frame, const std::vector<Eigen::Vector3f>* strand_albedo = nullptr);

// The studio backdrop: an inward-facing cylinder around the rig, radius and half-height in metres.
TriangleMesh MakeBackdrop(double radius_m, double half_height_m, int segments);

}  // namespace hair::sim
