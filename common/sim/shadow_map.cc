#include "common/sim/shadow_map.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <thread>

#include "common/sim/raster.h"

namespace hair::sim {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr size_t kCacheEntries = 4;

Status CheckRange(const char* name, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi))
    return InvalidArgument(std::string("shadow maps: ") + name + " must be " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " +
                           std::to_string(v));
  return {};
}

// Rows: two axes across the light, then the direction away from it.
Eigen::Matrix3f LightFrame(const Eigen::Vector3d& direction_to_light) {
  Eigen::Vector3f w = -direction_to_light.normalized().cast<float>();
  Eigen::Vector3f a = std::abs(w.y()) < 0.9f ? Eigen::Vector3f::UnitY() : Eigen::Vector3f::UnitX();
  Eigen::Vector3f x = a.cross(w).normalized();
  Eigen::Vector3f y = w.cross(x);
  Eigen::Matrix3f m;
  m.row(0) = x;
  m.row(1) = y;
  m.row(2) = w;
  return m;
}

inline Eigen::Vector3f ToVec(const std::array<float, 3>& p) { return {p[0], p[1], p[2]}; }

void BuildOccluders(const std::vector<const TriangleMesh*>& occluders, ShadowMap* m) {
  m->occluder_z.assign(size_t(m->mx) * m->my, kInf);
  bool any = false;
  for (const TriangleMesh* mesh : occluders) {
    if (!mesh) continue;
    std::vector<Eigen::Vector3f> q(mesh->vertices.size());
    for (size_t i = 0; i < q.size(); ++i) {
      q[i] = m->light_from_rig * mesh->vertices[i] - m->origin;
      q[i].x() = q[i].x() / m->texel_m - 0.5f;
      q[i].y() = q[i].y() / m->texel_m - 0.5f;
    }
    for (const auto& t : mesh->triangles) {
      const Eigen::Vector3f &a = q[t[0]], &b = q[t[1]], &c = q[t[2]];
      float area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
      if (std::abs(area) < 1e-12f) continue;
      int u0 = std::max(0, int(std::ceil(std::min({a.x(), b.x(), c.x()})))),
          u1 = std::min(m->mx - 1, int(std::floor(std::max({a.x(), b.x(), c.x()}))));
      int v0 = std::max(0, int(std::ceil(std::min({a.y(), b.y(), c.y()})))),
          v1 = std::min(m->my - 1, int(std::floor(std::max({a.y(), b.y(), c.y()}))));
      for (int v = v0; v <= v1; ++v)
        for (int u = u0; u <= u1; ++u) {
          float w0 = ((b.x() - u) * (c.y() - v) - (b.y() - v) * (c.x() - u)) / area;
          float w1 = ((c.x() - u) * (a.y() - v) - (c.y() - v) * (a.x() - u)) / area;
          float w2 = 1 - w0 - w1;
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          float z = w0 * a.z() + w1 * b.z() + w2 * c.z();
          float& dst = m->occluder_z[size_t(v) * m->mx + u];
          if (z < dst) dst = z;
          any = true;
        }
    }
  }
  if (!any) m->occluder_z.clear();
}

// Splats every strand segment's blocking cross-section into the volume, then accumulates along z.
void BuildVolume(const std::vector<Strand>& strands, float cross_m, ShadowMap* m) {
  const int nx = m->nx, ny = m->ny, nz = m->nz;
  std::vector<float> area(size_t(nx) * ny * nz, 0.f);
  const float inv_voxel = 1 / m->voxel_m;
  const Eigen::Vector3f w = m->light_from_rig.row(2).transpose();
  auto deposit = [&](const Eigen::Vector3f& g, float a) {
    int i = int(std::floor(g.x())), j = int(std::floor(g.y())), k = int(std::floor(g.z()));
    float fx = g.x() - i, fy = g.y() - j, fz = g.z() - k;
    for (int dk = 0; dk < 2; ++dk) {
      int kk = k + dk;
      if (kk < 0 || kk >= nz) continue;
      float wz = dk ? fz : 1 - fz;
      for (int dj = 0; dj < 2; ++dj) {
        int jj = j + dj;
        if (jj < 0 || jj >= ny) continue;
        float wy = dj ? fy : 1 - fy;
        for (int di = 0; di < 2; ++di) {
          int ii = i + di;
          if (ii < 0 || ii >= nx) continue;
          area[(size_t(kk) * ny + jj) * nx + ii] += a * wz * wy * (di ? fx : 1 - fx);
        }
      }
    }
  };
  for (const Strand& s : strands) {
    for (size_t k = 1; k < s.points.size(); ++k) {
      Eigen::Vector3f pa = ToVec(s.points[k - 1]), pb = ToVec(s.points[k]);
      Eigen::Vector3f d = pb - pa;
      float len = d.norm();
      if (len <= 0) continue;
      float along = d.dot(w) / len;
      float perp = len * std::sqrt(std::max(0.f, 1 - along * along));
      int n = std::max(1, int(std::ceil(2 * len * inv_voxel)));
      float a = cross_m * perp / n;
      Eigen::Vector3f ga = (m->light_from_rig * pa - m->origin) * inv_voxel - Eigen::Vector3f::Constant(0.5f);
      Eigen::Vector3f gd = (m->light_from_rig * d) * inv_voxel;
      for (int e = 0; e < n; ++e) deposit(ga + ((e + 0.5f) / n) * gd, a);
    }
  }
  // Optical depth at a voxel centre: everything in the slices before it and half of its own slice.
  const float to_tau = 1 / (m->voxel_m * m->voxel_m);
  m->tau.assign(area.size(), 0.f);
  const size_t slice = size_t(nx) * ny;
  std::vector<float> run(slice, 0.f);
  for (int k = 0; k < nz; ++k) {
    const float* src = &area[k * slice];
    float* dst = &m->tau[k * slice];
    for (size_t i = 0; i < slice; ++i) {
      float here = src[i] * to_tau;
      dst[i] = run[i] + 0.5f * here;
      run[i] += here;
    }
  }
}

uint64_t Mix(uint64_t h, uint64_t v) {
  h ^= v + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  return h * 0xff51afd7ed558ccdull;
}

uint64_t MixBytes(uint64_t h, const void* data, size_t bytes) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  size_t i = 0;
  for (; i + 8 <= bytes; i += 8) {
    uint64_t v;
    std::memcpy(&v, p + i, 8);
    h = Mix(h, v);
  }
  uint64_t tail = 0;
  std::memcpy(&tail, p + i, bytes - i);
  return Mix(h, tail ^ bytes);
}

uint64_t MixDouble(uint64_t h, double d) {
  uint64_t v;
  std::memcpy(&v, &d, 8);
  return Mix(h, v);
}

uint64_t Fingerprint(const ShadowMapOptions& o, const Lighting& l, const std::vector<Strand>& strands, double wisp_radius_m,
                     const std::vector<const TriangleMesh*>& occluders) {
  uint64_t h = 1469598103934665603ull;
  for (double d : {o.voxel_m, o.margin_m, o.strand_opacity, o.occluder_texel_m, o.occluder_bias_m, o.max_voxels, wisp_radius_m}) h = MixDouble(h, d);
  for (const Light& li : l.lights) {
    for (int c = 0; c < 3; ++c) h = MixDouble(h, li.direction_to_light[c]);
  }
  h = Mix(h, strands.size());
  for (const Strand& s : strands) h = MixBytes(h, s.points.data(), s.points.size() * sizeof(s.points[0]));
  for (const TriangleMesh* m : occluders) {
    if (!m) continue;
    h = MixBytes(h, m->vertices.data(), m->vertices.size() * sizeof(m->vertices[0]));
    h = MixBytes(h, m->triangles.data(), m->triangles.size() * sizeof(m->triangles[0]));
  }
  return h;
}

}  // namespace

Status ShadowMapOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(CheckRange("voxel_m", voxel_m, 0.0005, 0.02));
  HAIR_RETURN_IF_ERROR(CheckRange("margin_m", margin_m, 0, 0.5));
  HAIR_RETURN_IF_ERROR(CheckRange("strand_opacity", strand_opacity, 0, 1));
  HAIR_RETURN_IF_ERROR(CheckRange("occluder_texel_m", occluder_texel_m, 0.0002, 0.02));
  HAIR_RETURN_IF_ERROR(CheckRange("occluder_bias_m", occluder_bias_m, 0, 0.1));
  return CheckRange("max_voxels", max_voxels, 1e4, 1e9);
}

float ShadowMap::OpticalDepth(const Eigen::Vector3f& p_rig) const {
  if (tau.empty()) return 0.f;
  Eigen::Vector3f g = (light_from_rig * p_rig - origin) / voxel_m - Eigen::Vector3f::Constant(0.5f);
  if (g.x() < 0 || g.y() < 0 || g.x() > nx - 1 || g.y() > ny - 1 || g.z() < -0.5f) return 0.f;
  g.z() = std::min(g.z(), float(nz - 1));
  int i = std::min(int(g.x()), nx - 2), j = std::min(int(g.y()), ny - 2);
  float fx = g.x() - i, fy = g.y() - j;
  // In front of the first slice's centre the optical depth falls to 0 at its near face.
  int k = std::max(0, std::min(int(std::floor(g.z())), nz - 2));
  float fz = g.z() - k;
  float scale = 1;
  if (g.z() < 0) {
    scale = g.z() + 0.5f;
    fz = 0;
  }
  const size_t sx = 1, sy = size_t(nx), sz = size_t(nx) * ny;
  const float* p = &tau[k * sz + j * sy + i];
  auto lerp = [](float a, float b, float t) { return a + t * (b - a); };
  float c0 = lerp(lerp(p[0], p[sx], fx), lerp(p[sy], p[sy + sx], fx), fy);
  if (nz == 1) return scale * c0;
  float c1 = lerp(lerp(p[sz], p[sz + sx], fx), lerp(p[sz + sy], p[sz + sy + sx], fx), fy);
  return scale * lerp(c0, c1, fz);
}

float ShadowMap::Transmittance(const Eigen::Vector3f& p_rig, bool test_occluders) const {
  float t = std::exp(-OpticalDepth(p_rig));
  if (!test_occluders || occluder_z.empty()) return t;
  Eigen::Vector3f q = light_from_rig * p_rig - origin;
  float gx = q.x() / texel_m - 0.5f, gy = q.y() / texel_m - 0.5f;
  if (gx < 0 || gy < 0 || gx > mx - 1 || gy > my - 1) return t;
  int i = std::min(int(gx), mx - 2), j = std::min(int(gy), my - 2);
  float fx = gx - i, fy = gy - j;
  // Percentage-closer filtering over the four nearest texels.
  auto lit = [&](int a, int b) { return q.z() > occluder_z[size_t(b) * mx + a] + occluder_bias_m ? 0.f : 1.f; };
  float v = (1 - fy) * ((1 - fx) * lit(i, j) + fx * lit(i + 1, j)) + fy * ((1 - fx) * lit(i, j + 1) + fx * lit(i + 1, j + 1));
  return t * v;
}

const float* ShadowMaps::StrandTransmittance(size_t strand, size_t points) const {
  if (strand + 1 >= strand_offset.size() || strand_offset[strand + 1] - strand_offset[strand] != points) return nullptr;
  return point_transmittance.data() + size_t(strand_offset[strand]) * lights.size();
}

Result<ShadowMaps> BuildShadowMaps(const ShadowMapOptions& o, const Lighting& lighting, const std::vector<Strand>& strands, double wisp_radius_m,
                                   const std::vector<const TriangleMesh*>& occluders) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (!(wisp_radius_m > 0 && wisp_radius_m < 0.05))
    return InvalidArgument("shadow maps: wisp_radius_m must be in (0, 0.05) m, got " + std::to_string(wisp_radius_m));
  for (const Light& li : lighting.lights)
    if (!(li.direction_to_light.norm() > 0)) return InvalidArgument("shadow maps: a light has no direction");
  ShadowMaps out;
  size_t points = 0;
  for (const Strand& s : strands) points += s.points.size();
  if (points == 0) return out;
  if (points >= (size_t(1) << 32)) return InvalidArgument("shadow maps: more than 2^32 strand points");
  const size_t nl = lighting.lights.size();
  out.lights.resize(nl);
  out.strand_offset.reserve(strands.size() + 1);
  out.strand_offset.push_back(0);
  for (const Strand& s : strands) out.strand_offset.push_back(out.strand_offset.back() + uint32_t(s.points.size()));
  out.point_transmittance.assign(points * nl, 1.f);
  auto build = [&](size_t l) {
    ShadowMap& m = out.lights[l];
    m.light_from_rig = LightFrame(lighting.lights[l].direction_to_light);
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(kInf), hi = -lo;
    for (const Strand& s : strands)
      for (const auto& p : s.points) {
        Eigen::Vector3f q = m.light_from_rig * ToVec(p);
        lo = lo.cwiseMin(q);
        hi = hi.cwiseMax(q);
      }
    lo.array() -= float(o.margin_m);
    hi.array() += float(o.margin_m);
    Eigen::Vector3f ext = hi - lo;
    double voxel = std::max(o.voxel_m, std::cbrt(double(ext.x()) * ext.y() * ext.z() / o.max_voxels));
    m.voxel_m = float(voxel);
    m.origin = lo;
    m.nx = std::max(2, int(std::ceil(ext.x() / voxel)));
    m.ny = std::max(2, int(std::ceil(ext.y() / voxel)));
    m.nz = std::max(2, int(std::ceil(ext.z() / voxel)));
    BuildVolume(strands, float(2 * wisp_radius_m * o.strand_opacity), &m);
    m.texel_m = float(o.occluder_texel_m);
    m.mx = std::max(2, int(std::ceil(m.nx * voxel / o.occluder_texel_m)));
    m.my = std::max(2, int(std::ceil(m.ny * voxel / o.occluder_texel_m)));
    m.occluder_bias_m = float(o.occluder_bias_m);
    BuildOccluders(occluders, &m);
    size_t i = 0;
    for (const Strand& s : strands)
      for (const auto& p : s.points) out.point_transmittance[i++ * nl + l] = m.Transmittance(ToVec(p));
  };
  std::vector<std::thread> pool;
  for (size_t l = 1; l < nl; ++l) pool.emplace_back(build, l);
  build(0);
  for (auto& t : pool) t.join();
  return out;
}

Result<std::shared_ptr<const ShadowMaps>> ShadowMapCache::Get(const ShadowMapOptions& o, const Lighting& lighting, const std::vector<Strand>& strands,
                                                              double wisp_radius_m, const std::vector<const TriangleMesh*>& occluders) {
  const uint64_t key = Fingerprint(o, lighting, strands, wisp_radius_m, occluders);
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& e : entries_)
    if (e.first == key) return e.second;
  // Built under the lock: a second thread asking for the same scene waits for these maps instead of
  // building its own.
  HAIR_ASSIGN_OR_RETURN(ShadowMaps maps, BuildShadowMaps(o, lighting, strands, wisp_radius_m, occluders));
  ++builds_;
  auto shared = std::make_shared<const ShadowMaps>(std::move(maps));
  if (entries_.size() >= kCacheEntries) entries_.erase(entries_.begin());
  entries_.emplace_back(key, shared);
  return std::shared_ptr<const ShadowMaps>(shared);
}

int ShadowMapCache::builds() const {
  std::lock_guard<std::mutex> lock(mu_);
  return builds_;
}

}  // namespace hair::sim
