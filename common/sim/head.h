// The simulated head: an ellipsoid or a mesh (e.g. an ICT-FaceKit OBJ in cm), with its scalp region.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/status.h"

namespace hair::sim {

struct HeadOptions {
  // OBJ mesh of a bald head; empty means the built-in ellipsoid.
  std::filesystem::path mesh_path;
  // Mesh units to metres (ICT-FaceKit is in centimetres: 0.01).
  double mesh_scale = 0.01;
  // Vertices at or past this index are dropped (eyes, teeth, lashes); -1 keeps all.
  int mesh_skin_vertex_count = 11248;
  // Ellipsoid semi-axes (x: ear to ear, y: up, z: front-back), metres.
  Eigen::Vector3d semi_axes_m{0.078, 0.105, 0.098};
  // Ellipsoid tessellation: rings from pole to pole and segments around.
  int rings = 64;
  int segments = 128;
  // Length of the ellipsoid head's neck, a cylinder down from inside the skull, metres, 0.02..0.6.
  double neck_length_m = 0.45;
  Status Validate() const;
};

struct Head {
  TriangleMesh mesh;  // rig frame, metres, centred on the cranium
  std::vector<Eigen::Vector3f> vertex_normals;
  std::vector<uint8_t> scalp_triangle;  // 1 where hair may grow
  // Ellipsoid fitted to the cranium (for a mesh: to its part above the ears; on the ICT head half
  // the cranium lies inside it and nine tenths within 4 % of it): hair collision and root snapping.
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d semi_axes_m{0.078, 0.105, 0.098};
  // For a mesh head: the point of the scaled mesh that became the rig origin (subtracted from
  // every vertex), so that other parts of the same file (the eyes) can be placed with it.
  Eigen::Vector3d mesh_offset_m = Eigen::Vector3d::Zero();
  double ScalpArea() const;
};

Result<Head> MakeHead(const HeadOptions& options);

// True where a head-frame point, normalised by the ellipsoid, lies in the scalp region.
bool IsScalp(const Eigen::Vector3d& normalized);
// Pushes p out of the collision ellipsoid inflated by margin_m; returns true if it moved.
bool PushOutOfHead(const Head& head, double margin_m, Eigen::Vector3d* p);
// Outward unit normal of the collision ellipsoid nearest p.
Eigen::Vector3d EllipsoidNormal(const Head& head, const Eigen::Vector3d& p);

}  // namespace hair::sim
