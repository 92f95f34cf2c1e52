// The rig simulator: renders a scene into the depth, IR, Kinect RGB and DSLR data a station produces,
// together with the ground truth that only evaluation may read.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/core/types.h"
#include "common/geometry/depth.h"
#include "common/io/rig_calibration.h"
#include "common/sim/board.h"
#include "common/sim/hair_growth.h"
#include "common/sim/head.h"
#include "common/sim/raster.h"
#include "common/sim/sensors.h"
#include "common/sim/shadow_map.h"

namespace hair::sim {

// A rigid, Lambert-shaded surface of the scene other than the head and the hair: the studio's
// walls, floor and stands, the body and its clothing, props.
struct SceneMesh {
  std::string name;
  TriangleMesh mesh;                            // rig frame, metres
  std::vector<Eigen::Vector3f> vertex_normals;  // one per vertex; empty means computed from the faces
  Material material = Material::kBackdrop;
  Eigen::Vector3d albedo{0.30, 0.33, 0.37};  // linear RGB, 0..1
};

struct Scene {
  std::optional<Head> head;
  std::optional<HairModel> hair;
  std::optional<Board> board;
  // Everything else in front of the cameras, drawn in this order.
  std::vector<SceneMesh> meshes;
  Eigen::Vector3d skin_albedo{0.62, 0.45, 0.36};
  Lighting lighting = Lighting::Studio();
  // Self-shadowing of the photos: opacity maps of the hair and depth maps of the head and of the
  // kSkin and kClothing meshes, per light.
  ShadowMapOptions shadow_maps;
  // The maps, built by the first shaded render that needs them and then shared read-only by every
  // station and thread; copies of a Scene share the cache, which keys the maps by the scene's content.
  std::shared_ptr<ShadowMapCache> shadow_cache = std::make_shared<ShadowMapCache>();
};
// Vertex normals of a mesh from its faces (area-weighted).
std::vector<Eigen::Vector3f> FaceNormals(const TriangleMesh& mesh);
// The default studio room (studio.h) with no one in it.
Scene MakeStudio();

struct StationRenderOptions {
  // Depth frames averaged by the temporal filter (§3.2.2), 1..255.
  int depth_frames = 8;
  // Metres per count of each Kinect frame (OpenNI's DEPTH_1_MM).
  double frame_unit_m = 1e-3;
  // Metres per count of the filtered depth the session stores (kSessionDepthUnitM, depth.h).
  double depth_unit_m = kSessionDepthUnitM;
  bool dslr = true;
  // Write the IR image (calibration captures).
  bool ir = false;
  // JPEG quality of the DSLR still, 50..100.
  int jpeg_quality = 92;
  // The Kinect depth model; each station's device draws its own hair-hole field (seed + station id).
  KinectDepthOptions kinect;
  ColorSensorOptions rgb{2.0, 1.0};  // exposure 1.0 under the studio key light, as the DSLR
  DslrSensorOptions dslr_sensor;
  // Fibre model of the photos (Kinect RGB and DSLR); kKajiyaKay is the original renderer, unshadowed.
  HairShading hair_shading = HairShading::kMarschner;
  uint64_t seed = 1;
  Status Validate() const;
};

struct StationTruth {
  std::vector<uint8_t> hair_mask_depth;  // depth image geometry, 255 = hair
  std::vector<uint8_t> hair_mask_dslr;   // DSLR geometry, 255 = hair
  // Per strand, per point: 1 when the point is visible from this station's depth camera.
  std::vector<std::vector<uint8_t>> strand_point_visible;
};

struct StationCapture {
  int station_id = 0;
  DepthImage depth;                  // temporally filtered
  std::vector<uint8_t> depth_count;  // readings per pixel
  ColorImage kinect_rgb;
  std::vector<uint8_t> dslr_jpeg;
  std::vector<uint8_t> ir;  // 640x480, when requested
  StationTruth truth;
  double render_time_s = 0;
};

Result<StationCapture> RenderStation(const Scene& scene, const StationCalibration& station, const StationRenderOptions& options);

// The near-infrared albedo of the scene's hair (HairIrAlbedo of its mean strand colour), for the depth model.
double SceneHairIrAlbedo(const Scene& scene);
// A station's Kinect: the options with the hair-hole field of this station's device.
KinectDepthOptions StationKinect(const KinectDepthOptions& options, int station_id);

// A station's noise-free views of a still scene, rendered once. A live stream (the OpenNI2
// driver plugin) adds fresh sensor noise to them for every frame.
struct StationViews {
  Frame ir;   // IR camera geometry, with normals, for the depth model
  Frame rgb;  // Kinect RGB, shaded
  double ir_fx = 0;
  Eigen::Vector2i ir_to_depth_offset_px{0, 0};
  KinectStatic depth;  // the frame-independent part of the depth model, at default options
};
StationViews RenderStationViews(const Scene& scene, const StationCalibration& station);
// The DSLR still in two steps: the noise-free view of a still scene (rendered once), then a
// fresh exposure of it as the camera's JPEG.
Frame RenderDslrView(const Scene& scene, const StationCalibration& station);
Result<std::vector<uint8_t>> ExposeDslrJpeg(const Frame& view, const StationRenderOptions& options, std::mt19937_64& rng);
// The DSLR still of one station as the camera's JPEG, and its hair mask.
Result<std::vector<uint8_t>> RenderDslrJpeg(const Scene& scene, const StationCalibration& station, const StationRenderOptions& options,
                                            std::vector<uint8_t>* hair_mask = nullptr);
// One live Kinect depth frame from the views.
DepthImage NextDepthFrame(const StationViews& views, const StationRenderOptions& options, std::mt19937_64& rng);

}  // namespace hair::sim
