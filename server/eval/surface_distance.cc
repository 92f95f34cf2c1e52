#include "server/eval/surface_distance.h"

#include "common/core/clock.h"
#include "common/core/stopwatch.h"
#include "common/geometry/nearest_points.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace hair::eval {

Status SurfaceDistanceOptions::Validate() const {
  if (triangle_candidates < 1 || triangle_candidates > 256) return InvalidArgument("triangle_candidates must be 1..256");
  if (strand_step_m <= 0 || strand_step_m > 0.01) return InvalidArgument("strand_step_m must be in (0, 10 mm]");
  if (outlier_m <= 0) return InvalidArgument("outlier_m must be positive");
  return Status::Ok();
}

std::string SurfaceDistanceSummary::BriefReport() const {
  char buf[200];
  std::snprintf(buf, sizeof(buf), "%zu points: mean %.2f mm, RMS %.2f mm, median %.2f mm, p95 %.2f mm, max %.1f mm, %zu beyond the outlier distance",
                points, mean_mm, rms_mm, p50_mm, p95_mm, max_mm, outliers);
  return converged() ? std::string(buf) : std::string(buf) + "; " + StageSummary::BriefReport();
}

double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  // Closest point on a triangle by Voronoi regions (Ericson, Real-Time Collision Detection §5.1.5).
  Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  Eigen::Vector3d bp = p - b;
  double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  Eigen::Vector3d cp = p - c;
  double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  double denom = 1 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

Result<SurfaceDistanceResult> DistanceToSurface(const SurfaceDistanceOptions& o, const PointCloud& cloud, const TrueSurface& s) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch watch;
  if (cloud.points.empty()) return InvalidArgument("surface distance: the cloud is empty");
  if (s.mesh.triangles.empty() && s.strands.empty()) return InvalidArgument("surface distance: the true surface is empty");
  SurfaceDistanceResult r;
  r.distance_m.assign(cloud.size(), std::numeric_limits<float>::infinity());

  // Candidates come from a kd-tree over samples spread on every triangle and segment (at most
  // sample_spacing apart), each tagged with its primitive; distances are then exact.
  const double spacing = 0.01;
  if (!s.mesh.triangles.empty()) {
    std::vector<Eigen::Vector3f> samples;
    std::vector<int> owner;
    for (size_t t = 0; t < s.mesh.triangles.size(); ++t) {
      const auto& tr = s.mesh.triangles[t];
      Eigen::Vector3f a = s.mesh.vertices[tr[0]], b = s.mesh.vertices[tr[1]], c = s.mesh.vertices[tr[2]];
      double edge = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      int n = std::max(1, int(std::ceil(edge / spacing)));
      for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j) {
          // Barycentric grid; for n == 1 only the centroid.
          Eigen::Vector3f q = n == 1 ? Eigen::Vector3f((a + b + c) / 3.f) : Eigen::Vector3f(a + (b - a) * (float(i) / n) + (c - a) * (float(j) / n));
          samples.push_back(q);
          owner.push_back(int(t));
          if (n == 1) break;
        }
    }
    const NearestPoints tree(samples);
    std::vector<uint32_t> idx;
    for (size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3f& p = cloud.points[i];
      tree.KNearest(p, size_t(o.triangle_candidates), &idx);
      double best = std::numeric_limits<double>::infinity();
      for (uint32_t j : idx) {
        const auto& t = s.mesh.triangles[size_t(owner[size_t(j)])];
        best = std::min(best, PointTriangleDistance(p.cast<double>(), s.mesh.vertices[t[0]].cast<double>(), s.mesh.vertices[t[1]].cast<double>(),
                                                    s.mesh.vertices[t[2]].cast<double>()));
      }
      r.distance_m[i] = float(best);
    }
  }
  if (!s.strands.empty()) {
    std::vector<Eigen::Vector3f> dense;
    std::vector<std::pair<Eigen::Vector3f, Eigen::Vector3f>> segments;
    std::vector<int> owner;
    for (const Strand& st : s.strands) {
      for (size_t k = 0; k + 1 < st.points.size(); ++k) {
        Eigen::Vector3f a(st.points[k].data()), b(st.points[k + 1].data());
        segments.emplace_back(a, b);
        int n = std::max(1, int(std::ceil((b - a).norm() / o.strand_step_m)));
        for (int j = 0; j <= n; ++j) {
          Eigen::Vector3f q = a + (b - a) * (float(j) / n);
          dense.push_back(q);
          owner.push_back(int(segments.size() - 1));
        }
      }
    }
    if (!dense.empty()) {
      const NearestPoints tree(dense);
      std::vector<uint32_t> idx;
      for (size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3d p = cloud.points[i].cast<double>();
        tree.KNearest(cloud.points[i], 4, &idx);
        double best = std::numeric_limits<double>::infinity();
        for (uint32_t j : idx) {
          const auto& [a, b] = segments[size_t(owner[size_t(j)])];
          Eigen::Vector3d ad = a.cast<double>(), ab = (b - a).cast<double>();
          double t = ab.squaredNorm() > 0 ? std::clamp((p - ad).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
          best = std::min(best, (p - (ad + t * ab)).norm());
        }
        r.distance_m[i] = std::min(r.distance_m[i], float(std::max(0.0, best - s.fibre_radius_m)));
      }
    }
  }
  std::vector<float> sorted = r.distance_m;
  std::sort(sorted.begin(), sorted.end());
  double sum = 0, sum2 = 0;
  for (float d : sorted) {
    sum += d;
    sum2 += double(d) * d;
    if (d > o.outlier_m) ++r.summary.outliers;
  }
  const size_t n = sorted.size();
  r.summary.points = n;
  r.summary.mean_mm = 1e3 * sum / n;
  r.summary.rms_mm = 1e3 * std::sqrt(sum2 / n);
  r.summary.p50_mm = 1e3 * sorted[n / 2];
  r.summary.p95_mm = 1e3 * sorted[std::min(n - 1, size_t(0.95 * n))];
  r.summary.max_mm = 1e3 * sorted.back();
  r.summary.termination = Termination::kConverged;
  r.summary.message = "measured " + std::to_string(r.summary.points) + " points";
  r.summary.time_s = watch.ElapsedS();
  return r;
}

}  // namespace hair::eval
