#include "common/sim/studio.h"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

namespace hair::sim {

std::vector<StudioLight> StudioLightDirections() {
  return {{"key", Eigen::Vector3d(0.5, 0.6, 0.65).normalized()},
          {"fill", Eigen::Vector3d(-0.7, 0.2, 0.6).normalized()},
          {"rim", Eigen::Vector3d(0.2, 0.7, -0.8).normalized()}};
}

Status StudioOptions::Validate() const {
  auto in = [](double v, double lo, double hi) { return v >= lo && v <= hi; };
  if (!in(floor_below_m, 0.8, 2.2)) return InvalidArgument("studio: floor_below_m must be 0.8..2.2 m");
  if (!in(ceiling_height_m, 2.4, 5.0)) return InvalidArgument("studio: ceiling_height_m must be 2.4..5 m");
  if (!in(room_half_width_m, 2.5, 10) || !in(room_front_m, 2.5, 10) || !in(room_back_m, 2.5, 10))
    return InvalidArgument("studio: room_half_width_m, room_front_m and room_back_m must be 2.5..10 m");
  if (!in(backdrop_distance_m, 1.6, room_back_m - 0.05))
    return InvalidArgument("studio: backdrop_distance_m must be 1.6 m .. room_back_m - 0.05 m (behind the stations, inside the room)");
  if (!in(backdrop_width_m, 0.5, 2 * room_half_width_m)) return InvalidArgument("studio: backdrop_width_m must be 0.5 m .. the room's width");
  if (!in(backdrop_sweep_m, 0.05, 1.5) || !in(backdrop_height_m, backdrop_sweep_m + 0.1, ceiling_height_m))
    return InvalidArgument("studio: backdrop_sweep_m must be 0.05..1.5 m and backdrop_height_m above the sweep and below the ceiling");
  if (!in(backdrop_floor_m, 0, 3)) return InvalidArgument("studio: backdrop_floor_m must be 0..3 m");
  if (!in(light_distance_m, 1, 4)) return InvalidArgument("studio: light_distance_m must be 1..4 m");
  if (!in(softbox_m, 0.2, 1.5)) return InvalidArgument("studio: softbox_m must be 0.2..1.5 m");
  for (const Eigen::Vector3d* a : {&backdrop_albedo, &wall_albedo, &floor_albedo, &stand_albedo})
    if ((a->array() < 0).any() || (a->array() > 1).any()) return InvalidArgument("studio: albedos must be 0..1 per channel");
  if (!in(tile_m, 0.05, 1)) return InvalidArgument("studio: tile_m must be 0.05..1 m");
  return Status::Ok();
}

void AppendMesh(const TriangleMesh& part, TriangleMesh* m) {
  const int base = int(m->vertices.size());
  m->vertices.insert(m->vertices.end(), part.vertices.begin(), part.vertices.end());
  for (const auto& t : part.triangles) m->triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
}

namespace {

using Eigen::Vector3d;

// Unit vectors perpendicular to a and to each other.
void Frame2(const Vector3d& a, Vector3d* u, Vector3d* v) {
  Vector3d h = std::abs(a.y()) < 0.9 ? Vector3d::UnitY() : Vector3d::UnitX();
  *u = a.cross(h).normalized();
  *v = a.cross(*u).normalized();
}

// A frustum (a cylinder when r0 == r1) from bottom to top, with optional end caps; cut into
// bands at most 0.1 m long, as the renderer drops a triangle with a vertex out of view.
TriangleMesh MakeFrustum(const Vector3d& bottom, const Vector3d& top, double r0, double r1, int segments, bool caps) {
  TriangleMesh m;
  Vector3d axis = (top - bottom).normalized(), u, v;
  Frame2(axis, &u, &v);
  const int bands = std::max(1, int(std::ceil((top - bottom).norm() / 0.1)));
  for (int e = 0; e <= bands; ++e)
    for (int j = 0; j < segments; ++j) {
      double th = 2 * M_PI * j / segments, f = double(e) / bands, r = r0 + f * (r1 - r0);
      m.vertices.push_back((bottom + f * (top - bottom) + r * (std::cos(th) * u + std::sin(th) * v)).cast<float>());
    }
  for (int e = 0; e < bands; ++e)
    for (int j = 0; j < segments; ++j) {
      int a = e * segments + j, b = e * segments + (j + 1) % segments, c = a + segments, d = b + segments;
      m.triangles.push_back({a, b, c});
      m.triangles.push_back({b, d, c});
    }
  if (caps) {
    for (int e : {0, bands}) {
      const int base = int(m.vertices.size());
      for (int j = 0; j < segments; ++j) m.vertices.push_back(m.vertices[size_t(e * segments + j)]);
      m.vertices.push_back((e ? top : bottom).cast<float>());
      for (int j = 0; j < segments; ++j) m.triangles.push_back({base + j, base + segments, base + (j + 1) % segments});
    }
  }
  return m;
}

// A rectangle origin + [0,1]^2 spanned by eu and ev, tiled so no tile side exceeds tile_m.
TriangleMesh MakeQuad(const Vector3d& origin, const Vector3d& eu, const Vector3d& ev, double tile_m) {
  TriangleMesh m;
  const int nu = std::max(1, int(std::ceil(eu.norm() / tile_m))), nv = std::max(1, int(std::ceil(ev.norm() / tile_m)));
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) m.vertices.push_back((origin + eu * (double(i) / nu) + ev * (double(j) / nv)).cast<float>());
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      int a = j * (nu + 1) + i, b = a + 1, c = a + nu + 1, d = c + 1;
      m.triangles.push_back({a, b, d});
      m.triangles.push_back({a, d, c});
    }
  return m;
}

// An axis-aligned box standing on y = floor, centred at (x, z) with sides sx, sy, sz.
TriangleMesh MakeBox(double x, double floor_y, double z, double sx, double sy, double sz, double tile_m) {
  TriangleMesh m;
  Vector3d lo(x - sx / 2, floor_y, z - sz / 2);
  Vector3d ex(sx, 0, 0), ey(0, sy, 0), ez(0, 0, sz);
  AppendMesh(MakeQuad(lo, ex, ez, tile_m), &m);
  AppendMesh(MakeQuad(lo + ey, ex, ez, tile_m), &m);
  AppendMesh(MakeQuad(lo, ex, ey, tile_m), &m);
  AppendMesh(MakeQuad(lo + ez, ex, ey, tile_m), &m);
  AppendMesh(MakeQuad(lo, ez, ey, tile_m), &m);
  AppendMesh(MakeQuad(lo + ex, ez, ey, tile_m), &m);
  return m;
}

TriangleMesh MakeEllipsoidMesh(const Vector3d& c, const Vector3d& semi, int rings, int segments) {
  TriangleMesh m;
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      double phi = M_PI * r / rings, th = 2 * M_PI * s / segments;
      m.vertices.push_back(
          (c + Vector3d(std::sin(phi) * std::sin(th), std::cos(phi), std::sin(phi) * std::cos(th)).cwiseProduct(semi)).cast<float>());
    }
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      int a = r * segments + s, b = r * segments + (s + 1) % segments, cc = a + segments, d = b + segments;
      m.triangles.push_back({a, cc, d});
      m.triangles.push_back({a, d, b});
    }
  return m;
}

SceneMesh Named(const std::string& name, TriangleMesh mesh, const Eigen::Vector3d& albedo) {
  SceneMesh s;
  s.name = "studio/" + name;
  s.mesh = std::move(mesh);
  s.vertex_normals = FaceNormals(s.mesh);
  s.material = Material::kBackdrop;
  s.albedo = albedo;
  return s;
}

// The paper sweep: upright at z = -distance, curving into the floor, running forward on it.
TriangleMesh MakeSweep(const StudioOptions& o, double floor_y) {
  std::vector<Eigen::Vector2d> profile;  // (z, y)
  const double R = o.backdrop_sweep_m, z0 = -o.backdrop_distance_m, lift = 0.003;
  const int up = std::max(1, int(std::ceil((o.backdrop_height_m - R) / o.tile_m)));
  for (int i = 0; i < up; ++i) profile.emplace_back(z0, floor_y + o.backdrop_height_m - (o.backdrop_height_m - R) * i / up);
  const int arc = 16;
  for (int i = 0; i <= arc; ++i) {
    double a = 0.5 * M_PI * i / arc;
    profile.emplace_back(z0 + R - R * std::cos(a), floor_y + lift + (R - lift) * (1 - std::sin(a)));
  }
  const int run = int(std::ceil(o.backdrop_floor_m / o.tile_m));
  for (int i = 1; i <= run; ++i) profile.emplace_back(z0 + R + o.backdrop_floor_m * i / run, floor_y + lift);
  const int nx = std::max(1, int(std::ceil(o.backdrop_width_m / o.tile_m)));
  TriangleMesh m;
  for (const auto& p : profile)
    for (int i = 0; i <= nx; ++i) m.vertices.emplace_back(float(-o.backdrop_width_m / 2 + o.backdrop_width_m * i / nx), float(p.y()), float(p.x()));
  for (int r = 0; r + 1 < int(profile.size()); ++r)
    for (int i = 0; i < nx; ++i) {
      int a = r * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      m.triangles.push_back({a, b, d});
      m.triangles.push_back({a, d, c});
    }
  return m;
}

// A light stand (tripod and pole) and its softbox, which faces the head from `centre`.
void AddLightStand(const StudioOptions& o, const StudioLight& light, double floor_y, std::vector<SceneMesh>* out) {
  const Vector3d dir = light.direction_to_light;
  const Vector3d centre = o.light_distance_m * dir;  // the diffuser's centre
  Vector3d u, v;
  Frame2(dir, &u, &v);
  const double h = o.softbox_m / 2, back_h = 0.12, depth = 0.55 * o.softbox_m;
  const Vector3d back = centre + depth * dir;
  auto corner = [&](const Vector3d& c, double s, int k) {
    const double su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
    return Vector3d(c + s * (su[k] * u + sv[k] * v));
  };
  TriangleMesh front, shell;
  for (int k = 0; k < 4; ++k) front.vertices.push_back(corner(centre, h, k).cast<float>());
  front.triangles = {{0, 1, 2}, {0, 2, 3}};
  for (int k = 0; k < 4; ++k) {
    TriangleMesh side;
    side.vertices = {corner(centre, h, k).cast<float>(), corner(centre, h, (k + 1) % 4).cast<float>(),
                     corner(back, back_h, (k + 1) % 4).cast<float>(), corner(back, back_h, k).cast<float>()};
    side.triangles = {{0, 1, 2}, {0, 2, 3}};
    AppendMesh(side, &shell);
  }
  TriangleMesh cap;
  for (int k = 0; k < 4; ++k) cap.vertices.push_back(corner(back, back_h, k).cast<float>());
  cap.triangles = {{0, 2, 1}, {0, 3, 2}};
  AppendMesh(cap, &shell);
  // The pole stands under the softbox's back; three legs spread from a hub 0.6 m up.
  const Vector3d foot(back.x(), floor_y, back.z()), hub = foot + Vector3d(0, 0.6, 0);
  TriangleMesh stand = MakeFrustum(hub - Vector3d(0, 0.05, 0), back, 0.016, 0.014, 12, true);
  const double spin = std::atan2(dir.x(), dir.z());
  for (int k = 0; k < 3; ++k) {
    double a = spin + 2 * M_PI * k / 3;
    AppendMesh(MakeFrustum(foot + 0.45 * Vector3d(std::sin(a), 0, std::cos(a)), hub, 0.011, 0.011, 8, true), &stand);
  }
  out->push_back(Named(std::string("softbox-") + light.name + "-diffuser", front, Vector3d(0.85, 0.85, 0.85)));
  out->push_back(Named(std::string("softbox-") + light.name, shell, o.stand_albedo));
  out->push_back(Named(std::string("stand-") + light.name, stand, o.stand_albedo));
}

}  // namespace

TriangleMesh MakeCylinder(const Eigen::Vector3d& bottom, const Eigen::Vector3d& top, double radius_m, int segments, bool caps) {
  return MakeFrustum(bottom, top, radius_m, radius_m, segments, caps);
}

Result<std::vector<SceneMesh>> MakeStudioMeshes(const StudioOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::vector<SceneMesh> out;
  const double F = -o.floor_below_m, C = F + o.ceiling_height_m, W = o.room_half_width_m, Zf = o.room_front_m, Zb = -o.room_back_m;
  const double t = o.tile_m;
  out.push_back(Named("floor", MakeQuad({-W, F, Zb}, {2 * W, 0, 0}, {0, 0, Zf - Zb}, t), o.floor_albedo));
  out.push_back(Named("ceiling", MakeQuad({-W, C, Zb}, {2 * W, 0, 0}, {0, 0, Zf - Zb}, t), Vector3d(0.62, 0.62, 0.60)));
  TriangleMesh walls;
  AppendMesh(MakeQuad({-W, F, Zb}, {2 * W, 0, 0}, {0, C - F, 0}, t), &walls);    // back
  AppendMesh(MakeQuad({-W, F, Zf}, {2 * W, 0, 0}, {0, C - F, 0}, t), &walls);    // front
  AppendMesh(MakeQuad({-W, F, Zb}, {0, 0, Zf - Zb}, {0, C - F, 0}, t), &walls);  // left (-x)
  AppendMesh(MakeQuad({W, F, Zb}, {0, 0, Zf - Zb}, {0, C - F, 0}, t), &walls);   // right (+x)
  out.push_back(Named("walls", walls, o.wall_albedo));
  out.push_back(Named("backdrop", MakeSweep(o, F), o.backdrop_albedo));
  if (o.light_stands)
    for (const StudioLight& l : StudioLightDirections()) AddLightStand(o, l, F, &out);
  if (o.props) {
    // Each prop stands at least 1.8 m from the head, between the stations' lines of sight.
    // A stool, back left.
    TriangleMesh stool = MakeCylinder({-1.75, F + 0.62, -1.75}, {-1.75, F + 0.66, -1.75}, 0.19, 24, true);
    for (int k = 0; k < 3; ++k) {
      double a = 2 * M_PI * k / 3 + 0.3;
      AppendMesh(MakeCylinder({-1.75 + 0.2 * std::sin(a), F, -1.75 + 0.2 * std::cos(a)},
                              {-1.75 + 0.12 * std::sin(a), F + 0.62, -1.75 + 0.12 * std::cos(a)}, 0.014, 8, true),
                 &stool);
    }
    out.push_back(Named("stool", stool, Vector3d(0.35, 0.22, 0.12)));
    // A table along the right wall, behind the rig's right.
    TriangleMesh table = MakeBox(2.9, F + 0.71, -1.3, 0.7, 0.04, 1.2, t);
    for (double dx : {-0.3, 0.3})
      for (double dz : {-0.55, 0.55}) AppendMesh(MakeBox(2.9 + dx, F, -1.3 + dz, 0.04, 0.71, 0.04, t), &table);
    out.push_back(Named("table", table, Vector3d(0.45, 0.44, 0.42)));
    // A tall cabinet against the left wall.
    out.push_back(Named("cabinet", MakeBox(-W + 0.26, F, -1.4, 0.5, 1.9, 0.9, t), Vector3d(0.60, 0.58, 0.52)));
    // A potted plant in the front-right corner.
    out.push_back(Named("plant-pot", MakeFrustum({2.5, F, 2.7}, {2.5, F + 0.42, 2.7}, 0.15, 0.2, 24, true), Vector3d(0.40, 0.18, 0.10)));
    TriangleMesh plant;
    AppendMesh(MakeEllipsoidMesh({2.5, F + 0.75, 2.7}, {0.28, 0.35, 0.26}, 12, 20), &plant);
    AppendMesh(MakeEllipsoidMesh({2.42, F + 1.15, 2.64}, {0.2, 0.26, 0.2}, 12, 20), &plant);
    out.push_back(Named("plant", plant, Vector3d(0.07, 0.16, 0.05)));
  }
  return out;
}

}  // namespace hair::sim
