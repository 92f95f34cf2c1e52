#include "server/hair/skull.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>

#include "common/core/stopwatch.h"

namespace hair::strands {

namespace {

constexpr double kDeg = M_PI / 180.0;

// Current skull model: centre, semi-axes (equal for the sphere) and the hair-layer thickness.
struct Model {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d axes = Eigen::Vector3d::Zero();
  double offset = 0;
  // Signed distance along the ray from the centre to the model's surface (inflated by the offset
  // for hair points).
  double Distance(const Eigen::Vector3d& p, bool hair) const {
    const Eigen::Vector3d d = p - centre;
    const double n = d.norm(), q = d.cwiseQuotient(axes).norm();
    return (q > 0 ? n - n / q : -axes.minCoeff()) - (hair ? offset : 0.0);
  }
};

// The same distance for Ceres with kAxes free semi-axes: 1 = a sphere; 2 = x, and y shared with z;
// 3 = all three.
template <int kAxes>
struct SkullCost {
  SkullCost(const Eigen::Vector3d& p, bool hair) : p_(p), hair_(hair) {}
  template <typename T>
  bool operator()(const T* c, const T* a, const T* t, T* r) const {
    const T dx = T(p_.x()) - c[0], dy = T(p_.y()) - c[1], dz = T(p_.z()) - c[2];
    const T ax = a[0], ay = kAxes == 1 ? a[0] : a[1], az = kAxes == 1 ? a[0] : (kAxes == 2 ? a[1] : a[2]);
    const T n = ceres::sqrt(dx * dx + dy * dy + dz * dz + T(1e-18));
    const T q = ceres::sqrt((dx / ax) * (dx / ax) + (dy / ay) * (dy / ay) + (dz / az) * (dz / az) + T(1e-18));
    r[0] = n - n / q - (hair_ ? t[0] : T(0));
    return true;
  }
  Eigen::Vector3d p_;
  bool hair_;
};

double Percentile(std::vector<double> v, double f) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, size_t(f * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

double Elevation(const Eigen::Vector3d& d) { return std::asin(std::clamp(d.y() / std::max(d.norm(), 1e-12), -1.0, 1.0)); }

// The hair's inner envelope seen from the model's centre: per direction bin above the minimum
// elevation, the point at the percentile of distance, when it lies within the gate.
std::vector<Eigen::Vector3d> InnerEnvelope(const SkullOptions& o, const Model& m, const Eigen::Vector3d& view,
                                           const std::vector<Eigen::Vector3f>& hair, double gate) {
  const double bin = o.envelope_bin_deg * kDeg;
  const int rows = std::max(1, int(std::ceil(M_PI / bin)));
  std::map<std::pair<int, int>, std::vector<std::pair<double, int>>> bins;
  for (size_t i = 0; i < hair.size(); ++i) {
    const Eigen::Vector3d d = hair[i].cast<double>() - view;
    const double el = Elevation(d);
    if (el < o.envelope_min_elevation_deg * kDeg) continue;
    const int row = std::clamp(int((el + M_PI / 2) / bin), 0, rows - 1);
    const double row_el = -M_PI / 2 + (row + 0.5) * bin;
    const int cols = std::max(1, int(std::round(2 * M_PI * std::cos(row_el) / bin)));
    const double az = std::atan2(d.z(), d.x()) + M_PI;
    const int col = std::clamp(int(az / (2 * M_PI) * cols), 0, cols - 1);
    bins[{row, col}].push_back({d.norm(), int(i)});
  }
  std::vector<Eigen::Vector3d> out;
  for (auto& [key, v] : bins) {
    const size_t k = std::min(v.size() - 1, size_t(o.envelope_percentile * double(v.size() - 1) + 0.5));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    const Eigen::Vector3d p = hair[size_t(v[k].second)].cast<double>();
    if (std::abs(m.Distance(p, true)) <= gate) out.push_back(p);
  }
  return out;
}

std::vector<Eigen::Vector3d> BareSurface(const SkullOptions& o, const Model& m, const Eigen::Vector3d& view,
                                         const std::vector<Eigen::Vector3f>& surface, double gate) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& pf : surface) {
    const Eigen::Vector3d p = pf.cast<double>();
    if (Elevation(p - view) < o.surface_min_elevation_deg * kDeg) continue;
    if (std::abs(m.Distance(p, false)) <= gate) out.push_back(p);
  }
  return out;
}

// One robust least-squares fit of the model to envelope and bare-surface points.
template <int kAxes>
Model Fit(const SkullOptions& o, const Model& start, const std::vector<Eigen::Vector3d>& envelope, const std::vector<Eigen::Vector3d>& bare) {
  double c[3] = {start.centre.x(), start.centre.y(), start.centre.z()};
  double a[3] = {start.axes.x(), start.axes.y(), start.axes.z()};
  if (kAxes == 1) a[0] = start.axes.mean();
  if (kAxes == 2) a[1] = 0.5 * (start.axes.y() + start.axes.z());
  double t[1] = {start.offset};
  ceres::Problem problem;
  auto add = [&](const Eigen::Vector3d& p, bool hair) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SkullCost<kAxes>, 1, 3, kAxes, 1>(new SkullCost<kAxes>(p, hair)),
                             new ceres::CauchyLoss(o.loss_scale_m), c, a, t);
  };
  for (const auto& p : envelope) add(p, true);
  for (const auto& p : bare) add(p, false);
  const bool offset = o.fit_hair_offset && !bare.empty() && !envelope.empty();
  if (!offset) {
    t[0] = 0;
    problem.SetParameterBlockConstant(t);
  } else {
    problem.SetParameterLowerBound(t, 0, 0.0);
    problem.SetParameterUpperBound(t, 0, 0.1);
  }
  for (int i = 0; i < kAxes; ++i) {
    problem.SetParameterLowerBound(a, i, 0.5 * o.min_radius_m);
    problem.SetParameterUpperBound(a, i, 2 * o.max_radius_m);
  }
  ceres::Solver::Options so;
  so.max_num_iterations = 50;
  so.linear_solver_type = ceres::DENSE_QR;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  Model m;
  m.centre = Eigen::Vector3d(c[0], c[1], c[2]);
  m.axes = kAxes == 1 ? Eigen::Vector3d::Constant(a[0]) : (kAxes == 2 ? Eigen::Vector3d(a[0], a[1], a[1]) : Eigen::Vector3d(a[0], a[1], a[2]));
  m.offset = t[0];
  return m;
}

void Score(const SkullOptions& o, const Model& m, const std::vector<Eigen::Vector3d>& envelope, const std::vector<Eigen::Vector3d>& bare,
           size_t* inliers, double* rms) {
  double ss = 0;
  *inliers = 0;
  auto add = [&](const Eigen::Vector3d& p, bool hair) {
    const double d = m.Distance(p, hair);
    if (std::abs(d) > o.inlier_distance_m) return;
    ++*inliers;
    ss += d * d;
  };
  for (const auto& p : envelope) add(p, true);
  for (const auto& p : bare) add(p, false);
  *rms = *inliers ? std::sqrt(ss / double(*inliers)) : 0;
}

// Rounds of selection and fitting. Directions are taken from `view` when given (the ellipsoid
// keeps the sphere's, so that its centre sliding down cannot let the hanging hair in), else from
// the model's own centre.
template <int kAxes>
Model Refine(const SkullOptions& o, Model m, const std::vector<Eigen::Vector3f>& hair, const std::vector<Eigen::Vector3f>& surface,
             const std::optional<Eigen::Vector3d>& view, std::vector<Eigen::Vector3d>* envelope, std::vector<Eigen::Vector3d>* bare) {
  for (int round = 0; round < o.rounds; ++round) {
    const double gate = round == 0 && kAxes == 1 ? 2 * o.gate_m : o.gate_m;  // the cap's first guess is rough
    *envelope = InnerEnvelope(o, m, view ? *view : m.centre, hair, gate);
    *bare = BareSurface(o, m, view ? *view : m.centre, surface, gate);
    if (int(envelope->size() + bare->size()) < o.min_points) break;
    m = Fit<kAxes>(o, m, *envelope, *bare);
  }
  return m;
}

}  // namespace

Status SkullOptions::Validate() const {
  if (!(top_band_m > 0)) return InvalidArgument("SkullOptions.top_band_m must be > 0");
  if (!(cap_height_m > 0)) return InvalidArgument("SkullOptions.cap_height_m must be > 0");
  if (!(envelope_bin_deg >= 1 && envelope_bin_deg <= 30)) return InvalidArgument("SkullOptions.envelope_bin_deg: expected 1..30");
  if (!(envelope_percentile >= 0 && envelope_percentile <= 1)) return InvalidArgument("SkullOptions.envelope_percentile: expected 0..1");
  if (!(envelope_min_elevation_deg >= -90 && envelope_min_elevation_deg <= 90))
    return InvalidArgument("SkullOptions.envelope_min_elevation_deg: expected -90..90");
  if (!(surface_min_elevation_deg >= -90 && surface_min_elevation_deg <= 90))
    return InvalidArgument("SkullOptions.surface_min_elevation_deg: expected -90..90");
  if (!(gate_m > 0) || !(loss_scale_m > 0) || !(inlier_distance_m > 0))
    return InvalidArgument("SkullOptions: gate_m, loss_scale_m and inlier_distance_m must be > 0");
  if (rounds < 1 || rounds > 20) return InvalidArgument("SkullOptions.rounds " + std::to_string(rounds) + ": expected 1..20");
  if (!(min_radius_m > 0 && min_radius_m < max_radius_m)) return InvalidArgument("SkullOptions: expected 0 < min_radius_m < max_radius_m");
  if (min_points < 4) return InvalidArgument("SkullOptions.min_points must be >= 4");
  return Status::Ok();
}

std::string SkullSummary::BriefReport() const {
  std::ostringstream s;
  s << StageSummary::BriefReport() << ": " << hair_points << " hair and " << surface_points << " bare-surface points, " << envelope_points
    << " envelope + " << surface_points_used << " surface points used, sphere " << sphere_inliers << " inliers (rms " << sphere_rms_m * 1e3
    << " mm, hair layer " << hair_offset_m * 1e3 << " mm)";
  if (ellipsoid_fitted) s << ", ellipsoid " << ellipsoid_inliers << " inliers (rms " << ellipsoid_rms_m * 1e3 << " mm)";
  return s.str();
}

Result<SkullResult> EstimateSkull(const SkullOptions& o, const std::vector<Eigen::Vector3f>& hair, const std::vector<Eigen::Vector3f>& surface) {
  Stopwatch watch;
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (hair.empty()) return InvalidArgument("EstimateSkull: no hair points (expected the hair points of the views, rig frame)");
  SkullResult r;
  SkullSummary& s = r.summary;
  s.hair_points = hair.size();
  s.surface_points = surface.size();

  // (4.1)-(4.4) on the whole hair cloud.
  double zmin = 1e30, zmax = -1e30, ymax = -1e30;
  for (const auto& p : hair) {
    zmin = std::min<double>(zmin, p.z());
    zmax = std::max<double>(zmax, p.z());
    ymax = std::max<double>(ymax, p.y());
  }
  Eigen::Vector2d avg = Eigen::Vector2d::Zero();
  for (const auto& p : hair)
    if (p.y() > ymax - o.top_band_m) {
      avg += Eigen::Vector2d(p.x(), p.y());
      ++s.top_points;
    }
  avg /= double(s.top_points);
  r.thesis.radius_m = (zmax - zmin) / 2;                                                         // (4.2)
  r.thesis.centre_m = Eigen::Vector3d(avg.x(), avg.y() - r.thesis.radius_m, (zmax + zmin) / 2);  // (4.3), (4.4), (4.1)

  // The robust fit starts from the cap's extents: a sphere as wide as the cap, under its top.
  std::vector<double> xs, ys, zs;
  for (const auto& p : hair) ys.push_back(p.y());
  const double top = Percentile(ys, 0.995);
  ys.clear();
  for (const auto& p : hair)
    if (p.y() > top - o.cap_height_m) {
      xs.push_back(p.x());
      zs.push_back(p.z());
    }
  Model m;
  if (xs.size() >= 4) {
    const double x0 = Percentile(xs, 0.01), x1 = Percentile(xs, 0.99), z0 = Percentile(zs, 0.01), z1 = Percentile(zs, 0.99);
    const double r0 = std::clamp(0.5 * std::max(x1 - x0, z1 - z0), o.min_radius_m, o.max_radius_m);
    m.centre = Eigen::Vector3d(0.5 * (x0 + x1), top - r0, 0.5 * (z0 + z1));
    m.axes = Eigen::Vector3d::Constant(r0);
  } else {
    m.centre = r.thesis.centre_m;
    m.axes = Eigen::Vector3d::Constant(std::clamp(r.thesis.radius_m, o.min_radius_m, o.max_radius_m));
  }
  std::vector<Eigen::Vector3d> envelope, bare;
  const Model sphere = Refine<1>(o, m, hair, surface, std::nullopt, &envelope, &bare);
  s.envelope_points = envelope.size();
  s.surface_points_used = bare.size();
  Score(o, sphere, envelope, bare, &s.sphere_inliers, &s.sphere_rms_m);
  r.robust.centre_m = sphere.centre;
  r.robust.radius_m = sphere.axes.x();
  s.hair_offset_m = sphere.offset;
  if (int(envelope.size() + bare.size()) < o.min_points) {
    s.termination = Termination::kFailed;
    s.message = "too few envelope and bare-surface points for the robust fit (" + std::to_string(envelope.size() + bare.size()) + ", need " +
                std::to_string(o.min_points) + "); the thesis's sphere stands";
    r.robust = r.thesis;
    s.time_s = watch.ElapsedS();
    return r;
  }
  if (r.robust.radius_m < o.min_radius_m || r.robust.radius_m > o.max_radius_m) {
    s.termination = Termination::kFailed;
    s.message = "the robust sphere's radius " + std::to_string(r.robust.radius_m * 1e3) + " mm is out of range; the thesis's sphere stands";
    r.robust = r.thesis;
    s.time_s = watch.ElapsedS();
    return r;
  }
  if (o.fit_ellipsoid) {
    std::vector<Eigen::Vector3d> env_e, bare_e;
    const std::optional<Eigen::Vector3d> view = o.ellipsoid_own_directions ? std::nullopt : std::optional<Eigen::Vector3d>(sphere.centre);
    const Model e =
        o.ellipsoid_tie_yz ? Refine<2>(o, sphere, hair, surface, view, &env_e, &bare_e) : Refine<3>(o, sphere, hair, surface, view, &env_e, &bare_e);
    if ((e.axes.array() >= o.min_radius_m).all() && (e.axes.array() <= o.max_radius_m).all()) {
      r.ellipsoid = Ellipsoid{e.centre, e.axes};
      s.ellipsoid_fitted = true;
      Score(o, e, env_e, bare_e, &s.ellipsoid_inliers, &s.ellipsoid_rms_m);
    }
  }
  s.termination = Termination::kConverged;
  s.message = s.ellipsoid_fitted || !o.fit_ellipsoid ? "skull fitted" : "sphere fitted; the ellipsoid's axes left the radius range";
  s.time_s = watch.ElapsedS();
  return r;
}

}  // namespace hair::strands
