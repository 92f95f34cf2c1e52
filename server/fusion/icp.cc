#include "server/fusion/icp.h"

#include "server/fusion/pcl_convert.h"

#include "common/core/clock.h"
#include "common/core/stopwatch.h"
#include "common/core/units.h"
#include "common/geometry/nearest_points.h"

#include <pcl/features/normal_3d.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <sstream>

namespace hair::fusion {
namespace {

// [v]x, the matrix of the cross product v x .
Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

}  // namespace

Status IcpOptions::Validate() const {
  if (!(max_correspondence_m > 0)) return InvalidArgument("ICP max_correspondence_m must be > 0, got " + std::to_string(max_correspondence_m));
  if (!(initial_correspondence_m >= max_correspondence_m))
    return InvalidArgument("ICP initial_correspondence_m (" + std::to_string(initial_correspondence_m) + ") must be >= max_correspondence_m (" +
                           std::to_string(max_correspondence_m) + ")");
  if (!(correspondence_decay > 0 && correspondence_decay <= 1)) return InvalidArgument("ICP correspondence_decay must be in (0, 1]");
  if (!(source_voxel_m >= 0)) return InvalidArgument("ICP source_voxel_m must be >= 0");
  if (!(max_normal_angle_deg >= 0 && max_normal_angle_deg <= 90)) return InvalidArgument("ICP max_normal_angle_deg must be 0..90");
  if (!(min_rotation_step_deg >= 0) || !(min_translation_step_m >= 0)) return InvalidArgument("ICP step thresholds must be >= 0");
  if (max_iterations < 1) return InvalidArgument("ICP max_iterations must be >= 1, got " + std::to_string(max_iterations));
  if (!(min_robust_scale_m > 0)) return InvalidArgument("ICP min_robust_scale_m must be > 0");
  if (!(min_eigen_ratio >= 0 && min_eigen_ratio < 1)) return InvalidArgument("ICP min_eigen_ratio must be in [0, 1)");
  if (min_correspondences < 6) return InvalidArgument("ICP min_correspondences must be >= 6, got " + std::to_string(min_correspondences));
  return Status::Ok();
}

std::string IcpSummary::BriefReport() const {
  std::ostringstream o;
  o << "ICP " << TerminationName(termination) << " after " << iterations << " iterations: " << correspondences << " of " << source_points_used
    << " source points paired, " << degenerate_directions << " directions left open, RMSE " << rmse_m * 1e3 << " mm, " << time_s << " s";
  if (termination == Termination::kFailed) o << " (" << message << ")";
  return o.str();
}

double TukeyCut(std::vector<double>& abs_residuals, double min_scale_m) {
  if (abs_residuals.empty()) return min_scale_m;
  const size_t mid = abs_residuals.size() / 2;
  std::nth_element(abs_residuals.begin(), abs_residuals.begin() + long(mid), abs_residuals.end());
  return std::max(min_scale_m, 4.685 * 1.4826 * abs_residuals[mid]);
}

Result<IcpResult> AlignPointToPlane(const IcpOptions& options, const PointCloud& source, const PointCloud& target,
                                    const RigidTransform& initial_target_from_source) {
  HAIR_RETURN_IF_ERROR(options.Validate());
  if (source.size() == 0) return InvalidArgument("ICP: the source cloud is empty");
  if (target.size() == 0) return InvalidArgument("ICP: the target cloud is empty");
  if (target.normals.size() != target.size())
    return InvalidArgument("ICP: point-to-plane needs target normals, the target has " + std::to_string(target.normals.size()) + " for " +
                           std::to_string(target.size()) + " points");
  const Stopwatch watch;
  const NearestPoints tree(target.points);
  // The source points ICP matches: one per voxel, the point nearest its centre.
  const PointCloud src = ThinCloud(source, options.source_voxel_m);
  const bool gate_normals = src.normals.size() == src.size();
  const double min_cos = std::cos(DegToRad(options.max_normal_angle_deg));
  const bool symmetric = options.symmetric && gate_normals;

  uint32_t nearest = 0;
  float dist2 = 0;
  // The source's centre and size: steps turn about the centre, and rotation is measured in
  // metres at that size, so that the step's six directions compare.
  Eigen::Vector3d centre_src = Eigen::Vector3d::Zero();
  for (const auto& sp : src.points) centre_src += sp.cast<double>();
  centre_src /= double(std::max<size_t>(1, src.size()));
  double size_m = 0;
  for (const auto& sp : src.points) size_m += (sp.cast<double>() - centre_src).squaredNorm();
  size_m = std::max(1e-3, std::sqrt(size_m / double(std::max<size_t>(1, src.size()))));
  Eigen::Matrix<double, 6, 1> scale;
  scale << size_m, size_m, size_m, 1, 1, 1;
  struct Row {
    double res = 0;
    Eigen::Matrix<double, 6, 1> j;
  };
  std::vector<Row> rows;
  std::vector<double> abs_res;
  // Directions held still for the whole run, as twists about the target origin [w * size, v]
  // (columns, orthonormal): empty on the first run.
  Eigen::Matrix<double, 6, Eigen::Dynamic> locked(6, 0);
  // The weak directions of the last iteration, in the same convention.
  Eigen::Matrix<double, 6, Eigen::Dynamic> weak(6, 0);
  IcpResult result;
  auto run = [&]() {
    result = IcpResult();
    IcpSummary& s = result.summary;
    s.source_points_used = int(src.size());
    Eigen::Matrix3d r = initial_target_from_source.R();
    Eigen::Vector3d t = initial_target_from_source.translation;
    double d = options.initial_correspondence_m;
    for (int it = 1; it <= options.max_iterations; ++it) {
      double sum_r2 = 0;
      const Eigen::Matrix3f rf = r.cast<float>();
      const Eigen::Vector3f tf = t.cast<float>();
      const Eigen::Vector3d c = r * centre_src + t;
      rows.clear();
      for (size_t i = 0; i < src.size(); ++i) {
        const Eigen::Vector3f p = rf * src.points[i] + tf;
        if (!tree.Nearest(p, &nearest, &dist2) || dist2 > d * d) continue;
        const Eigen::Vector3f& nq = target.normals[nearest];
        if (gate_normals && (rf * src.normals[i]).dot(nq) < min_cos) continue;  // both face their cameras, so the same side
        const Eigen::Vector3d pd = p.cast<double>();
        Eigen::Vector3d nd = nq.cast<double>();
        if (symmetric) {
          const Eigen::Vector3d ns = (rf * src.normals[i]).cast<double>() + nd;
          if (ns.norm() > 1e-6) nd = ns.normalized();
        }
        Row row;
        row.res = (pd - target.points[nearest].cast<double>()).dot(nd);
        row.j << (pd - c).cross(nd) / size_m, nd;  // d res / d [rotation about c (scaled to metres), translation]
        rows.push_back(row);
        sum_r2 += row.res * row.res;
      }
      const int n = int(rows.size());
      // Tukey's biweight at 4.685 robust sigmas (the median absolute residual): pairs of surfaces
      // that do not overlap fall away by themselves, whatever the search distance.
      Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      if (n > 0) {
        abs_res.resize(size_t(n));
        for (int k = 0; k < n; ++k) abs_res[size_t(k)] = std::abs(rows[size_t(k)].res);
        const double cut = TukeyCut(abs_res, options.min_robust_scale_m);
        for (const Row& row : rows) {
          const double u = row.res / cut;
          if (std::abs(u) >= 1) continue;
          const double w = (1 - u * u) * (1 - u * u);
          h.selfadjointView<Eigen::Upper>().rankUpdate(row.j, w);
          g += w * row.res * row.j;
        }
      }
      s.iterations = it;
      s.correspondences = n;
      if (n < options.min_correspondences) {
        s.termination = Termination::kFailed;
        s.message = "only " + std::to_string(n) + " point pairs within " + std::to_string(d * 1e3) + " mm, at least " +
                    std::to_string(options.min_correspondences) + " needed";
        break;
      }
      h = h.selfadjointView<Eigen::Upper>();
      s.rmse_m = std::sqrt(sum_r2 / n);
      // The information about the target's origin (the pose graph's convention): J_origin = M J_c
      // with M = [I [c]x; 0 I], after undoing the scale.
      {
        Eigen::Matrix<double, 6, 6> m = Eigen::Matrix<double, 6, 6>::Identity();
        m.block<3, 3>(0, 3) = Skew(c);
        const Eigen::Matrix<double, 6, 6> unscale = scale.asDiagonal();  // J_c = diag(size, size, size, 1, 1, 1) J_scaled
        const Eigen::Matrix<double, 6, 6> hc = unscale * h * unscale;
        result.information = m * hc * m.transpose() / std::max(s.rmse_m * s.rmse_m, 1e-12);
      }
      // A step only along the directions the surfaces pin down: a head is nearly a surface of
      // revolution, and a direction it leaves open would otherwise take a step of pure noise.
      // A twist about c [w * size, v] is the twist about the origin [w * size, v - w x c].
      Eigen::Matrix<double, 6, 6> origin_from_c = Eigen::Matrix<double, 6, 6>::Identity();
      origin_from_c.block<3, 3>(3, 0) = Skew(c) / size_m;
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(h);
      const Eigen::Matrix<double, 6, 1> lambda = es.eigenvalues();
      weak.resize(6, 0);
      for (int k = 0; k < 6; ++k)
        if (lambda(k) <= options.min_eigen_ratio * lambda(5)) {
          weak.conservativeResize(6, weak.cols() + 1);
          weak.col(weak.cols() - 1) = origin_from_c * es.eigenvectors().col(k);
        }
      s.degenerate_directions = int(std::max(weak.cols(), locked.cols()));
      Eigen::Matrix<double, 6, 1> xs = Eigen::Matrix<double, 6, 1>::Zero();
      if (locked.cols() == 0) {
        for (int k = 0; k < 6; ++k) {
          if (lambda(k) <= options.min_eigen_ratio * lambda(5)) continue;
          xs -= es.eigenvectors().col(k) * (es.eigenvectors().col(k).dot(g) / lambda(k));
        }
      } else {
        // The step within the free directions only: B spans the twists about c whose origin
        // twists are orthogonal to the locked ones.
        const Eigen::Matrix<double, 6, 6> c_from_origin = origin_from_c.inverse();
        const Eigen::Matrix<double, 6, 6> free_origin = Eigen::Matrix<double, 6, 6>::Identity() - locked * locked.transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> fs(free_origin);
        const Eigen::Matrix<double, 6, Eigen::Dynamic> b = c_from_origin * fs.eigenvectors().rightCols(6 - locked.cols());
        const Eigen::MatrixXd hb = b.transpose() * h * b;
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> bs(hb);
        const Eigen::VectorXd gb = b.transpose() * g;
        Eigen::VectorXd yb = Eigen::VectorXd::Zero(gb.size());
        for (Eigen::Index k = 0; k < gb.size(); ++k) {
          if (bs.eigenvalues()(k) <= options.min_eigen_ratio * lambda(5)) continue;
          yb -= bs.eigenvectors().col(k) * (bs.eigenvectors().col(k).dot(gb) / bs.eigenvalues()(k));
        }
        xs = b * yb;
      }
      const Eigen::Vector3d w = xs.head<3>() / size_m;
      const Eigen::Vector3d v = xs.tail<3>();
      const double angle = w.norm();
      const Eigen::Matrix3d dr = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
      r = dr * r;
      t = dr * (t - c) + c + v;
      const bool at_final = d <= options.max_correspondence_m;
      if (at_final && RadToDeg(angle) < options.min_rotation_step_deg && v.norm() < options.min_translation_step_m) {
        s.termination = Termination::kConverged;
        s.message = "converged";
        break;
      }
      d = std::max(options.max_correspondence_m, d * options.correspondence_decay);
      if (it == options.max_iterations) {
        s.termination = Termination::kNoConvergence;
        s.message = "reached " + std::to_string(it) + " iterations";
      }
    }
    result.target_from_source = RigidTransform(Eigen::Matrix3d(r), t);
  };
  run();
  // A run drifts along directions that were weak only near its end, while the search distance
  // was wide; so it runs again from the start with the directions its last step found open
  // held still throughout, and those directions stay where the calibration put them.
  if (weak.cols() > 0 && result.summary.termination != Termination::kFailed) {
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(weak);
    locked = qr.householderQ() * Eigen::MatrixXd::Identity(6, weak.cols());
    const int first_iterations = result.summary.iterations;
    run();
    result.summary.iterations += first_iterations;
  }
  result.summary.time_s = watch.ElapsedS();
  return result;
}

struct OverlapScorer::Impl {
  explicit Impl(const PointCloud& target) : points(target.points), tree(points) {}
  std::vector<Eigen::Vector3f> points;
  NearestPoints tree;
};

OverlapScorer::OverlapScorer(const PointCloud& target) : impl_(std::make_unique<Impl>(target)) {}
OverlapScorer::~OverlapScorer() = default;

OverlapScore OverlapScorer::Score(const PointCloud& source, const RigidTransform& target_from_source, double max_correspondence_m) const {
  OverlapScore out;
  if (source.size() == 0 || impl_->points.empty()) return out;
  const Eigen::Matrix3f r = target_from_source.R().cast<float>();
  const Eigen::Vector3f t = target_from_source.translation.cast<float>();
  uint32_t idx = 0;
  float dist2 = 0;
  double sum = 0;
  const double d2 = max_correspondence_m * max_correspondence_m;
  for (const auto& p : source.points) {
    if (impl_->tree.Nearest(r * p + t, &idx, &dist2) && dist2 <= d2) {
      sum += dist2;
      ++out.inliers;
    }
  }
  out.fitness = double(out.inliers) / double(source.size());
  out.rmse_m = out.inliers ? std::sqrt(sum / double(out.inliers)) : 0;
  return out;
}

PointCloud WithNormals(const PointCloud& cloud, int neighbours, const Eigen::Vector3f& viewpoint) {
  PointCloud out = cloud;
  out.normals.assign(cloud.size(), Eigen::Vector3f::Zero());
  if (cloud.size() < 3) return out;
  pcl::NormalEstimation<pcl::PointXYZRGBNormal, pcl::Normal> ne;
  ne.setInputCloud(ToPcl(cloud));
  ne.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZRGBNormal>>());
  ne.setKSearch(std::max(3, std::min(neighbours, int(cloud.size()))));
  ne.setViewPoint(viewpoint.x(), viewpoint.y(), viewpoint.z());
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f n = normals[i].getNormalVector3fMap();
    if (n.allFinite()) out.normals[i] = n;
  }
  return out;
}

PointCloud ThinCloud(const PointCloud& c, double voxel_m) {
  if (voxel_m <= 0 || c.size() == 0) return c;
  pcl::UniformSampling<pcl::PointXYZRGBNormal> sampler;
  sampler.setInputCloud(ToPcl(c));
  sampler.setRadiusSearch(voxel_m);
  pcl::PointCloud<pcl::PointXYZRGBNormal> out;
  sampler.filter(out);
  return FromPcl(out, c.colors.size() == c.size(), c.normals.size() == c.size());
}

OverlapScore EvaluateOverlap(const PointCloud& source, const PointCloud& target, const RigidTransform& target_from_source,
                             double max_correspondence_m) {
  return OverlapScorer(target).Score(source, target_from_source, max_correspondence_m);
}

}  // namespace hair::fusion
