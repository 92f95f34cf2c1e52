#include "common/sim/hair_growth.h"

#include <Eigen/Dense>
#include <cmath>
#include <random>

namespace hair::sim {

Result<HairStyle> ParseHairStyle(const std::string& name) {
  if (name == "straight") return HairStyle::kStraight;
  if (name == "wavy") return HairStyle::kWavy;
  if (name == "curly") return HairStyle::kCurly;
  return InvalidArgument("unknown hair style '" + name + "'; expected straight, wavy or curly");
}

const char* HairStyleName(HairStyle s) {
  switch (s) {
    case HairStyle::kStraight: return "straight";
    case HairStyle::kWavy: return "wavy";
    case HairStyle::kCurly: return "curly";
  }
  return "?";
}

Status HairOptions::Validate() const {
  if (num_strands < 1 || num_strands > 200000) return InvalidArgument("hair: num_strands must be 1..200000, got " + std::to_string(num_strands));
  if (length_m < 0.01 || length_m > 1.0) return InvalidArgument("hair: length_m must be 0.01..1.0 m");
  if (step_m < 0.0005 || step_m > length_m / 3) return InvalidArgument("hair: step_m must be 0.5 mm..length/3");
  if (curl_radius_m < 0 || curl_radius_m > 0.05) return InvalidArgument("hair: curl_radius_m must be 0..0.05 m");
  if (curl_period_m < 0.005) return InvalidArgument("hair: curl_period_m must be at least 5 mm");
  if (droop_per_m < 0 || droop_per_m > 200) return InvalidArgument("hair: droop_per_m must be 0..200");
  if (fibre_radius_m <= 0 || fibre_radius_m > 5e-4) return InvalidArgument("hair: fibre_radius_m must be in (0, 0.5 mm]");
  if (wisp_radius_m < fibre_radius_m || wisp_radius_m > 5e-3) return InvalidArgument("hair: wisp_radius_m must be fibre_radius_m..5 mm");
  return Status::Ok();
}

size_t HairModel::NumPoints() const {
  size_t n = 0;
  for (const auto& s : strands) n += s.points.size();
  return n;
}

namespace {

struct Root {
  Eigen::Vector3d p, n;
};

std::vector<Root> SampleRoots(const Head& head, int count, std::mt19937_64& rng) {
  std::vector<double> cdf;
  std::vector<size_t> tris;
  double total = 0;
  const auto& m = head.mesh;
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    if (!head.scalp_triangle[t]) continue;
    const auto& tr = m.triangles[t];
    total += 0.5 * (m.vertices[tr[1]] - m.vertices[tr[0]]).cross(m.vertices[tr[2]] - m.vertices[tr[0]]).norm();
    cdf.push_back(total);
    tris.push_back(t);
  }
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Root> roots;
  for (int i = 0; i < count && total > 0; ++i) {
    size_t k = size_t(std::lower_bound(cdf.begin(), cdf.end(), u(rng) * total) - cdf.begin());
    const auto& tr = m.triangles[tris[std::min(k, tris.size() - 1)]];
    double a = u(rng), b = u(rng);
    if (a + b > 1) {
      a = 1 - a;
      b = 1 - b;
    }
    Eigen::Vector3d p0 = m.vertices[tr[0]].cast<double>(), p1 = m.vertices[tr[1]].cast<double>(), p2 = m.vertices[tr[2]].cast<double>();
    Eigen::Vector3d p = p0 + a * (p1 - p0) + b * (p2 - p0);
    Eigen::Vector3d n = (head.vertex_normals[tr[0]] + head.vertex_normals[tr[1]] + head.vertex_normals[tr[2]]).cast<double>().normalized();
    roots.push_back({p, n});
  }
  return roots;
}

// A frame perpendicular to the tangent t, stable along a strand.
void Perpendiculars(const Eigen::Vector3d& t, const Eigen::Vector3d& hint, Eigen::Vector3d* n, Eigen::Vector3d* b) {
  Eigen::Vector3d h = std::abs(t.dot(hint)) > 0.95 ? Eigen::Vector3d::UnitX() : hint;
  *n = t.cross(h).normalized();
  *b = t.cross(*n).normalized();
}

}  // namespace

Result<HairModel> GrowHair(const Head& head, const HairOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  std::vector<Root> roots = SampleRoots(head, o.num_strands, rng);
  if (roots.empty()) return InvalidArgument("hair: the head has no scalp triangles to grow hair on");
  HairModel model;
  model.fibre_radius_m = o.fibre_radius_m;
  model.wisp_radius_m = o.wisp_radius_m;
  model.color = o.color;
  const double margin = 0.002;
  for (const Root& r : roots) {
    double len = o.length_m * (0.8 + 0.4 * u(rng));
    int steps = std::max(2, int(std::round(len / o.step_m)));
    // Combed: leave the scalp along the normal, leaning back and down, then droop under gravity.
    // Combed down and back, in the scalp's tangent plane; the strand leaves the scalp at a low angle.
    Eigen::Vector3d comb = Eigen::Vector3d(0.25 * g(rng), -0.45, -0.9);
    comb -= comb.dot(r.n) * r.n;
    if (comb.norm() < 1e-3) comb = Eigen::Vector3d(0, -1, 0) - r.n.y() * r.n;
    Eigen::Vector3d d = (0.3 * r.n + comb.normalized()).normalized();
    std::vector<Eigen::Vector3d> backbone{r.p};
    Eigen::Vector3d p = r.p;
    double droop = o.droop_per_m * (0.8 + 0.4 * u(rng));
    for (int i = 0; i < steps; ++i) {
      d = (d + droop * o.step_m * Eigen::Vector3d(0, -1, 0)).normalized();
      p += o.step_m * d;
      if (PushOutOfHead(head, margin + 0.004 * u(rng), &p)) {
        Eigen::Vector3d n = EllipsoidNormal(head, p);
        d = (d - std::min(0.0, d.dot(n)) * n).normalized();
      }
      backbone.push_back(p);
    }
    Strand s;
    // Neighbouring strands wave and curl together, as real locks do: the phase is a smooth field
    // over the scalp plus a little jitter.
    double phase = 2 * M_PI * (r.p.y() / 0.05 + r.p.x() / 0.07) + 0.6 * g(rng);
    double amp = o.curl_radius_m * (0.8 + 0.4 * u(rng));
    for (size_t i = 0; i < backbone.size(); ++i) {
      Eigen::Vector3d q = backbone[i];
      if (o.style != HairStyle::kStraight && i > 0) {
        Eigen::Vector3d t = (backbone[std::min(i + 1, backbone.size() - 1)] - backbone[i - 1]).normalized();
        Eigen::Vector3d n, b;
        Perpendiculars(t, r.n, &n, &b);
        double arc = double(i) * o.step_m;
        double ramp = std::min(1.0, arc / 0.02);  // roots stay on the scalp
        double ph = phase + 2 * M_PI * arc / o.curl_period_m;
        if (o.style == HairStyle::kWavy)
          q += ramp * amp * std::sin(ph) * n;
        else
          q += ramp * amp * (std::cos(ph) * n + std::sin(ph) * b);
        PushOutOfHead(head, margin, &q);
      }
      s.points.push_back({float(q.x()), float(q.y()), float(q.z())});
    }
    model.strands.push_back(std::move(s));
  }
  return model;
}

namespace {

// Algebraic least-squares sphere: |p|^2 = 2 c.p + (r^2 - |c|^2).
bool FitSphere(const std::vector<Eigen::Vector3d>& pts, Eigen::Vector3d* c, double* r) {
  if (pts.size() < 4) return false;
  Eigen::MatrixXd a(pts.size(), 4);
  Eigen::VectorXd b(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    a.row(i) << 2 * pts[i].x(), 2 * pts[i].y(), 2 * pts[i].z(), 1.0;
    b(i) = pts[i].squaredNorm();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  if (svd.singularValues()(3) < 1e-9 * svd.singularValues()(0)) return false;
  Eigen::Vector4d x = svd.solve(b);
  *c = x.head<3>();
  double r2 = x(3) + c->squaredNorm();
  if (r2 <= 0) return false;
  *r = std::sqrt(r2);
  return true;
}

}  // namespace

Status PlaceHairOptions::Validate() const {
  if (!(scale_to_m > 0 && scale_to_m <= 1))
    return InvalidArgument("hair scale_to_m must be in (0, 1] metres per file unit, got " + std::to_string(scale_to_m));
  if (!(fibre_radius_m > 0 && fibre_radius_m <= wisp_radius_m && wisp_radius_m <= 0.01))
    return InvalidArgument("hair radii must satisfy 0 < fibre_radius_m <= wisp_radius_m <= 0.01 m, got " + std::to_string(fibre_radius_m) + " and " +
                           std::to_string(wisp_radius_m));
  if (!(color.minCoeff() >= 0 && color.maxCoeff() <= 1)) return InvalidArgument("hair colour channels must be 0..1");
  return Status::Ok();
}

Result<HairModel> PlaceHair(const Head& head, std::vector<Strand> strands, const PlaceHairOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (strands.empty()) return InvalidArgument("hair: the strand file holds no strands");
  HairModel model;
  model.fibre_radius_m = o.fibre_radius_m;
  model.wisp_radius_m = o.wisp_radius_m;
  model.color = o.color;
  for (auto& s : strands)
    for (auto& p : s.points)
      for (float& c : p) c *= float(o.scale_to_m);
  RigidTransform rig_from_file;
  double scale = 1.0;
  Eigen::Vector3d file_centre = Eigen::Vector3d::Zero();
  if (o.rig_from_file) {
    rig_from_file = *o.rig_from_file;
  } else {
    std::vector<Eigen::Vector3d> roots;
    for (const auto& s : strands)
      if (!s.points.empty()) roots.emplace_back(s.points[0][0], s.points[0][1], s.points[0][2]);
    double radius = 0;
    if (!FitSphere(roots, &file_centre, &radius) || radius > 1.0) {
      // Too few or coplanar roots: use their centroid, one head radius below the topmost root.
      file_centre.setZero();
      for (const auto& r : roots) file_centre += r;
      file_centre /= double(roots.size());
      radius = head.semi_axes_m.mean();
    }
    scale = head.semi_axes_m.mean() / radius;
    rig_from_file = RigidTransform(Eigen::Matrix3d::Identity(), head.centre_m);
  }
  for (auto& s : strands) {
    std::vector<Eigen::Vector3d> pts;
    for (const auto& p : s.points) pts.push_back(rig_from_file * (scale * (Eigen::Vector3d(p[0], p[1], p[2]) - file_centre)));
    if (pts.empty()) continue;
    if (!o.rig_from_file) {
      // Snap the root onto the scalp along the head normal, carrying the strand with it.
      Eigen::Vector3d q = (pts[0] - head.centre_m).cwiseQuotient(head.semi_axes_m);
      Eigen::Vector3d on_scalp = head.centre_m + (q.normalized()).cwiseProduct(head.semi_axes_m);
      Eigen::Vector3d shift = on_scalp - pts[0];
      for (auto& p : pts) {
        p += shift;
        PushOutOfHead(head, 0.002, &p);
      }
    }
    Strand out;
    for (const auto& p : pts) out.points.push_back({float(p.x()), float(p.y()), float(p.z())});
    model.strands.push_back(std::move(out));
  }
  return model;
}

}  // namespace hair::sim
