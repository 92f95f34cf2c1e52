#include "common/sim/raster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "common/geometry/camera.h"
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

// The shadow maps to use with these options, or null when they do not match the lights.
const ShadowMaps* UsableShadows(const RenderOptions& o) {
  if (!o.shadows || o.shadows->lights.size() != o.lighting.lights.size() || o.shadows->lights.empty()) return nullptr;
  return o.shadows;
}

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

std::vector<Eigen::Vector3d> LightsInCamera(const RenderCamera& cam, const Lighting& l) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& li : l.lights) out.push_back(cam.cam_from_rig().rotation * li.direction_to_light);
  return out;
}

}  // namespace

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

namespace {

// Closest point parameter and squared distance from pixel p to the 2D segment a-b.
inline double SegmentDistance2(const Eigen::Vector2d& a, const Eigen::Vector2d& ab, double len2, double pu, double pv, double* t) {
  double tt = len2 > 0 ? std::clamp(((pu - a.x()) * ab.x() + (pv - a.y()) * ab.y()) / len2, 0.0, 1.0) : 0.0;
  double dx = a.x() + tt * ab.x() - pu, dy = a.y() + tt * ab.y() - pv;
  *t = tt;
  return dx * dx + dy * dy;
}

}  // namespace

void DrawStrandsSolid(const RenderCamera& cam, const std::vector<Strand>& strands, double radius_m, Frame* f) {
  const auto& T = cam.cam_from_rig();
  const double fx = cam.intrinsics().fx;
  for (const Strand& s : strands) {
    for (size_t k = 1; k < s.points.size(); ++k) {
      Eigen::Vector3d pa = T * Eigen::Vector3d(s.points[k - 1][0], s.points[k - 1][1], s.points[k - 1][2]);
      Eigen::Vector3d pb = T * Eigen::Vector3d(s.points[k][0], s.points[k][1], s.points[k][2]);
      Eigen::Vector2d a, b;
      if (!cam.ToPixel(pa, &a) || !cam.ToPixel(pb, &b)) continue;
      // Any strand inside a pixel's footprint (half-diagonal 0.71 px) sets its depth.
      double hw = std::max(0.71, radius_m * fx / std::min(pa.z(), pb.z()));
      Eigen::Vector2d ab = b - a;
      double len2 = ab.squaredNorm();
      int u0 = std::max(0, int(std::floor(std::min(a.x(), b.x()) - hw))), u1 = std::min(f->width - 1, int(std::ceil(std::max(a.x(), b.x()) + hw)));
      int v0 = std::max(0, int(std::floor(std::min(a.y(), b.y()) - hw))), v1 = std::min(f->height - 1, int(std::ceil(std::max(a.y(), b.y()) + hw)));
      for (int v = v0; v <= v1; ++v)
        for (int u = u0; u <= u1; ++u) {
          double t;
          if (SegmentDistance2(a, ab, len2, u, v, &t) > hw * hw) continue;
          double z = pa.z() + t * (pb.z() - pa.z());
          size_t i = f->Index(u, v);
          if (z >= f->z_m[i]) continue;
          f->z_m[i] = float(z);
          f->material[i] = Material::kHair;
          if (!f->normal.empty()) f->normal[i] = Eigen::Vector3f::Zero();
        }
    }
  }
}

namespace {

// The original renderer: per-segment Kajiya-Kay shading and one global back-to-front sort.
void DrawStrandsKajiyaKay(const RenderCamera& cam, const std::vector<Strand>& strands, double radius_m, const Eigen::Vector3d& albedo,
                          const RenderOptions& o, Frame* f) {
  struct Seg {
    Eigen::Vector2d a, b;
    float za, zb, width_px, sort_z;
    Eigen::Vector3f color;
  };
  const auto& T = cam.cam_from_rig();
  const double fx = cam.intrinsics().fx;
  std::vector<Eigen::Vector3d> lights = LightsInCamera(cam, o.lighting);
  std::vector<Seg> segs;
  segs.reserve(strands.size() * 60);
  const double W = f->width, H = f->height;
  for (const Strand& s : strands) {
    double arc = 0;
    for (size_t k = 1; k < s.points.size(); ++k) {
      Eigen::Vector3d pa = T * Eigen::Vector3d(s.points[k - 1][0], s.points[k - 1][1], s.points[k - 1][2]);
      Eigen::Vector3d pb = T * Eigen::Vector3d(s.points[k][0], s.points[k][1], s.points[k][2]);
      double len = (pb - pa).norm();
      arc += len;
      Seg g;
      if (len <= 0 || !cam.ToPixel(pa, &g.a) || !cam.ToPixel(pb, &g.b)) continue;
      if (std::max(g.a.x(), g.b.x()) < -2 || std::min(g.a.x(), g.b.x()) > W + 2 || std::max(g.a.y(), g.b.y()) < -2 ||
          std::min(g.a.y(), g.b.y()) > H + 2)
        continue;
      g.za = float(pa.z());
      g.zb = float(pb.z());
      g.sort_z = std::max(g.za, g.zb);
      g.width_px = float(2 * radius_m * fx / (0.5 * (pa.z() + pb.z())));
      // Kajiya-Kay: diffuse from the sine between tangent and light, highlight from the tangent and half vector.
      Eigen::Vector3d t = (pb - pa) / len;
      Eigen::Vector3d view = -(0.5 * (pa + pb)).normalized();
      // Self-shadowing: fibres near the root lie under the rest of the hair.
      double occlusion = 0.3 + 0.7 * std::min(1.0, arc / 0.05);
      double diffuse = o.lighting.ambient, spec = 0;
      auto add = [&](const Eigen::Vector3d& l, double intensity, bool highlight) {
        double tl = t.dot(l), tv = t.dot(view);
        double sin_l = std::sqrt(std::max(0.0, 1 - tl * tl)), sin_v = std::sqrt(std::max(0.0, 1 - tv * tv));
        diffuse += intensity * sin_l;
        // The highlight lies on the cone of mirror directions around the fibre: cos(theta_l - theta_r).
        if (highlight) spec += intensity * std::pow(std::max(0.0, sin_l * sin_v - tl * tv), 60.0);
      };
      for (size_t i = 0; i < lights.size(); ++i) add(lights[i], o.lighting.lights[i].intensity, true);
      add(view, o.lighting.camera_fill, false);
      Eigen::Vector3d c = occlusion * (albedo * diffuse + 0.12 * spec * Eigen::Vector3d(1.0, 0.95, 0.88));
      g.color = c.cast<float>();
      segs.push_back(g);
    }
  }
  std::sort(segs.begin(), segs.end(), [](const Seg& x, const Seg& y) { return x.sort_z > y.sort_z; });
  for (const Seg& g : segs) {
    double w = g.width_px;
    double reach = w < 1 ? 1.0 : 0.5 * w + 0.5;
    Eigen::Vector2d ab = g.b - g.a;
    double len2 = ab.squaredNorm();
    int u0 = std::max(0, int(std::floor(std::min(g.a.x(), g.b.x()) - reach))),
        u1 = std::min(f->width - 1, int(std::ceil(std::max(g.a.x(), g.b.x()) + reach)));
    int v0 = std::max(0, int(std::floor(std::min(g.a.y(), g.b.y()) - reach))),
        v1 = std::min(f->height - 1, int(std::ceil(std::max(g.a.y(), g.b.y()) + reach)));
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        double t;
        double d2 = SegmentDistance2(g.a, ab, len2, u, v, &t);
        if (d2 >= reach * reach) continue;
        double dist = std::sqrt(d2);
        // Sub-pixel fibres: a one-pixel tent scaled by the width, so coverage sums to the true width.
        double alpha = w < 1 ? w * (1 - dist) : std::clamp(0.5 * w + 0.5 - dist, 0.0, 1.0);
        if (alpha <= 0) continue;
        size_t i = f->Index(u, v);
        double z = g.za + t * (g.zb - g.za);
        if (z >= f->z_m[i]) continue;
        float a = float(std::min(1.0, alpha));
        f->color[i] = (1 - a) * f->color[i] + a * g.color;
        f->hair_alpha[i] += a * (1 - f->hair_alpha[i]);
      }
  }
}

// A screen-space strand segment of the Marschner renderer, colours at both ends.
struct ScreenSeg {
  float ax, ay, bx, by;
  float za, zb;
  float width_px;
  Eigen::Vector3f ca, cb;
};

constexpr int kTileShift = 5;  // 32 x 32 pixel tiles
constexpr int kTile = 1 << kTileShift;
// Strand points closer than this on screen are merged into one segment, pixels.
constexpr float kMinSegmentPx = 2.0f;

// The hair of one tile, composited front to back: premultiplied colour and coverage per pixel, and
// how many pixels are already opaque (then nothing behind them can show).
struct TileAccum {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  Eigen::Vector3f color[kTile * kTile];
  float alpha[kTile * kTile];
  int opaque = 0;
};
// Coverage past which a pixel takes no more hair: what lies behind adds under 0.2 %.
constexpr float kOpaque = 0.998f;

// Adds one segment under the pixels of the tile, row by row over the span its capsule covers.
inline void RasterSegment(const ScreenSeg& g, const Frame& f, TileAccum* acc) {
  const float w = g.width_px;
  const float reach = w < 1 ? 1.f : 0.5f * w + 0.5f;
  const float r2 = reach * reach;
  const float abx = g.bx - g.ax, aby = g.by - g.ay;
  const float len2 = abx * abx + aby * aby;
  const float inv_len2 = len2 > 0 ? 1 / len2 : 0.f;
  const int v0 = std::max(acc->y0, int(std::ceil(std::min(g.ay, g.by) - reach))),
            v1 = std::min(acc->y1, int(std::floor(std::max(g.ay, g.by) + reach)));
  const Eigen::Vector3f dc = g.cb - g.ca;
  const float dz = g.zb - g.za;
  for (int v = v0; v <= v1; ++v) {
    // The segment's points within `reach` of this row, then their x range grown by reach.
    float t0 = 0, t1 = 1;
    if (std::abs(aby) > 1e-6f) {
      float ta = (v - reach - g.ay) / aby, tb = (v + reach - g.ay) / aby;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(0.f, ta);
      t1 = std::min(1.f, tb);
      if (t0 > t1) continue;
    }
    float xa = g.ax + t0 * abx, xb = g.ax + t1 * abx;
    int u0 = std::max(acc->x0, int(std::ceil(std::min(xa, xb) - reach))), u1 = std::min(acc->x1, int(std::floor(std::max(xa, xb) + reach)));
    const float pv = float(v) - g.ay;
    const size_t row = size_t(v) * f.width;
    const int trow = (v - acc->y0) * kTile - acc->x0;
    for (int u = u0; u <= u1; ++u) {
      float& acc_a = acc->alpha[trow + u];
      if (acc_a >= kOpaque) continue;
      const float pu = float(u) - g.ax;
      float t = std::clamp((pu * abx + pv * aby) * inv_len2, 0.f, 1.f);
      float dx = t * abx - pu, dy = t * aby - pv;
      float d2 = dx * dx + dy * dy;
      if (d2 >= r2) continue;
      float dist = std::sqrt(d2);
      // Sub-pixel fibres: a one-pixel tent scaled by the width, so coverage sums to the true width.
      float alpha = w < 1 ? w * (1 - dist) : std::clamp(0.5f * w + 0.5f - dist, 0.f, 1.f);
      if (alpha <= 0) continue;
      float z = g.za + t * dz;
      if (z >= f.z_m[row + u]) continue;
      float a = std::min(1.f, alpha) * (1 - acc_a);
      acc->color[trow + u] += a * (g.ca + t * dc);
      acc_a += a;
      if (acc_a >= kOpaque) ++acc->opaque;
    }
  }
}

// Marschner fibres: each strand point is shaded once (R, TT, TRT and diffuse per light under its
// shadow map, plus ambient and the camera's fill), segments carry the colours of their ends, are
// binned into 32-pixel tiles and composited front to back per tile.
void DrawStrandsMarschner(const RenderCamera& cam, const std::vector<Strand>& strands, double radius_m, const Eigen::Vector3d& albedo,
                          const RenderOptions& o, Frame* f, const std::vector<Eigen::Vector3f>* strand_albedo) {
  const Eigen::Matrix3f R = cam.cam_from_rig().R().cast<float>();
  const Eigen::Vector3f tr = cam.cam_from_rig().translation.cast<float>();
  const Eigen::Vector3f eye = -(R.transpose() * tr);
  const float fx = float(cam.intrinsics().fx);
  const ShadowMaps* shadows = UsableShadows(o);
  const Lighting& L = o.lighting;
  const size_t nl = L.lights.size();
  std::vector<Eigen::Vector3f> light_dir(nl);
  std::vector<float> light_i(nl);
  for (size_t l = 0; l < nl; ++l) {
    light_dir[l] = L.lights[l].direction_to_light.normalized().cast<float>();
    light_i[l] = float(L.lights[l].intensity);
  }
  const MarschnerParams mp(o.marschner);
  const bool per_strand = strand_albedo && strand_albedo->size() == strands.size();
  const int W = f->width, H = f->height;
  const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;

  std::vector<ScreenSeg> segs;
  std::vector<uint32_t> tile_count(size_t(tiles_x) * tiles_y + 1, 0);
  std::vector<Eigen::Vector3f> pc;
  std::vector<Eigen::Vector2f> px;
  std::vector<uint8_t> ok, used;
  std::vector<int> prev;
  std::vector<Eigen::Vector3f> color;
  auto on_screen = [&](const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
    return !(std::max(a.x(), b.x()) < -2 || std::min(a.x(), b.x()) > W + 2 || std::max(a.y(), b.y()) < -2 || std::min(a.y(), b.y()) > H + 2);
  };
  for (size_t si = 0; si < strands.size(); ++si) {
    const Strand& s = strands[si];
    const size_t n = s.points.size();
    if (n < 2) continue;
    pc.resize(n);
    px.resize(n);
    ok.assign(n, 0);
    used.assign(n, 0);
    prev.assign(n, -1);
    color.resize(n);
    for (size_t k = 0; k < n; ++k) {
      pc[k] = R * Eigen::Vector3f(s.points[k][0], s.points[k][1], s.points[k][2]) + tr;
      Eigen::Vector2d p;
      if (cam.ToPixel(pc[k].cast<double>(), &p)) {
        ok[k] = 1;
        px[k] = p.cast<float>();
      }
    }
    // Points closer on screen than kMinSegmentPx to the last one kept are skipped (low-resolution
    // views); prev[k] is the kept point a kept point k joins, or -1.
    bool any = false;
    int last = -1;
    for (size_t k = 0; k < n; ++k) {
      if (!ok[k]) {
        last = -1;
        continue;
      }
      if (last < 0) {
        last = int(k);
        continue;
      }
      const bool end = k + 1 == n || !ok[k + 1];
      if (!end && (px[k] - px[last]).squaredNorm() < kMinSegmentPx * kMinSegmentPx) continue;
      if (on_screen(px[last], px[k])) {
        prev[k] = last;
        used[last] = used[k] = 1;
        any = true;
      }
      last = int(k);
    }
    if (!any) continue;
    const FibreColor fc = MakeFibreColor(per_strand ? (*strand_albedo)[si] : albedo.cast<float>(), o.marschner.azimuthal_roughness);
    const float* vis_pts = shadows ? shadows->StrandTransmittance(si, n) : nullptr;
    for (size_t k = 0; k < n; ++k) {
      if (!used[k]) continue;
      const Eigen::Vector3f p(s.points[k][0], s.points[k][1], s.points[k][2]);
      const auto& pa = s.points[k == 0 ? 0 : k - 1];
      const auto& pb = s.points[k + 1 < n ? k + 1 : k];
      Eigen::Vector3f t(pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]);
      float tn = t.norm();
      t = tn > 0 ? Eigen::Vector3f(t / tn) : Eigen::Vector3f::UnitY();
      Eigen::Vector3f v = (eye - p).normalized();
      Eigen::Vector3f c = Eigen::Vector3f::Zero();
      float mean_vis = 0;
      for (size_t l = 0; l < nl; ++l) {
        float vis = vis_pts ? vis_pts[k * nl + l] : shadows ? shadows->lights[l].Transmittance(p) : 1.f;
        mean_vis += vis;
        if (vis * light_i[l] <= 1e-4f) continue;
        c += (vis * light_i[l]) * ShadeFibre(mp, t, light_dir[l], v, fc).Sum();
      }
      mean_vis = nl ? mean_vis / nl : 1.f;
      // Ambient light is occluded about as much as the studio lights; the camera's fill lights what
      // the camera sees, so it casts no visible shadow.
      float tv = t.dot(v);
      float fill = float(L.camera_fill) * mp.diffuse_gain * std::sqrt(std::max(0.f, 1 - tv * tv));
      c += (float(L.ambient) * mean_vis + fill) * fc.albedo;
      color[k] = c;
    }
    for (size_t k = 1; k < n; ++k) {
      if (prev[k] < 0) continue;
      const size_t j = size_t(prev[k]);
      ScreenSeg g;
      g.ax = px[j].x();
      g.ay = px[j].y();
      g.bx = px[k].x();
      g.by = px[k].y();
      g.za = pc[j].z();
      g.zb = pc[k].z();
      g.width_px = float(2 * radius_m) * fx / (0.5f * (g.za + g.zb));
      g.ca = color[j];
      g.cb = color[k];
      segs.push_back(g);
    }
  }
  // Bin into tiles: count, prefix sums, fill. Each entry is (depth key, segment) so a tile sorts
  // far to near without touching the segments.
  auto tile_range = [&](const ScreenSeg& g, int* tx0, int* tx1, int* ty0, int* ty1) {
    float reach = g.width_px < 1 ? 1.f : 0.5f * g.width_px + 0.5f;
    int x0 = std::max(0, int(std::floor(std::min(g.ax, g.bx) - reach))), x1 = std::min(W - 1, int(std::ceil(std::max(g.ax, g.bx) + reach)));
    int y0 = std::max(0, int(std::floor(std::min(g.ay, g.by) - reach))), y1 = std::min(H - 1, int(std::ceil(std::max(g.ay, g.by) + reach)));
    if (x0 > x1 || y0 > y1) return false;
    *tx0 = x0 >> kTileShift;
    *tx1 = x1 >> kTileShift;
    *ty0 = y0 >> kTileShift;
    *ty1 = y1 >> kTileShift;
    return true;
  };
  for (const ScreenSeg& g : segs) {
    int a, b, c, d;
    if (!tile_range(g, &a, &b, &c, &d)) continue;
    for (int ty = c; ty <= d; ++ty)
      for (int tx = a; tx <= b; ++tx) ++tile_count[size_t(ty) * tiles_x + tx + 1];
  }
  for (size_t i = 1; i < tile_count.size(); ++i) tile_count[i] += tile_count[i - 1];
  struct Entry {
    float far_z;
    uint32_t seg;
  };
  std::vector<Entry> entries(tile_count.back());
  std::vector<uint32_t> fill(tile_count.begin(), tile_count.end() - 1);
  for (size_t si = 0; si < segs.size(); ++si) {
    int a, b, c, d;
    if (!tile_range(segs[si], &a, &b, &c, &d)) continue;
    float key = std::max(segs[si].za, segs[si].zb);
    for (int ty = c; ty <= d; ++ty)
      for (int tx = a; tx <= b; ++tx) entries[fill[size_t(ty) * tiles_x + tx]++] = {key, uint32_t(si)};
  }
  auto acc = std::make_unique<TileAccum>();
  for (int ty = 0; ty < tiles_y; ++ty)
    for (int tx = 0; tx < tiles_x; ++tx) {
      size_t ti = size_t(ty) * tiles_x + tx;
      Entry* b = entries.data() + tile_count[ti];
      Entry* e = entries.data() + tile_count[ti + 1];
      if (b == e) continue;
      // Near to far by each segment's far end (the back-to-front order reversed), so that opaque pixels stop taking hair.
      std::sort(b, e, [](const Entry& x, const Entry& y) { return x.far_z < y.far_z || (x.far_z == y.far_z && x.seg > y.seg); });
      acc->x0 = tx * kTile;
      acc->y0 = ty * kTile;
      acc->x1 = std::min(W - 1, acc->x0 + kTile - 1);
      acc->y1 = std::min(H - 1, acc->y0 + kTile - 1);
      const int pixels = (acc->x1 - acc->x0 + 1) * (acc->y1 - acc->y0 + 1);
      std::fill(std::begin(acc->color), std::end(acc->color), Eigen::Vector3f::Zero());
      std::fill(std::begin(acc->alpha), std::end(acc->alpha), 0.f);
      acc->opaque = 0;
      for (Entry* it = b; it != e && acc->opaque < pixels; ++it) RasterSegment(segs[it->seg], *f, acc.get());
      // Under the surfaces already drawn: c = hair + (1 - coverage) * c.
      for (int v = acc->y0; v <= acc->y1; ++v)
        for (int u = acc->x0; u <= acc->x1; ++u) {
          const int k = (v - acc->y0) * kTile + (u - acc->x0);
          const float a = acc->alpha[k];
          if (a <= 0) continue;
          const size_t i = f->Index(u, v);
          f->color[i] = acc->color[k] + (1 - a) * f->color[i];
          f->hair_alpha[i] = 1 - (1 - f->hair_alpha[i]) * (1 - a);
        }
    }
}

}  // namespace

void DrawStrandsShaded(const RenderCamera& cam, const std::vector<Strand>& strands, double radius_m, const Eigen::Vector3d& albedo,
                       const RenderOptions& o, Frame* f, const std::vector<Eigen::Vector3f>* strand_albedo) {
  if (o.hair_shading == HairShading::kKajiyaKay)
    DrawStrandsKajiyaKay(cam, strands, radius_m, albedo, o, f);
  else
    DrawStrandsMarschner(cam, strands, radius_m, albedo, o, f, strand_albedo);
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
