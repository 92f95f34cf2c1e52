#include "server/fusion/global_registration.h"

#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/features/pfh_tools.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <sstream>

#include "common/core/stopwatch.h"
#include "common/geometry/nearest_points.h"
#include "server/fusion/pcl_convert.h"

namespace hair::fusion {
namespace {

using PclPoint = pcl::PointXYZRGBNormal;
using PclCloud = pcl::PointCloud<PclPoint>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

// The median distance from a point to its nearest other point, over up to 500 points spread
// evenly through the cloud: the scan's own spacing, below which a voxel thins nothing.
double MedianSpacing(const PointCloud& c) {
  if (c.size() < 2) return 0;
  const NearestPoints tree(c.points);
  std::vector<uint32_t> idx;
  std::vector<double> d;
  const size_t step = std::max<size_t>(1, c.size() / 500);
  for (size_t i = 0; i < c.size(); i += step) {
    tree.KNearest(c.points[i], 2, &idx);
    if (idx.size() == 2) d.push_back((c.points[idx[1]] - c.points[i]).norm());
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + long(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// The voxel that thins `c` to about `points` points, never below the scan's spacing. A surface's
// count falls with the square of the voxel, so two corrections from a first guess settle it.
double AutoVoxel(const PointCloud& c, int points) {
  const double spacing = MedianSpacing(c);
  if (c.size() <= size_t(points)) return spacing;
  Eigen::Vector3f lo = c.points[0], hi = c.points[0];
  for (const auto& p : c.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  double v = std::max(spacing, double((hi - lo).norm()) / std::sqrt(double(points)));
  for (int k = 0; k < 3; ++k) {
    const size_t n = ThinCloud(c, v).size();
    if (n == 0) break;
    v *= std::sqrt(double(n) / double(points));
  }
  return std::max(spacing, v);
}

struct Described {
  PclCloud::Ptr cloud;
  Features::Ptr features;
};

// The thinned cloud with normals from `normal_radius_m` (turned towards the sensor at the origin)
// and its FPFH features from `feature_radius_m`: PCL's FPFH (its SPFH of each point and their
// weighting), but on one radius search per point at the feature radius, whose nearer part also
// gives the normal, instead of PCL's search for the normals and two more per point for the
// features, each behind its own kd-tree.
Described Describe(const PointCloud& c, double voxel_m, double normal_radius_m, double feature_radius_m) {
  PointCloud thin = ThinCloud(c, voxel_m);
  thin.normals.clear();
  const size_t n = thin.size();
  const NearestPoints tree(thin.points);
  std::vector<std::vector<uint32_t>> near(n);
  const float normal_r2 = float(normal_radius_m * normal_radius_m);
  auto all = ToPcl(thin);
  // Points with too few neighbours for a plane get no normal; FPFH must not see them.
  std::vector<int> kept_index(n, -1);
  auto kept = pcl::make_shared<PclCloud>();
  kept->reserve(n);
  pcl::Indices plane;
  for (size_t i = 0; i < n; ++i) {
    tree.WithinRadius(thin.points[i], float(feature_radius_m), &near[i]);
    plane.clear();
    for (uint32_t j : near[i])
      if ((thin.points[j] - thin.points[i]).squaredNorm() <= normal_r2) plane.push_back(int(j));
    Eigen::Vector4f plane_parameters;
    float curvature = 0;
    if (!pcl::computePointNormal(*all, plane, plane_parameters, curvature) || !plane_parameters.allFinite()) continue;
    PclPoint p = (*all)[i];
    pcl::flipNormalTowardsViewpoint(p, 0.f, 0.f, 0.f, plane_parameters);
    p.getNormalVector3fMap() = plane_parameters.head<3>();
    kept_index[i] = int(kept->size());
    kept->push_back(p);
  }
  Described d;
  d.cloud = kept;
  d.features = pcl::make_shared<Features>();
  d.features->resize(kept->size());
  // The neighbourhoods among the kept points, in kept indices, with their squared distances.
  std::vector<pcl::Indices> hood(kept->size());
  std::vector<std::vector<float>> hood_d2(kept->size());
  for (size_t i = 0; i < n; ++i) {
    const int k = kept_index[i];
    if (k < 0) continue;
    for (uint32_t j : near[i]) {
      if (kept_index[j] < 0) continue;
      hood[size_t(k)].push_back(kept_index[j]);
      hood_d2[size_t(k)].push_back((thin.points[j] - thin.points[i]).squaredNorm());
    }
  }
  pcl::FPFHEstimation<PclPoint, PclPoint, pcl::FPFHSignature33> fpfh;
  int bins1 = 0, bins2 = 0, bins3 = 0;
  fpfh.getNrSubdivisions(bins1, bins2, bins3);
  const long m = long(kept->size());
  Eigen::MatrixXf h1 = Eigen::MatrixXf::Zero(m, bins1), h2 = Eigen::MatrixXf::Zero(m, bins2), h3 = Eigen::MatrixXf::Zero(m, bins3);
  // Each point's SPFH as FPFHEstimation::computePointSPFHSignature makes it (each neighbour's pair
  // features binned, weighed by 100 / neighbours), but a pair's features computed once for both of
  // its points: pcl::computePairFeatures takes first the point whose normal is nearer perpendicular
  // to the line between them, whichever comes first, so (p, q) and (q, p) give the same features.
  // Only near a tie of the two angles (equal as floats, where PCL keeps the order it was given) are
  // both orders computed, as PCL would.
  std::vector<float> share(size_t(m), 0.f);
  for (long k = 0; k < m; ++k)
    if (hood[size_t(k)].size() > 1) share[size_t(k)] = 100.f / float(hood[size_t(k)].size() - 1);
  const float to_unit = 1.f / (2.f * float(M_PI));
  auto add = [&](long row, const float f[3]) {
    auto bin = [](double unit, int bins) { return std::clamp(int(std::floor(bins * unit)), 0, bins - 1); };
    h1(row, bin((f[0] + M_PI) * to_unit, bins1)) += share[size_t(row)];
    h2(row, bin((f[1] + 1.0) * 0.5, bins2)) += share[size_t(row)];
    h3(row, bin((f[2] + 1.0) * 0.5, bins3)) += share[size_t(row)];
  };
  float f[4], g[4];
  for (long k = 0; k < m; ++k) {
    const PclPoint& p = (*kept)[size_t(k)];
    for (const int j : hood[size_t(k)]) {
      if (j <= k) continue;
      const PclPoint& q = (*kept)[size_t(j)];
      // Coincident points give zeros, which PCL bins all the same.
      pcl::computePairFeatures(p.getVector4fMap(), p.getNormalVector4fMap(), q.getVector4fMap(), q.getNormalVector4fMap(), f[0], f[1], f[2], f[3]);
      add(k, f);
      const Eigen::Vector3f line = q.getVector3fMap() - p.getVector3fMap();
      const float tie = std::abs(std::abs(p.getNormalVector3fMap().dot(line)) - std::abs(q.getNormalVector3fMap().dot(line)));
      if (tie > 1e-4f * line.norm()) {
        add(j, f);
      } else {
        pcl::computePairFeatures(q.getVector4fMap(), q.getNormalVector4fMap(), p.getVector4fMap(), p.getNormalVector4fMap(), g[0], g[1], g[2], g[3]);
        add(j, g);
      }
    }
  }
  Eigen::VectorXf histogram;
  for (size_t k = 0; k < kept->size(); ++k) {
    fpfh.weightPointSPFHSignature(h1, h2, h3, hood[k], hood_d2[k], histogram);
    std::copy_n(histogram.data(), histogram.size(), (*d.features)[k].histogram);
  }
  return d;
}

// PCL's SampleConsensusPrerejective (samples of 3 feature matches, the polygon prerejection, the
// pose from the 3 pairs) with three changes. A pose is scored by its truncated squared distances
// (MSAC: each source point adds min(d^2, inlier distance^2)), lowest wins: PCL keeps the lowest
// inlier MSE above the inlier share, which a pose that fits one plane well can win, and in a room
// with a loose inlier distance nearly every pose holds every point, so a count ties. A pose is first
// scored on every 8th source point and in full only when that subset does not already rule it out.
// And sampling stops once at least `min_samples` were drawn and it is `confidence` likely that an
// all-inlier sample was among them, taking the best pose's inlier share as the inlier rate
// (Open3D's RANSAC rule), instead of always drawing max_iterations samples.
class StoppingPrerejective : public pcl::SampleConsensusPrerejective<PclPoint, PclPoint, pcl::FPFHSignature33> {
 public:
  double confidence = 0.999;
  int min_samples = 300;
  int samples_drawn = 0;
  // The target's points, searched for each source point's nearest when a pose is scored: a
  // nanoflann tree, as PCL's FLANN tree enters an OpenMP region on every single query.
  const NearestPoints* target_tree = nullptr;

 protected:
  // The truncated cost of every `stride`-th source point under `t`; the inliers when asked.
  double Cost(const Matrix4& t, size_t stride, pcl::Indices* inliers) const {
    const float max_d2 = float(corr_dist_threshold_ * corr_dist_threshold_);
    const Eigen::Matrix3f r = t.topLeftCorner<3, 3>();
    const Eigen::Vector3f tr = t.topRightCorner<3, 1>();
    uint32_t nearest = 0;
    float d2 = 0;
    double cost = 0;
    for (size_t i = 0; i < input_->size(); i += stride) {
      const Eigen::Vector3f q = r * (*input_)[i].getVector3fMap() + tr;
      if (target_tree->Nearest(q, &nearest, &d2) && d2 < max_d2) {
        cost += d2;
        if (inliers) inliers->push_back(int(i));
      } else {
        cost += max_d2;
      }
    }
    return cost;
  }

  void computeTransformation(PointCloudSource& output, const Eigen::Matrix4f& guess) override {
    correspondence_rejector_poly_->setInputSource(input_);
    correspondence_rejector_poly_->setInputTarget(target_);
    correspondence_rejector_poly_->setCardinality(nr_samples_);
    final_transformation_ = guess;
    inliers_.clear();
    converged_ = false;
    constexpr size_t kStride = 8;
    const double subset_scale = double(input_->size()) / double((input_->size() + kStride - 1) / kStride);
    double best_cost = std::numeric_limits<double>::max();
    std::vector<pcl::Indices> similar_features(input_->size());
    long needed = max_iterations_;
    samples_drawn = 0;
    for (int i = 0; i < max_iterations_ && (i < min_samples || i < needed); ++i) {
      ++samples_drawn;
      pcl::Indices sample, corresponding;
      selectSamples(*input_, nr_samples_, sample);
      findSimilarFeatures(sample, similar_features, corresponding);
      if (!correspondence_rejector_poly_->thresholdPolygon(sample, corresponding)) continue;
      transformation_estimation_->estimateRigidTransformation(*input_, sample, *target_, corresponding, transformation_);
      // The subset's cost, scaled up, with a fifth of slack for its sampling, must beat the best.
      if (Cost(transformation_, kStride, nullptr) * subset_scale > 1.2 * best_cost) continue;
      pcl::Indices inliers;
      const double cost = Cost(transformation_, 1, &inliers);
      const double share = double(inliers.size()) / double(input_->size());
      if (share < inlier_fraction_ || cost >= best_cost) continue;
      best_cost = cost;
      inliers_ = std::move(inliers);
      converged_ = true;
      final_transformation_ = transformation_;
      const double all_inliers = std::pow(share, nr_samples_);
      // log1p keeps a tiny inlier probability finite; below ~1e-300 no sample count would do.
      const double denominator = std::log1p(-all_inliers);
      if (all_inliers >= 1) {
        needed = 0;
      } else if (denominator < 0) {
        const double samples = std::ceil(std::log(1 - confidence) / denominator);
        if (samples < double(needed)) needed = long(samples);
      }
    }
    if (converged_) transformPointCloud(*input_, output, final_transformation_);
  }
};

}  // namespace

Status GlobalRegistrationOptions::Validate() const {
  if (!(voxel_m >= 0)) return InvalidArgument("global registration voxel_m must be >= 0 (0 = automatic), got " + std::to_string(voxel_m));
  if (auto_voxel_points < 100)
    return InvalidArgument("global registration auto_voxel_points must be >= 100, got " + std::to_string(auto_voxel_points));
  if (!(normal_radius_voxels > 0)) return InvalidArgument("global registration normal_radius_voxels must be > 0");
  if (!(feature_radius_voxels > normal_radius_voxels))
    return InvalidArgument("global registration feature_radius_voxels (" + std::to_string(feature_radius_voxels) +
                           ") must be > normal_radius_voxels (" + std::to_string(normal_radius_voxels) + ")");
  if (!(min_inlier_share > 0 && min_inlier_share <= 1)) return InvalidArgument("global registration min_inlier_share must be in (0, 1]");
  if (!(inlier_voxels > 0)) return InvalidArgument("global registration inlier_voxels must be > 0");
  if (max_samples < 100) return InvalidArgument("global registration max_samples must be >= 100, got " + std::to_string(max_samples));
  if (feature_neighbours < 1) return InvalidArgument("global registration feature_neighbours must be >= 1");
  if (!(edge_similarity > 0 && edge_similarity < 1)) return InvalidArgument("global registration edge_similarity must be in (0, 1)");
  if (min_samples < 1 || min_samples > max_samples)
    return InvalidArgument("global registration min_samples must be in [1, max_samples], got " + std::to_string(min_samples));
  if (!(confidence > 0 && confidence < 1))
    return InvalidArgument("global registration confidence must be in (0, 1), got " + std::to_string(confidence));
  if (!(refine_start_voxels >= 0)) return InvalidArgument("global registration refine_start_voxels must be >= 0");
  return icp.Validate();
}

std::string GlobalRegistrationSummary::BriefReport() const {
  std::ostringstream o;
  o << "global registration " << TerminationName(termination) << " in " << time_s << " s: voxel " << voxel_m * 1e3 << " mm, " << source_points_coarse
    << " -> " << target_points_coarse << " points; ";
  if (coarse_found)
    o << "coarse pose after " << coarse_samples << " samples with " << coarse_inliers << " inliers (" << coarse_inlier_share * 100 << "%), fitness "
      << coarse_fitness << " (" << features_time_s << " s features, " << coarse_time_s << " s consensus); " << icp.BriefReport() << "; final fitness "
      << fitness << ", RMSE " << rmse_m * 1e3 << " mm";
  else
    o << message;
  return o.str();
}

RegistrationFeatures DescribeForRegistration(const PointCloud& cloud, double voxel_m, double normal_radius_m, double feature_radius_m) {
  static_assert(sizeof(pcl::FPFHSignature33::histogram) == sizeof(RegistrationFeatures::fpfh[0]));
  const Described d = Describe(cloud, voxel_m, normal_radius_m, feature_radius_m);
  RegistrationFeatures f;
  f.cloud = FromPcl(*d.cloud, false, true);
  f.fpfh.resize(d.features->size());
  for (size_t i = 0; i < d.features->size(); ++i) std::copy_n((*d.features)[i].histogram, 33, f.fpfh[i].data());
  return f;
}

Result<GlobalRegistrationResult> RegisterGlobally(const GlobalRegistrationOptions& options, const PointCloud& source, const PointCloud& target) {
  HAIR_RETURN_IF_ERROR(options.Validate());
  if (source.size() == 0) return InvalidArgument("global registration: the source cloud is empty");
  if (target.size() == 0) return InvalidArgument("global registration: the target cloud is empty");
  if (target.normals.size() != target.size())
    return InvalidArgument("global registration: the point-to-plane refinement needs target normals, the target has " +
                           std::to_string(target.normals.size()) + " for " + std::to_string(target.size()) + " points");
  const Stopwatch watch;
  GlobalRegistrationResult result;
  GlobalRegistrationSummary& s = result.summary;
  const double voxel = options.voxel_m > 0 ? options.voxel_m : AutoVoxel(source, options.auto_voxel_points);
  if (!(voxel > 0))
    return InvalidArgument("global registration: the source's points have no spacing to choose a voxel from (all at one place?); give voxel_m");
  s.voxel_m = voxel;
  const double normal_r = options.normal_radius_voxels * voxel, feature_r = options.feature_radius_voxels * voxel;
  const Described src = Describe(source, voxel, normal_r, feature_r);
  const Described tgt = Describe(target, voxel, normal_r, feature_r);
  s.source_points_coarse = int(src.cloud->size()), s.target_points_coarse = int(tgt.cloud->size());
  s.features_time_s = watch.ElapsedS();
  if (src.cloud->size() < 3 || tgt.cloud->size() < 3) {
    s.termination = Termination::kFailed;
    s.message = "fewer than 3 points with normals after thinning to " + std::to_string(voxel) + " m: the clouds are too small for the voxel";
    s.time_s = watch.ElapsedS();
    return result;
  }

  const Stopwatch coarse_watch;
  std::vector<Eigen::Vector3f> target_points;
  target_points.reserve(tgt.cloud->size());
  for (const auto& p : *tgt.cloud) target_points.push_back(p.getVector3fMap());
  const NearestPoints target_tree(target_points);
  StoppingPrerejective sac;
  sac.target_tree = &target_tree;
  sac.confidence = options.confidence;
  sac.min_samples = options.min_samples;
  sac.setInputSource(src.cloud);
  sac.setSourceFeatures(src.features);
  sac.setInputTarget(tgt.cloud);
  sac.setTargetFeatures(tgt.features);
  sac.setMaximumIterations(options.max_samples);
  sac.setNumberOfSamples(3);
  sac.setCorrespondenceRandomness(options.feature_neighbours);
  sac.setSimilarityThreshold(float(options.edge_similarity));
  sac.setMaxCorrespondenceDistance(options.inlier_voxels * voxel);
  sac.setInlierFraction(float(options.min_inlier_share));
  // PCL draws its samples with std::rand(): seeding it makes the pose repeatable.
  std::srand(options.seed);
  PclCloud aligned;
  sac.align(aligned);
  s.coarse_time_s = coarse_watch.ElapsedS();
  s.coarse_found = sac.hasConverged();
  s.coarse_samples = sac.samples_drawn;
  if (!s.coarse_found) {
    s.termination = Termination::kFailed;
    s.message = "no pose put " + std::to_string(int(options.min_inlier_share * 100)) + "% of the " + std::to_string(src.cloud->size()) +
                " thinned source points within " + std::to_string(options.inlier_voxels * voxel) + " m of the target in " +
                std::to_string(options.max_samples) + " samples";
    s.time_s = watch.ElapsedS();
    return result;
  }
  result.coarse_target_from_source = RigidTransform::FromMatrix(sac.getFinalTransformation().cast<double>());
  s.coarse_inliers = int(sac.getInliers().size());
  s.coarse_inlier_share = double(s.coarse_inliers) / double(src.cloud->size());
  const OverlapScorer scorer(target);
  s.coarse_fitness = scorer.Score(source, result.coarse_target_from_source, options.icp.max_correspondence_m).fitness;

  IcpOptions icp = options.icp;
  icp.initial_correspondence_m = std::max(icp.initial_correspondence_m, options.refine_start_voxels * voxel);
  auto refined = AlignPointToPlane(icp, source, target, result.coarse_target_from_source);
  HAIR_RETURN_IF_ERROR(refined.status());
  s.icp = refined->summary;
  result.information = refined->information;
  if (s.icp.termination == Termination::kFailed) {
    result.target_from_source = result.coarse_target_from_source;
    s.termination = Termination::kFailed;
    s.message = "the ICP refinement failed from the coarse pose: " + s.icp.message;
  } else {
    result.target_from_source = refined->target_from_source;
    s.termination = Termination::kConverged;
    s.message = "coarse pose from FPFH sample consensus, refined by point-to-plane ICP";
  }
  const OverlapScore final_score = scorer.Score(source, result.target_from_source, options.icp.max_correspondence_m);
  s.fitness = final_score.fitness, s.rmse_m = final_score.rmse_m;
  s.time_s = watch.ElapsedS();
  return result;
}

}  // namespace hair::fusion
