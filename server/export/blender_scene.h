// The Blender side of the export (issue 14 item 3, thesis §5.1-5.2): the scene spec the shipped
// script server/export/blender/hair_scene.py builds and renders from, the conversion of a
// calibrated OpenCV camera into a Blender camera, and running Blender as a child process.
// Blender's world is Z-up; the spec holds everything already in it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

// Blender's world from the pipeline's subject frame (+Y up, +Z toward station 1): x stays,
// Blender's +Z is the subject's +Y (up) and Blender's +Y the subject's -Z, so station 1 looks at
// the head from Blender's -Y, as Blender's "front" view does.
RigidTransform BlenderFromSubject();

// A Blender perspective camera: sensor fit HORIZONTAL, so lens_mm / sensor_width_mm = fx / width
// and the shifts are in units of the image width.
struct BlenderCamera {
  int station_id = 0;
  int width_px = 0, height_px = 0;  // render resolution
  double sensor_width_mm = 36;
  double lens_mm = 0;
  double shift_x = 0, shift_y = 0;
  // Blender's pixel aspect (each >= 1): its ycor = aspect_y / aspect_x equals fx / fy.
  double pixel_aspect_x = 1, pixel_aspect_y = 1;
  // Blender camera axes (looks down -Z, +Y up) to the world.
  Eigen::Matrix4d world_from_camera = Eigen::Matrix4d::Identity();
};

// `k` scaled to width_px wide (height rounded in proportion); the principal point scales about
// the image corner (pixel centres at integers, OpenCV's convention). Distortion is kept.
Intrinsics ScaleIntrinsics(const Intrinsics& k, int width_px);

// The Blender camera that sees what an OpenCV pinhole camera with intrinsics `k` (at its own
// size) at pose world_from_opencv sees, rendered width_px wide. Lens distortion is not
// modelled (Blender renders a pinhole image; see DistortRenderFile).
BlenderCamera BlenderCameraFromOpenCv(int station_id, const Intrinsics& k, const RigidTransform& world_from_opencv, int width_px,
                                      double sensor_width_mm = 36);

// Blender's projection of a world point into the render, in OpenCV pixel coordinates (the
// top-left pixel's centre at 0,0); nullopt behind the camera. Follows Blender's view plane
// (BKE_camera_params_compute_viewplane) so that tests can check the conversion.
std::optional<Eigen::Vector2d> ProjectBlenderCamera(const BlenderCamera& c, const Eigen::Vector3d& p_world);

struct BlenderLight {
  Eigen::Vector3d location_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();  // the light faces this point
  double size_m = 1.0;                                 // square area light's side
  double power_w = 100;
};

// The emitter: the skull ellipsoid shaped toward a head, or a head mesh.
struct BlenderEmitter {
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();  // world
  Eigen::Vector3d semi_axes_m{0.09, 0.1, 0.1};         // along the world's x, y, z
  double lower_stretch = 1.35;                         // below the equator the head reaches this many semi-axes down (a chin)
  double jaw_taper = 0.22;                             // and narrows by this fraction at the bottom
  std::filesystem::path mesh;                          // a head mesh (.obj or .ply) instead of the ellipsoid
  Eigen::Matrix4d world_from_mesh = Eigen::Matrix4d::Identity();
};

struct BlenderSceneSpec {
  std::vector<Strand> guides;  // world, metres, root first; every guide with the same number of points
  BlenderEmitter emitter;
  bool roots_to_emitter = true;  // move each guide (rigidly) so its root lies on the emitter
  std::vector<BlenderCamera> cameras;
  std::vector<std::filesystem::path> camera_outputs;      // beauty render per camera (PNG)
  std::vector<std::filesystem::path> silhouette_outputs;  // per camera: transparent film, head held out (RGBA PNG); empty: none
  std::vector<BlenderLight> lights;
  double ambient = 0.25;                             // world background grey, linear
  std::array<double, 3> hair_rgb{0.3, 0.2, 0.1};     // sRGB 0..1
  std::array<double, 3> head_rgb{0.80, 0.62, 0.52};  // sRGB 0..1
  int samples = 16;
  int silhouette_samples = 4;
  int children = 4;           // rendered SIMPLE children per guide
  int display_children = 4;   // viewport (and Alembic) children per guide
  double child_radius = 0.4;  // the thesis's children radius, in units of child_radius_unit_m
  double child_radius_unit_m = 0.02;
  double strand_diameter_m = 0.0005;  // at the root; the tip is 0.3 of it
  int render_step = 3;                // Blender's render steps: 2^n segments between keys
  int threads = 2;
  std::filesystem::path blend, alembic, result_json;
  bool simulate = false;
  int sim_frames = 24, sim_width_px = 160, sim_height_px = 107, sim_samples = 4;
  double sim_turn_deg = 35;
  Eigen::Vector3d sim_pivot_m = Eigen::Vector3d::Zero();
  std::filesystem::path sim_dir;
};

// The spec as JSON for hair_scene.py. Errors: no guide, guides of differing point counts or of
// fewer than 2 points, a camera without an output, outputs and cameras of different counts.
Result<std::string> BlenderSceneSpecJson(const BlenderSceneSpec& spec);

// One run of a child process (Blender) with its standard output and error in a log file.
struct ChildRun {
  int exit_code = -1;  // -1: killed by a signal or could not start
  double wall_s = 0;
};

// Starts `executable` (looked up on PATH when it has no '/') with args, its stdout and stderr
// into log_path, and waits. Every new complete log line goes to on_line; when on_line returns
// false the process (its own process group) gets SIGTERM, then SIGKILL, and the result is a
// kCancelled status. Errors: it could not start (the executable named).
Result<ChildRun> RunChildProcess(const std::string& executable, const std::vector<std::string>& args, const std::filesystem::path& log_path,
                                 const std::function<bool(const std::string& line)>& on_line = {});

// The last n lines of a text file ("" when unreadable).
std::string LastLines(const std::filesystem::path& path, int n);

}  // namespace hair
