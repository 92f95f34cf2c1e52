#include "common/sim/raster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "common/geometry/camera.h"
#include "common/sim/raster_detail.h"
#include "common/sim/shadow_map.h"

namespace hair::sim {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kNearM = 0.05;
// The undistortion map is sampled every kMapStep pixels and interpolated; the lens model is smooth
// enough that this costs well under 1e-3 px.
constexpr int kMapStep = 8;
constexpr int kMapPad = 16;

}  // namespace

RenderCamera::RenderCamera(const Intrinsics& k, const RigidTransform& cam_from_rig) : k_(k), cam_from_rig_(cam_from_rig) {
  if (!k.HasDistortion()) return;
  // Past about 1.3 times the image corner the polynomial lens model folds back; nothing there is drawn.
  max_radius2_ = 1.69 * (std::pow(std::max(k.cx, k.width - k.cx) / k.fx, 2) + std::pow(std::max(k.cy, k.height - k.cy) / k.fy, 2));
  int nx = (k.width + 2 * kMapPad) / kMapStep + 2, ny = (k.height + 2 * kMapPad) / kMapStep + 2;
  ray_map_.resize(size_t(nx) * ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      double u = -kMapPad + i * kMapStep, v = -kMapPad + j * kMapStep;
      ray_map_[size_t(j) * nx + i] = Undistort(k, {(u - k.cx) / k.fx, (v - k.cy) / k.fy}).cast<float>();
    }
}

Eigen::Vector2d RenderCamera::Ray(double u, double v) const {
  if (ray_map_.empty()) return {(u - k_.cx) / k_.fx, (v - k_.cy) / k_.fy};
  int nx = (k_.width + 2 * kMapPad) / kMapStep + 2, ny = (k_.height + 2 * kMapPad) / kMapStep + 2;
  double gx = std::clamp((u + kMapPad) / kMapStep, 0.0, nx - 1.001), gy = std::clamp((v + kMapPad) / kMapStep, 0.0, ny - 1.001);
  int i = int(gx), j = int(gy);
  double fx = gx - i, fy = gy - j;
  auto at = [&](int a, int b) { return ray_map_[size_t(b) * nx + a].cast<double>(); };
  return (1 - fy) * ((1 - fx) * at(i, j) + fx * at(i + 1, j)) + fy * ((1 - fx) * at(i, j + 1) + fx * at(i + 1, j + 1));
}

bool RenderCamera::ToPixel(const Eigen::Vector3d& p, Eigen::Vector2d* px) const {
  if (p.z() < kNearM) return false;
  if (!ray_map_.empty() && (p.x() * p.x() + p.y() * p.y()) / (p.z() * p.z()) > max_radius2_) return false;
  auto r = Project(k_, p);
  if (!r) return false;
  *px = *r;
  return true;
}

Lighting Lighting::Studio() {
  Lighting l;
  l.lights = {{Eigen::Vector3d(0.5, 0.6, 0.65).normalized(), 1.0},
              {Eigen::Vector3d(-0.7, 0.2, 0.6).normalized(), 0.4},
              {Eigen::Vector3d(0.2, 0.7, -0.8).normalized(), 0.8}};
  l.ambient = 0.08;
  l.camera_fill = 0.15;
  return l;
}

Status RenderOptions::Validate() const {
  if (board_supersample < 1 || board_supersample > 16)
    return InvalidArgument("render: board_supersample must be 1..16, got " + std::to_string(board_supersample));
  if (lighting.ambient < 0 || lighting.camera_fill < 0) return InvalidArgument("render: ambient and camera_fill must be >= 0");
  for (const Light& li : lighting.lights)
    if (!(li.direction_to_light.norm() > 0) || li.intensity < 0)
      return InvalidArgument("render: every light needs a direction and an intensity >= 0");
  return marschner.Validate();
}

Lighting Lighting::Calibration() {
  Lighting l = Studio();
  l.ambient = 0.25;
  l.camera_fill = 0.35;
  return l;
}

Frame MakeFrame(const RenderCamera& cam, const RenderOptions& o) {
  Frame f;
  f.width = cam.intrinsics().width;
  f.height = cam.intrinsics().height;
  size_t n = size_t(f.width) * f.height;
  f.z_m.assign(n, kInf);
  f.material.assign(n, Material::kNone);
  if (o.normals) f.normal.assign(n, Eigen::Vector3f::Zero());
  if (o.shade) {
    f.color.assign(n, Eigen::Vector3f::Zero());
    f.hair_alpha.assign(n, 0.f);
  }
  return f;
}

namespace {

// Lambert shading in the camera frame, with the camera's own fill light; visibility, when given, is
// the share of each light that reaches the point.
Eigen::Vector3f ShadeSurface(const Eigen::Vector3d& albedo, const Eigen::Vector3d& n_cam, const Eigen::Vector3d& view_cam,
                             const std::vector<Eigen::Vector3d>& lights_cam, const Lighting& l, const float* visibility = nullptr) {
  double s = l.ambient + l.camera_fill * std::max(0.0, n_cam.dot(view_cam));
  for (size_t i = 0; i < lights_cam.size(); ++i)
    s += l.lights[i].intensity * std::max(0.0, n_cam.dot(lights_cam[i])) * (visibility ? visibility[i] : 1.f);
  return (albedo * s).cast<float>();
}

}  // namespace

const ShadowMaps* UsableShadows(const RenderOptions& o) {
  if (!o.shadows || o.shadows->lights.size() != o.lighting.lights.size() || o.shadows->lights.empty()) return nullptr;
  return o.shadows;
}

namespace {

// Per light, whether the triangle's footprint across that light overlaps its map: a bitmask.
uint32_t TriangleShadowMask(const ShadowMaps& sm, const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c) {
  uint32_t mask = 0;
  for (size_t l = 0; l < sm.lights.size() && l < 32; ++l) {
    const ShadowMap& m = sm.lights[l];
    float w = m.nx * m.voxel_m, h = m.ny * m.voxel_m;
    Eigen::Vector3f qa = m.light_from_rig * a - m.origin, qb = m.light_from_rig * b - m.origin, qc = m.light_from_rig * c - m.origin;
    if (std::max({qa.x(), qb.x(), qc.x()}) < 0 || std::min({qa.x(), qb.x(), qc.x()}) > w) continue;
    if (std::max({qa.y(), qb.y(), qc.y()}) < 0 || std::min({qa.y(), qb.y(), qc.y()}) > h) continue;
    mask |= 1u << l;
  }
  return mask;
}

}  // namespace

std::vector<Eigen::Vector3d> LightsInCamera(const RenderCamera& cam, const Lighting& l) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& li : l.lights) out.push_back(cam.cam_from_rig().rotation * li.direction_to_light);
  return out;
}

void DrawMesh(const RenderCamera& cam, const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& vn, Material material,
              const SurfaceMaterial& surface, const RenderOptions& o, Frame* f) {
  const auto& T = cam.cam_from_rig();
  std::vector<Eigen::Vector3d> pc(mesh.vertices.size()), nc(mesh.vertices.size());
  std::vector<Eigen::Vector2d> px(mesh.vertices.size());
  std::vector<uint8_t> ok(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    pc[i] = T * mesh.vertices[i].cast<double>();
    nc[i] = T.rotation * vn[i].cast<double>();
    ok[i] = cam.ToPixel(pc[i], &px[i]);
  }
  std::vector<Eigen::Vector3d> lights = LightsInCamera(cam, o.lighting);
  const ShadowMaps* shadows = o.shade ? UsableShadows(o) : nullptr;
  const Eigen::Matrix3d rig_from_cam = T.R().transpose();
  std::vector<float> visibility(lights.size(), 1.f);
  const int W = f->width, H = f->height;
  for (size_t ti = 0; ti < mesh.triangles.size(); ++ti) {
    const auto& t = mesh.triangles[ti];
    if (!ok[t[0]] || !ok[t[1]] || !ok[t[2]]) continue;
    const uint32_t shadow_mask = shadows ? TriangleShadowMask(*shadows, mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]) : 0;
    const Eigen::Vector3d& albedo = surface.alt_triangles && (*surface.alt_triangles)[ti] ? surface.alt_albedo : surface.albedo;
    const Eigen::Vector2d &a = px[t[0]], &b = px[t[1]], &c = px[t[2]];
    double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (std::abs(area) < 1e-12) continue;
    int u0 = std::max(0, int(std::ceil(std::min({a.x(), b.x(), c.x()})))), u1 = std::min(W - 1, int(std::floor(std::max({a.x(), b.x(), c.x()}))));
    int v0 = std::max(0, int(std::ceil(std::min({a.y(), b.y(), c.y()})))), v1 = std::min(H - 1, int(std::floor(std::max({a.y(), b.y(), c.y()}))));
    if (u0 > u1 || v0 > v1) continue;
    double iz0 = 1 / pc[t[0]].z(), iz1 = 1 / pc[t[1]].z(), iz2 = 1 / pc[t[2]].z();
    for (int v = v0; v <= v1; ++v) {
      for (int u = u0; u <= u1; ++u) {
        double w0 = ((b.x() - u) * (c.y() - v) - (b.y() - v) * (c.x() - u)) / area;
        double w1 = ((c.x() - u) * (a.y() - v) - (c.y() - v) * (a.x() - u)) / area;
        double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        double p0 = w0 * iz0, p1 = w1 * iz1, p2 = w2 * iz2;
        double z = 1 / (p0 + p1 + p2);
        size_t i = f->Index(u, v);
        if (z >= f->z_m[i]) continue;
        f->z_m[i] = float(z);
        f->material[i] = material;
        if (!o.shade && !o.normals) continue;
        Eigen::Vector3d n = (z * (p0 * nc[t[0]] + p1 * nc[t[1]] + p2 * nc[t[2]])).normalized();
        Eigen::Vector3d view = -(z * (p0 * pc[t[0]] + p1 * pc[t[1]] + p2 * pc[t[2]])).normalized();
        if (n.dot(view) < 0) n = -n;
        if (o.normals) f->normal[i] = n.cast<float>();
        if (!o.shade) continue;
        if (shadow_mask) {
          Eigen::Vector3f p_rig = (rig_from_cam * (z * (p0 * pc[t[0]] + p1 * pc[t[1]] + p2 * pc[t[2]]) - T.translation)).cast<float>();
          for (size_t l = 0; l < lights.size(); ++l) visibility[l] = (shadow_mask >> l) & 1u ? shadows->lights[l].Transmittance(p_rig) : 1.f;
          f->color[i] = ShadeSurface(albedo, n, view, lights, o.lighting, visibility.data());
        } else {
          f->color[i] = ShadeSurface(albedo, n, view, lights, o.lighting);
        }
      }
    }
  }
}

void DrawBoard(const RenderCamera& cam, const Board& board, const RenderOptions& o, Frame* f) {
  RigidTransform cam_from_board = cam.cam_from_rig() * board.rig_from_board;
  Eigen::Vector3d n = cam_from_board.rotation * Eigen::Vector3d::UnitZ();
  Eigen::Vector3d p0 = cam_from_board.translation;
  double d = n.dot(p0);
  if (std::abs(d) < 1e-6) return;
  // The pattern is printed on the -z side; from behind the camera sees the plain grey backing.
  const bool printed_side = d > 0;
  Eigen::Vector4d e = board.Extent();
  double umin = 1e18, umax = -1e18, vmin = 1e18, vmax = -1e18;
  for (double x : {e[0], e[1]})
    for (double y : {e[2], e[3]}) {
      Eigen::Vector2d px;
      if (!cam.ToPixel(cam_from_board * Eigen::Vector3d(x, y, 0), &px)) return;
      umin = std::min(umin, px.x());
      umax = std::max(umax, px.x());
      vmin = std::min(vmin, px.y());
      vmax = std::max(vmax, px.y());
    }
  int u0 = std::max(0, int(umin) - 2), u1 = std::min(f->width - 1, int(umax) + 2);
  int v0 = std::max(0, int(vmin) - 2), v1 = std::min(f->height - 1, int(vmax) + 2);
  if (u0 > u1 || v0 > v1) return;
  if (f->board_albedo.empty()) f->board_albedo.assign(f->z_m.size(), 0.f);
  Eigen::Matrix3d board_from_cam = cam_from_board.R().transpose();
  std::vector<Eigen::Vector3d> lights = LightsInCamera(cam, o.lighting);
  const int S = std::max(1, o.board_supersample);
  auto hit = [&](double u, double v, double* z, double* albedo) {
    Eigen::Vector2d r = cam.Ray(u, v);
    Eigen::Vector3d ray(r.x(), r.y(), 1.0);
    double den = n.dot(ray);
    if (std::abs(den) < 1e-12) return false;
    double t = d / den;
    if (t < kNearM) return false;
    Eigen::Vector3d q = board_from_cam * (t * ray - p0);
    if (q.x() < e[0] || q.x() > e[1] || q.y() < e[2] || q.y() > e[3]) return false;
    *z = t;
    *albedo = printed_side ? board.Albedo(q.x(), q.y()) : 0.7;
    return true;
  };
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      double zc = 0, ac = 0;
      bool centre = hit(u, v, &zc, &ac);
      size_t i = f->Index(u, v);
      double sum = 0, zs = 0;
      int hits = 0;
      for (int a = 0; a < S; ++a)
        for (int b = 0; b < S; ++b) {
          double z, alb;
          if (hit(u - 0.5 + (a + 0.5) / S, v - 0.5 + (b + 0.5) / S, &z, &alb)) {
            sum += alb;
            zs = z;
            ++hits;
          }
        }
      if (hits == 0) continue;
      double cov = double(hits) / (S * S);
      double z = centre ? zc : zs;
      if (z >= f->z_m[i]) continue;
      double albedo = sum / hits;
      Eigen::Vector3d nn = n;
      Eigen::Vector3d view = -Eigen::Vector3d(cam.Ray(u, v).x(), cam.Ray(u, v).y(), 1.0).normalized();
      if (nn.dot(view) < 0) nn = -nn;
      if (o.shade) {
        // Printed black reflects 6 %, white paper 85 %.
        Eigen::Vector3d alb = Eigen::Vector3d::Constant(0.06 + 0.79 * albedo);
        Eigen::Vector3f c = ShadeSurface(alb, nn, view, lights, o.lighting);
        f->color[i] = float(cov) * c + float(1 - cov) * f->color[i];
      }
      if (!centre && cov < 0.5) continue;
      f->z_m[i] = float(z);
      f->material[i] = Material::kBoard;
      f->board_albedo[i] = float(albedo);
      if (o.normals) f->normal[i] = nn.cast<float>();
    }
  }
}

TriangleMesh MakeBackdrop(double radius_m, double half_height_m, int segments) {
  TriangleMesh m;
  const int rows = 8;
  for (int r = 0; r <= rows; ++r) {
    double y = -half_height_m + 2 * half_height_m * r / rows;
    for (int s = 0; s < segments; ++s) {
      double th = 2 * M_PI * s / segments;
      m.vertices.emplace_back(float(radius_m * std::sin(th)), float(y), float(radius_m * std::cos(th)));
    }
  }
  for (int r = 0; r < rows; ++r)
    for (int s = 0; s < segments; ++s) {
      int a = r * segments + s, b = r * segments + (s + 1) % segments, c = a + segments, d = b + segments;
      m.triangles.push_back({a, c, b});
      m.triangles.push_back({b, c, d});
    }
  return m;
}

}  // namespace hair::sim
