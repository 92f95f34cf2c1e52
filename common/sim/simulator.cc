#include "common/sim/simulator.h"

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "common/codec/image_codec.h"
#include "common/core/clock.h"
#include "common/core/stopwatch.h"
#include "common/geometry/depth.h"
#include "common/sim/raster.h"
#include "common/sim/rig.h"
#include "common/sim/studio.h"

namespace hair::sim {

std::vector<Eigen::Vector3f> FaceNormals(const TriangleMesh& m) {
  std::vector<Eigen::Vector3f> n(m.vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& t : m.triangles) {
    Eigen::Vector3f f = (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
    for (int k = 0; k < 3; ++k) n[t[k]] += f;
  }
  for (auto& v : n) v = v.norm() > 0 ? v.normalized() : Eigen::Vector3f::UnitY();
  return n;
}

Scene MakeStudio() {
  // The default studio (studio.h) lit for board captures: its options are valid, so the room is always there.
  Scene s;
  auto meshes = MakeStudioMeshes(StudioOptions{});
  if (meshes.ok()) s.meshes = std::move(meshes).value();
  s.lighting = Lighting::Calibration();
  return s;
}

Status StationRenderOptions::Validate() const {
  if (depth_frames < 1 || depth_frames > 255) return InvalidArgument("depth_frames must be 1..255, got " + std::to_string(depth_frames));
  if (depth_unit_m < 1e-5 || depth_unit_m > 1e-2) return InvalidArgument("depth_unit_m must be 1e-5..1e-2 m");
  if (frame_unit_m < 1e-5 || frame_unit_m > 1e-2) return InvalidArgument("frame_unit_m must be 1e-5..1e-2 m");
  if (jpeg_quality < 50 || jpeg_quality > 100) return InvalidArgument("jpeg_quality must be 50..100");
  HAIR_RETURN_IF_ERROR(rgb.Validate().WithContext("Kinect RGB"));
  HAIR_RETURN_IF_ERROR(dslr_sensor.Validate().WithContext("DSLR"));
  return kinect.Validate();
}

namespace {

// The scene's shadow maps (built on first use, shared afterwards), or null when there is no hair or
// the shadow options are unusable (the photo is then rendered unshadowed).
std::shared_ptr<const ShadowMaps> SceneShadows(const Scene& scene) {
  if (!scene.hair || scene.hair->strands.empty()) return nullptr;
  std::vector<const TriangleMesh*> occluders;
  if (scene.head) occluders.push_back(&scene.head->mesh);
  for (const SceneMesh& m : scene.meshes)
    if (m.material == Material::kSkin || m.material == Material::kClothing) occluders.push_back(&m.mesh);
  ShadowMapCache local;
  ShadowMapCache& cache = scene.shadow_cache ? *scene.shadow_cache : local;
  auto maps = cache.Get(scene.shadow_maps, scene.lighting, scene.hair->strands, scene.hair->wisp_radius_m, occluders);
  return maps.ok() ? *maps : nullptr;
}

Frame RenderView(const Scene& scene, const RenderCamera& cam, RenderOptions ro, bool photo_strands) {
  ro.lighting = scene.lighting;
  std::shared_ptr<const ShadowMaps> shadows;
  if (ro.shade && photo_strands && ro.hair_shading == HairShading::kMarschner) shadows = SceneShadows(scene);
  ro.shadows = shadows.get();
  Frame f = MakeFrame(cam, ro);
  for (const SceneMesh& m : scene.meshes) {
    if (m.vertex_normals.size() == m.mesh.vertices.size())
      DrawMesh(cam, m.mesh, m.vertex_normals, m.material, {m.albedo}, ro, &f);
    else
      DrawMesh(cam, m.mesh, FaceNormals(m.mesh), m.material, {m.albedo}, ro, &f);
  }
  if (scene.head) {
    SurfaceMaterial skin{scene.skin_albedo};
    if (scene.hair) {
      skin.alt_triangles = &scene.head->scalp_triangle;
      skin.alt_albedo = 0.5 * scene.hair->color;
    }
    DrawMesh(cam, scene.head->mesh, scene.head->vertex_normals, Material::kSkin, skin, ro, &f);
  }
  if (scene.board) DrawBoard(cam, *scene.board, ro, &f);
  if (scene.hair) {
    if (photo_strands)
      DrawStrandsShaded(cam, scene.hair->strands, scene.hair->wisp_radius_m, scene.hair->color, ro, &f, &scene.hair->strand_albedo);
    else
      DrawStrandsSolid(cam, scene.hair->strands, scene.hair->wisp_radius_m, &f);
  }
  return f;
}

}  // namespace

double SceneHairIrAlbedo(const Scene& scene) {
  if (!scene.hair) return HairIrAlbedo(HairModel{}.color);
  if (scene.hair->strand_albedo.empty()) return HairIrAlbedo(scene.hair->color);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& a : scene.hair->strand_albedo) sum += a.cast<double>();
  return HairIrAlbedo(sum / double(scene.hair->strand_albedo.size()));
}

KinectDepthOptions StationKinect(const KinectDepthOptions& o, int station_id) {
  KinectDepthOptions k = o;
  k.hair_hole_seed = o.hair_hole_seed * 1000003 + uint64_t(station_id);
  return k;
}

StationViews RenderStationViews(const Scene& scene, const StationCalibration& st) {
  StationViews v;
  RenderOptions geo;
  geo.shade = false;
  geo.normals = true;
  geo.board_supersample = 2;
  v.ir = RenderView(scene, RenderCamera(st.ir, DepthFromRig(st)), geo, false);
  v.rgb = RenderView(scene, RenderCamera(st.rgb, RgbFromRig(st)), RenderOptions{}, true);
  v.ir_fx = st.ir.fx;
  v.ir_to_depth_offset_px = {int(std::lround(st.ir_to_depth_offset_px.x())), int(std::lround(st.ir_to_depth_offset_px.y()))};
  v.depth = PrepareKinectDepth(v.ir, v.ir_fx, v.ir_to_depth_offset_px, StationKinect({}, st.station_id), SceneHairIrAlbedo(scene));
  return v;
}

Frame RenderDslrView(const Scene& scene, const StationCalibration& st) {
  return RenderView(scene, RenderCamera(st.dslr, DslrFromRig(st)), RenderOptions{}, true);
}

namespace {

Frame RenderDslrView(const Scene& scene, const StationCalibration& st, HairShading hair_shading) {
  RenderOptions ro;
  ro.hair_shading = hair_shading;
  return RenderView(scene, RenderCamera(st.dslr, DslrFromRig(st)), ro, true);
}

}  // namespace

Result<std::vector<uint8_t>> ExposeDslrJpeg(const Frame& view, const StationRenderOptions& o, std::mt19937_64& rng) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  return EncodeColorJpeg(DevelopDslr(view, o.dslr_sensor, rng), o.jpeg_quality);
}

Result<std::vector<uint8_t>> RenderDslrJpeg(const Scene& scene, const StationCalibration& st, const StationRenderOptions& o,
                                            std::vector<uint8_t>* hair_mask) {
  std::mt19937_64 rng(o.seed * 7919 + uint64_t(st.station_id) + 101);
  Frame dslr = RenderDslrView(scene, st, o.hair_shading);
  if (hair_mask) {
    hair_mask->assign(dslr.hair_alpha.size(), 0);
    for (size_t i = 0; i < dslr.hair_alpha.size(); ++i) (*hair_mask)[i] = dslr.hair_alpha[i] > 0.5f ? 255 : 0;
  }
  return ExposeDslrJpeg(dslr, o, rng);
}

DepthImage NextDepthFrame(const StationViews& v, const StationRenderOptions& o, std::mt19937_64& rng) {
  return SimulateKinectDepth(v.depth, o.kinect, o.frame_unit_m, rng);
}

Result<StationCapture> RenderStation(const Scene& scene, const StationCalibration& st, const StationRenderOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch watch;
  StationCapture cap;
  cap.station_id = st.station_id;
  std::mt19937_64 rng(o.seed * 7919 + uint64_t(st.station_id));

  // Depth and IR: one noise-free render in the IR camera's geometry, then N noisy Kinect frames.
  RenderCamera ir_cam(st.ir, DepthFromRig(st));
  RenderOptions geo;
  geo.shade = false;
  geo.normals = true;
  geo.board_supersample = 2;
  Frame ir = RenderView(scene, ir_cam, geo, false);
  Eigen::Vector2i off(int(std::lround(st.ir_to_depth_offset_px.x())), int(std::lround(st.ir_to_depth_offset_px.y())));
  std::vector<DepthImage> frames;
  const KinectStatic prepared = PrepareKinectDepth(ir, st.ir.fx, off, StationKinect(o.kinect, st.station_id), SceneHairIrAlbedo(scene));
  for (int k = 0; k < o.depth_frames; ++k) frames.push_back(SimulateKinectDepth(prepared, o.kinect, o.frame_unit_m, rng));
  TemporalFilterResult filtered = TemporalFilter(frames);
  cap.depth = QuantizeDepth(filtered, o.depth_unit_m);
  cap.depth_count = filtered.count;
  if (o.ir) cap.ir = SimulateIrImage(ir, rng);

  // Truth in the depth camera: hair mask in depth-image geometry and per-point strand visibility.
  cap.truth.hair_mask_depth.assign(size_t(ir.width) * ir.height, 0);
  for (int v = 0; v < ir.height; ++v)
    for (int u = 0; u < ir.width; ++u) {
      int su = u + off.x(), sv = v + off.y();
      if (su < 0 || sv < 0 || su >= ir.width || sv >= ir.height) continue;
      if (ir.material[ir.Index(su, sv)] == Material::kHair) cap.truth.hair_mask_depth[size_t(v) * ir.width + u] = 255;
    }
  if (scene.hair) {
    for (const Strand& s : scene.hair->strands) {
      std::vector<uint8_t> vis(s.points.size(), 0);
      for (size_t i = 0; i < s.points.size(); ++i) {
        Eigen::Vector3d pc = ir_cam.cam_from_rig() * Eigen::Vector3d(s.points[i][0], s.points[i][1], s.points[i][2]);
        Eigen::Vector2d px;
        if (!ir_cam.ToPixel(pc, &px)) continue;
        int u = int(std::lround(px.x())), v = int(std::lround(px.y()));
        if (u < 0 || v < 0 || u >= ir.width || v >= ir.height) continue;
        // Visible when nothing is more than 3 mm in front of it along its pixel.
        vis[i] = pc.z() <= ir.z_m[ir.Index(u, v)] + 0.003 ? 1 : 0;
      }
      cap.truth.strand_point_visible.push_back(std::move(vis));
    }
  }

  RenderOptions photo;
  photo.hair_shading = o.hair_shading;
  RenderCamera rgb_cam(st.rgb, RgbFromRig(st));
  Frame rgb = RenderView(scene, rgb_cam, photo, true);
  cap.kinect_rgb = DevelopColor(rgb, o.rgb, rng);

  if (o.dslr) {
    HAIR_ASSIGN_OR_RETURN(cap.dslr_jpeg, RenderDslrJpeg(scene, st, o, &cap.truth.hair_mask_dslr));
  }
  cap.render_time_s = watch.ElapsedS();
  return cap;
}

}  // namespace hair::sim
