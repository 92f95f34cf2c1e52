// The strand renderers of raster.h: depth-style solid strands, the Kajiya-Kay baseline and the
// Marschner fibres (shaded segments, binned into tiles, composited front to back).
#include <algorithm>
#include <cmath>
#include <memory>

#include "common/sim/hair_shading.h"
#include "common/sim/raster.h"
#include "common/sim/raster_detail.h"
#include "common/sim/shadow_map.h"

namespace hair::sim {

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

// Step 1 of the Marschner renderer: each strand point is shaded once (R, TT, TRT and diffuse per
// light under its shadow map, plus ambient and the camera's fill); the segments between the points
// kept on a W x H screen carry the colours of their ends.
std::vector<ScreenSeg> ShadeStrandSegments(const RenderCamera& cam, const std::vector<Strand>& strands, double radius_m,
                                           const Eigen::Vector3d& albedo, const RenderOptions& o, int W, int H,
                                           const std::vector<Eigen::Vector3f>* strand_albedo) {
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

  std::vector<ScreenSeg> segs;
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
  return segs;
}

// A tile's entry: a segment and its far end's depth, so that a tile sorts without touching segments.
struct TileEntry {
  float far_z;
  uint32_t seg;
};

// Segments binned into kTile-pixel tiles: tile t's entries are entries[start[t] .. start[t + 1]).
struct TileBins {
  int tiles_x = 0, tiles_y = 0;
  std::vector<uint32_t> start;
  std::vector<TileEntry> entries;
};

// Step 2: bin the segments into tiles (count, prefix sums, fill).
TileBins BinSegments(const std::vector<ScreenSeg>& segs, int W, int H) {
  TileBins bins;
  const int tiles_x = bins.tiles_x = (W + kTile - 1) / kTile;
  bins.tiles_y = (H + kTile - 1) / kTile;
  std::vector<uint32_t>& tile_count = bins.start;
  tile_count.assign(size_t(tiles_x) * bins.tiles_y + 1, 0);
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
  std::vector<TileEntry>& entries = bins.entries;
  entries.resize(tile_count.back());
  std::vector<uint32_t> fill(tile_count.begin(), tile_count.end() - 1);
  for (size_t si = 0; si < segs.size(); ++si) {
    int a, b, c, d;
    if (!tile_range(segs[si], &a, &b, &c, &d)) continue;
    float key = std::max(segs[si].za, segs[si].zb);
    for (int ty = c; ty <= d; ++ty)
      for (int tx = a; tx <= b; ++tx) entries[fill[size_t(ty) * tiles_x + tx]++] = {key, uint32_t(si)};
  }
  return bins;
}

// Step 3: per tile, its segments near to far, composited front to back, then under the surfaces
// already drawn.
void CompositeTiles(const std::vector<ScreenSeg>& segs, TileBins& bins, Frame* f) {
  const int W = f->width, H = f->height;
  const int tiles_x = bins.tiles_x, tiles_y = bins.tiles_y;
  auto acc = std::make_unique<TileAccum>();
  for (int ty = 0; ty < tiles_y; ++ty)
    for (int tx = 0; tx < tiles_x; ++tx) {
      size_t ti = size_t(ty) * tiles_x + tx;
      TileEntry* b = bins.entries.data() + bins.start[ti];
      TileEntry* e = bins.entries.data() + bins.start[ti + 1];
      if (b == e) continue;
      // Near to far by each segment's far end (the back-to-front order reversed), so that opaque pixels stop taking hair.
      std::sort(b, e, [](const TileEntry& x, const TileEntry& y) { return x.far_z < y.far_z || (x.far_z == y.far_z && x.seg > y.seg); });
      acc->x0 = tx * kTile;
      acc->y0 = ty * kTile;
      acc->x1 = std::min(W - 1, acc->x0 + kTile - 1);
      acc->y1 = std::min(H - 1, acc->y0 + kTile - 1);
      const int pixels = (acc->x1 - acc->x0 + 1) * (acc->y1 - acc->y0 + 1);
      std::fill(std::begin(acc->color), std::end(acc->color), Eigen::Vector3f::Zero());
      std::fill(std::begin(acc->alpha), std::end(acc->alpha), 0.f);
      acc->opaque = 0;
      for (TileEntry* it = b; it != e && acc->opaque < pixels; ++it) RasterSegment(segs[it->seg], *f, acc.get());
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

// Marschner fibres: shaded segments, binned into 32-pixel tiles and composited front to back per tile.
void DrawStrandsMarschner(const RenderCamera& cam, const std::vector<Strand>& strands, double radius_m, const Eigen::Vector3d& albedo,
                          const RenderOptions& o, Frame* f, const std::vector<Eigen::Vector3f>* strand_albedo) {
  const std::vector<ScreenSeg> segs = ShadeStrandSegments(cam, strands, radius_m, albedo, o, f->width, f->height, strand_albedo);
  TileBins bins = BinSegments(segs, f->width, f->height);
  CompositeTiles(segs, bins, f);
}

}  // namespace

void DrawStrandsShaded(const RenderCamera& cam, const std::vector<Strand>& strands, double radius_m, const Eigen::Vector3d& albedo,
                       const RenderOptions& o, Frame* f, const std::vector<Eigen::Vector3f>* strand_albedo) {
  if (o.hair_shading == HairShading::kKajiyaKay)
    DrawStrandsKajiyaKay(cam, strands, radius_m, albedo, o, f);
  else
    DrawStrandsMarschner(cam, strands, radius_m, albedo, o, f, strand_albedo);
}

}  // namespace hair::sim
