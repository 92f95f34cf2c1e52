#include "common/sim/head.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "common/io/obj_mesh.h"

namespace hair::sim {

Status HeadOptions::Validate() const {
  if (!mesh_path.empty() && mesh_scale <= 0) return InvalidArgument("head: mesh_scale must be positive");
  if ((semi_axes_m.array() < 0.03).any() || (semi_axes_m.array() > 0.2).any())
    return InvalidArgument("head: ellipsoid semi-axes must each be 0.03..0.2 m");
  if (rings < 8 || segments < 8) return InvalidArgument("head: rings and segments must be at least 8");
  if (neck_length_m < 0.02 || neck_length_m > 0.6) return InvalidArgument("head: neck_length_m must be 0.02..0.6 m");
  return Status::Ok();
}

double Head::ScalpArea() const {
  double a = 0;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (!scalp_triangle[t]) continue;
    const auto& tri = mesh.triangles[t];
    a += 0.5 * (mesh.vertices[tri[1]] - mesh.vertices[tri[0]]).cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]).norm();
  }
  return a;
}

bool IsScalp(const Eigen::Vector3d& n) {
  // Hairline: lower at the back (the nape) than at the sides, and clear of the face and forehead.
  double back = std::max(0.0, -n.z());
  if (n.y() < 0.12 - 0.55 * back) return false;
  if (n.z() > 0.35 && n.y() < 0.62) return false;
  return true;
}

Eigen::Vector3d EllipsoidNormal(const Head& h, const Eigen::Vector3d& p) {
  Eigen::Vector3d q = (p - h.centre_m).cwiseQuotient(h.semi_axes_m.cwiseProduct(h.semi_axes_m));
  return q.norm() > 0 ? q.normalized() : Eigen::Vector3d::UnitY();
}

bool PushOutOfHead(const Head& h, double margin_m, Eigen::Vector3d* p) {
  Eigen::Vector3d axes = h.semi_axes_m.array() + margin_m;
  Eigen::Vector3d q = (*p - h.centre_m).cwiseQuotient(axes);
  double r = q.norm();
  if (r >= 1.0 || r == 0.0) return false;
  *p = h.centre_m + (q / r).cwiseProduct(axes);
  return true;
}

namespace {

void ComputeNormals(Head* h) {
  h->vertex_normals.assign(h->mesh.vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& t : h->mesh.triangles) {
    Eigen::Vector3f n = (h->mesh.vertices[t[1]] - h->mesh.vertices[t[0]]).cross(h->mesh.vertices[t[2]] - h->mesh.vertices[t[0]]);
    for (int k = 0; k < 3; ++k) h->vertex_normals[t[k]] += n;
  }
  for (auto& n : h->vertex_normals) n = n.norm() > 0 ? n.normalized() : Eigen::Vector3f::UnitY();
}

void MarkScalp(Head* h) {
  h->scalp_triangle.assign(h->mesh.triangles.size(), 0);
  for (size_t i = 0; i < h->mesh.triangles.size(); ++i) {
    const auto& t = h->mesh.triangles[i];
    Eigen::Vector3d c = ((h->mesh.vertices[t[0]] + h->mesh.vertices[t[1]] + h->mesh.vertices[t[2]]) / 3.0f).cast<double>();
    h->scalp_triangle[i] = IsScalp((c - h->centre_m).cwiseQuotient(h->semi_axes_m)) ? 1 : 0;
  }
}

Head MakeEllipsoid(const HeadOptions& o) {
  Head h;
  h.semi_axes_m = o.semi_axes_m;
  for (int r = 0; r <= o.rings; ++r) {
    double phi = M_PI * r / o.rings;  // 0 at the top
    for (int s = 0; s < o.segments; ++s) {
      double th = 2 * M_PI * s / o.segments;
      Eigen::Vector3d u(std::sin(phi) * std::sin(th), std::cos(phi), std::sin(phi) * std::cos(th));
      h.mesh.vertices.push_back(u.cwiseProduct(o.semi_axes_m).cast<float>());
    }
  }
  auto idx = [&](int r, int s) { return r * o.segments + (s % o.segments); };
  for (int r = 0; r < o.rings; ++r) {
    for (int s = 0; s < o.segments; ++s) {
      // Counter-clockwise seen from outside, so face normals point out.
      h.mesh.triangles.push_back({idx(r, s), idx(r + 1, s), idx(r + 1, s + 1)});
      h.mesh.triangles.push_back({idx(r, s), idx(r + 1, s + 1), idx(r, s + 1)});
    }
  }
  // A neck, so the head does not float: a cylinder from inside the skull down out of view.
  const int base = int(h.mesh.vertices.size());
  const double neck_r = 0.62 * o.semi_axes_m.x(), top = -0.65 * o.semi_axes_m.y(), bottom = top - o.neck_length_m;
  for (double y : {top, bottom})
    for (int s = 0; s < o.segments; ++s) {
      double th = 2 * M_PI * s / o.segments;
      h.mesh.vertices.emplace_back(float(neck_r * std::sin(th)), float(y), float(neck_r * std::cos(th)));
    }
  for (int s = 0; s < o.segments; ++s) {
    int a = base + s, b = base + (s + 1) % o.segments, c = a + o.segments, d = b + o.segments;
    h.mesh.triangles.push_back({a, c, b});
    h.mesh.triangles.push_back({b, c, d});
  }
  return h;
}

}  // namespace

Result<Head> MakeHead(const HeadOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  Head h;
  if (o.mesh_path.empty()) {
    h = MakeEllipsoid(o);
  } else {
    HAIR_ASSIGN_OR_RETURN(TriangleMesh m, ReadObjMesh(o.mesh_path));
    int keep = o.mesh_skin_vertex_count < 0 ? int(m.vertices.size()) : std::min<int>(o.mesh_skin_vertex_count, int(m.vertices.size()));
    for (auto& v : m.vertices) v *= float(o.mesh_scale);
    for (const auto& t : m.triangles)
      if (t[0] < keep && t[1] < keep && t[2] < keep) h.mesh.triangles.push_back(t);
    m.vertices.resize(size_t(keep));
    h.mesh.vertices = std::move(m.vertices);
    if (h.mesh.triangles.empty())
      return InvalidArgument(o.mesh_path.string() + ": no faces left among the first " + std::to_string(keep) + " vertices");
    // The cranium: the part of the mesh above the ears, which a y-up head mesh has at its top.
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9), hi = Eigen::Vector3f::Constant(-1e9);
    for (const auto& v : h.mesh.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    double top = hi.y();
    double half_height = 0.105 * (hi.y() - lo.y()) / 0.338;  // scaled from a 33.8 cm head-and-neck mesh
    Eigen::Vector3f clo = Eigen::Vector3f::Constant(1e9), chi = Eigen::Vector3f::Constant(-1e9);
    for (const auto& v : h.mesh.vertices) {
      if (v.y() < top - half_height) continue;
      clo = clo.cwiseMin(v);
      chi = chi.cwiseMax(v);
    }
    Eigen::Vector3d centre(0.5 * (clo.x() + chi.x()), top - half_height, 0.5 * (clo.z() + chi.z()));
    // The width from the cranium above the ears (1.5 cm over the centre), the depth from the
    // forehead to the back of the skull; both widened by 6 %, as a skull is boxier than an
    // ellipsoid (ICT head: 8.4 x 10.5 x 10.3 cm semi-axes).
    double half_width = 0;
    for (const auto& v : h.mesh.vertices)
      if (v.y() > centre.y() + 0.015) half_width = std::max(half_width, std::abs(double(v.x()) - centre.x()));
    h.semi_axes_m = Eigen::Vector3d(1.06 * half_width, half_height, 1.06 * 0.5 * (chi.z() - clo.z()));
    for (auto& v : h.mesh.vertices) v -= centre.cast<float>();
    h.mesh_offset_m = centre;
    h.centre_m = Eigen::Vector3d::Zero();
  }
  ComputeNormals(&h);
  MarkScalp(&h);
  return h;
}

}  // namespace hair::sim
