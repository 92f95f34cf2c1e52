#include "common/sim/body.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace hair::sim {

Status BodyOptions::Validate() const {
  if (shoulder_width_m < 0.30 || shoulder_width_m > 0.55) return InvalidArgument("body: shoulder_width_m must be 0.30..0.55 m");
  if (chest_depth_m < 0.15 || chest_depth_m > 0.35) return InvalidArgument("body: chest_depth_m must be 0.15..0.35 m");
  if (neck_half_width_m < 0.035 || neck_half_width_m > 0.08 || neck_half_depth_m < 0.035 || neck_half_depth_m > 0.08)
    return InvalidArgument("body: neck_half_width_m and neck_half_depth_m must be 0.035..0.08 m");
  if (neck_top_y_m < -0.14 || neck_top_y_m > -0.05) return InvalidArgument("body: neck_top_y_m must be -0.14..-0.05 m (inside the head's neck)");
  if (bottom_y_m < -1.2 || bottom_y_m > -0.50) return InvalidArgument("body: bottom_y_m must be -1.2..-0.5 m (below the shoulders)");
  if (collar_y_m > -0.15 || collar_y_m < -0.30) return InvalidArgument("body: collar_y_m must be -0.30..-0.15 m");
  if ((clothing_albedo.array() < 0).any() || (clothing_albedo.array() > 1).any() || (skin_albedo.array() < 0).any() ||
      (skin_albedo.array() > 1).any())
    return InvalidArgument("body: albedos must be 0..1 per channel");
  if (segments < 8 || segments > 512) return InvalidArgument("body: segments must be 8..512");
  if (rings_per_10cm < 1 || rings_per_10cm > 100) return InvalidArgument("body: rings_per_10cm must be 1..100");
  return Status::Ok();
}

namespace {

// Monotone cubic (Fritsch-Carlson) through (x[i], f[i]), x increasing: no overshoot between keys.
double MonotoneCubic(const std::vector<double>& x, const std::vector<double>& f, double t) {
  const size_t n = x.size();
  if (t <= x.front()) return f.front();
  if (t >= x.back()) return f.back();
  std::vector<double> d(n - 1), m(n);
  for (size_t i = 0; i + 1 < n; ++i) d[i] = (f[i + 1] - f[i]) / (x[i + 1] - x[i]);
  m[0] = d[0];
  m[n - 1] = d[n - 2];
  for (size_t i = 1; i + 1 < n; ++i) m[i] = d[i - 1] * d[i] <= 0 ? 0.0 : (d[i - 1] + d[i]) / 2;
  for (size_t i = 0; i + 1 < n; ++i) {
    if (d[i] == 0) {
      m[i] = m[i + 1] = 0;
      continue;
    }
    double a = m[i] / d[i], b = m[i + 1] / d[i], s = a * a + b * b;
    if (s > 9) {
      double k = 3 / std::sqrt(s);
      m[i] = k * a * d[i];
      m[i + 1] = k * b * d[i];
    }
  }
  size_t i = size_t(std::upper_bound(x.begin(), x.end(), t) - x.begin()) - 1;
  double h = x[i + 1] - x[i], u = (t - x[i]) / h, u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * f[i] + (u3 - 2 * u2 + u) * h * m[i] + (-2 * u3 + 3 * u2) * f[i + 1] + (u3 - u2) * h * m[i + 1];
}

// The profile's key sections, top to bottom. The neck starts inside the ICT head's neck and
// leaves it before the head mesh ends (its lower edge is at y -0.19 at the back, -0.23 in front,
// 0.12 m out at the sides), so that edge is hidden inside the body.
std::vector<BodySection> KeySections(const BodyOptions& o) {
  const double s = o.shoulder_width_m / 2, c = o.chest_depth_m / 2;
  return {
      {o.neck_top_y_m, 0.86 * o.neck_half_width_m, 0.85 * o.neck_half_depth_m, -0.018, 2.0},
      {-0.145, o.neck_half_width_m, o.neck_half_depth_m, -0.020, 2.0},  // throat
      {-0.175, 0.54 * s, 0.78 * c, -0.022, 2.2},                        // base of the neck, trapezius
      {-0.205, 0.80 * s, 0.89 * c, -0.020, 2.6},                        // trapezius slope
      {-0.240, 0.95 * s, 0.96 * c, -0.015, 3.0},                        // top of the shoulders
      {-0.285, s, 0.995 * c, -0.010, 3.2},                              // shoulders at their widest
      {-0.360, 0.95 * s, c, -0.005, 3.0},                               // arms and chest
      {-0.480, 0.90 * s, 0.98 * c, -0.005, 3.0},                        // ribs
      {o.bottom_y_m, 0.85 * s, 0.93 * c, -0.010, 3.0},                  // waist
  };
}

BodySection Interpolate(const std::vector<BodySection>& keys, double y) {
  std::vector<double> t, a, b, zc, n;
  for (auto it = keys.rbegin(); it != keys.rend(); ++it) {  // increasing in y
    t.push_back(it->y);
    a.push_back(it->a);
    b.push_back(it->b);
    zc.push_back(it->zc);
    n.push_back(it->n);
  }
  return {y, MonotoneCubic(t, a, y), MonotoneCubic(t, b, y), MonotoneCubic(t, zc, y), MonotoneCubic(t, n, y)};
}

Eigen::Vector3f SectionPoint(const BodySection& s, double theta) {
  // theta 0 faces +z (the face), pi/2 is +x, as the ellipsoid head's tessellation.
  double sx = std::sin(theta), cz = std::cos(theta), e = 2.0 / s.n;
  double x = s.a * std::copysign(std::pow(std::abs(sx), e), sx);
  double z = s.zc + s.b * std::copysign(std::pow(std::abs(cz), e), cz);
  return {float(x), float(s.y), float(z)};
}

// A lofted band through the given sections (top to bottom), optionally closed at the bottom.
TriangleMesh Loft(const std::vector<BodySection>& rings, int segments, bool cap_bottom) {
  TriangleMesh m;
  for (const BodySection& s : rings)
    for (int j = 0; j < segments; ++j) m.vertices.push_back(SectionPoint(s, 2 * M_PI * j / segments));
  auto idx = [&](int r, int j) { return r * segments + (j % segments); };
  for (int r = 0; r + 1 < int(rings.size()); ++r)
    for (int j = 0; j < segments; ++j) {
      m.triangles.push_back({idx(r, j), idx(r + 1, j), idx(r + 1, j + 1)});
      m.triangles.push_back({idx(r, j), idx(r + 1, j + 1), idx(r, j + 1)});
    }
  if (cap_bottom) {
    const BodySection& s = rings.back();
    const int base = int(m.vertices.size());
    for (int j = 0; j < segments; ++j) m.vertices.push_back(SectionPoint(s, 2 * M_PI * j / segments));
    m.vertices.emplace_back(0.0f, float(s.y), float(s.zc));
    const int centre = int(m.vertices.size()) - 1;
    for (int j = 0; j < segments; ++j) m.triangles.push_back({base + j, centre, base + (j + 1) % segments});
  }
  return m;
}

}  // namespace

BodySection Body::Section(double y) const {
  if (y >= sections.front().y) return sections.front();
  if (y <= sections.back().y) return sections.back();
  // Sections run top to bottom: find the pair around y.
  auto it = std::lower_bound(sections.begin(), sections.end(), y, [](const BodySection& s, double v) { return s.y > v; });
  const BodySection& lo = *it;
  const BodySection& hi = *(it - 1);
  double w = (hi.y - y) / (hi.y - lo.y);
  return {y, hi.a + w * (lo.a - hi.a), hi.b + w * (lo.b - hi.b), hi.zc + w * (lo.zc - hi.zc), hi.n + w * (lo.n - hi.n)};
}

bool PushOutOfBody(const Body& body, double margin_m, Eigen::Vector3d* p) {
  if (body.sections.empty() || p->y() > body.TopY() || p->y() < body.BottomY()) return false;
  BodySection s = body.Section(p->y());
  double a = s.a + margin_m, b = s.b + margin_m;
  double dx = p->x(), dz = p->z() - s.zc;
  double f = std::pow(std::pow(std::abs(dx) / a, s.n) + std::pow(std::abs(dz) / b, s.n), 1.0 / s.n);
  if (f >= 1.0) return false;
  if (f < 1e-9) {
    p->z() = s.zc - b;  // on the axis: out through the back
    return true;
  }
  p->x() = dx / f;
  p->z() = s.zc + dz / f;
  return true;
}

Result<Body> MakeBody(const BodyOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const std::vector<BodySection> keys = KeySections(o);
  // Rings evenly spaced along the profile's length, so the steep trapezius gets as many as the
  // straight torso; one ring exactly at the collar, where the skin meets the clothing.
  const int fine = 2000;
  std::vector<double> ys(fine + 1), len(fine + 1, 0);
  BodySection prev = Interpolate(keys, o.neck_top_y_m);
  ys[0] = o.neck_top_y_m;
  for (int i = 1; i <= fine; ++i) {
    ys[i] = o.neck_top_y_m + (o.bottom_y_m - o.neck_top_y_m) * i / fine;
    BodySection s = Interpolate(keys, ys[i]);
    len[i] = len[i - 1] + std::sqrt(std::pow(s.y - prev.y, 2) + std::pow(s.a - prev.a, 2) + std::pow(s.b - prev.b, 2));
    prev = s;
  }
  const int rings = std::max(4, int(std::ceil(len.back() / 0.1 * o.rings_per_10cm)));
  Body body;
  bool collar_added = false;
  for (int r = 0; r <= rings; ++r) {
    double target = len.back() * r / rings;
    size_t i = size_t(std::lower_bound(len.begin(), len.end(), target) - len.begin());
    i = std::min(i, size_t(fine));
    double y = ys[i];
    if (!collar_added && y <= o.collar_y_m) {
      if (y < o.collar_y_m) body.sections.push_back(Interpolate(keys, o.collar_y_m));
      collar_added = true;
    }
    body.sections.push_back(Interpolate(keys, y));
  }
  std::vector<BodySection> neck, torso;
  for (const BodySection& s : body.sections) {
    if (s.y >= o.collar_y_m) neck.push_back(s);
    if (s.y <= o.collar_y_m) torso.push_back(s);
  }
  body.neck.name = "subject/neck";
  body.neck.mesh = Loft(neck, o.segments, false);
  body.neck.vertex_normals = FaceNormals(body.neck.mesh);
  body.neck.material = Material::kSkin;
  body.neck.albedo = o.skin_albedo;
  body.torso.name = "subject/torso";
  body.torso.mesh = Loft(torso, o.segments, true);
  body.torso.vertex_normals = FaceNormals(body.torso.mesh);
  body.torso.material = Material::kClothing;
  body.torso.albedo = o.clothing_albedo;
  return body;
}

}  // namespace hair::sim
