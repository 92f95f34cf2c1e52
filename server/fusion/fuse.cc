#include "server/fusion/fuse.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include "common/core/clock.h"
#include "common/core/stopwatch.h"
#include "common/core/units.h"

#include "common/core/parallel.h"
#include "server/fusion/joint_icp.h"
#include "server/fusion/pcl_convert.h"

namespace hair::fusion {
namespace {

size_t CountValid(const OrganizedPoints& p) { return size_t(std::count(p.valid.begin(), p.valid.end(), uint8_t(1))); }

struct Pair {
  size_t target, source;  // indices into the inputs
};

// Adjacent stations around the ring, in id order, closing back to the first (§3.2.3 plus the loop).
std::vector<Pair> RingPairs(size_t n) {
  std::vector<Pair> pairs;
  if (n < 2) return pairs;
  for (size_t i = 0; i + 1 < n; ++i) pairs.push_back({i, i + 1});
  if (n >= 3) pairs.push_back({n - 1, 0});
  return pairs;
}

// The largest turn between matching poses, and the largest RMS move of a station's points in the
// rig frame: a turn about the head barely moves the head, however far it moves the camera.
PoseError FarthestCorrection(const std::vector<RigidTransform>& a, const std::vector<RigidTransform>& b, const std::vector<PointCloud>& clouds) {
  PoseError far;
  for (size_t i = 0; i < a.size(); ++i) {
    far.rotation_deg = std::max(far.rotation_deg, ComparePoses(a[i], b[i]).rotation_deg);
    double sq = 0;
    for (const auto& p : clouds[i].points) sq += (a[i] * p.cast<double>() - b[i] * p.cast<double>()).squaredNorm();
    if (!clouds[i].points.empty()) far.translation_m = std::max(far.translation_m, std::sqrt(sq / double(clouds[i].size())));
  }
  return far;
}

}  // namespace

bool OverlapsBetter(double fitness_before, double fitness_after) { return fitness_after > fitness_before + kFitnessTie; }

// A turn about the weakest twist of an undetermined station (a round head's vertical axis) is
// where ICP slides freely, so it is no evidence that the calibration moved.
RigidTransform DeterminedPart(const StationObservability& ob, const RigidTransform& given, const RigidTransform& refined) {
  if (!ob.computed || ob.determined || !(ob.size_m > 0)) return refined;
  const RigidTransform delta = refined * given.Inverse();
  const Eigen::AngleAxisd aa(delta.R());
  Eigen::Matrix<double, 6, 1> x, u;
  x.head<3>() = aa.angle() * aa.axis() * ob.size_m;
  x.tail<3>() = delta * ob.centroid_rig - ob.centroid_rig;
  for (int k = 0; k < 6; ++k) u(k) = ob.weakest_twist[k];
  if (!(u.norm() > 0)) return refined;
  x -= u.normalized().dot(x) * u.normalized();
  const Eigen::Vector3d w = x.head<3>() / ob.size_m;
  const Eigen::Matrix3d r = w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
  const RigidTransform kept(r, ob.centroid_rig + x.tail<3>() - r * ob.centroid_rig);
  return kept * given;
}

namespace {

// [v]x, the matrix of the cross product v x .
Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// The adjoint of T for twists [w, v] about the origin: T exp(xi) T^-1 = exp(Ad xi).
Eigen::Matrix<double, 6, 6> Adjoint(const RigidTransform& t) {
  Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
  const Eigen::Matrix3d r = t.R();
  a.block<3, 3>(0, 0) = r;
  a.block<3, 3>(3, 3) = r;
  a.block<3, 3>(3, 0) = Skew(t.translation) * r;
  return a;
}

// A station's information from its pairs (see StationObservability). Edge k's information is for
// a left perturbation of target_from_source in the target frame; a left perturbation delta of
// either station's rig_from_station in the rig frame perturbs that edge by +-Ad(target_from_rig) delta.
StationObservability Observe(size_t station, const std::vector<std::pair<size_t, size_t>>& edges,
                             const std::vector<Eigen::Matrix<double, 6, 6>>& info, const std::vector<RigidTransform>& rig_from_station,
                             const PointCloud& smooth, const CaptureVolume& volume, double determined_ratio) {
  StationObservability out;
  Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
  for (size_t k = 0; k < edges.size(); ++k) {
    if (edges[k].first != station && edges[k].second != station) continue;
    const Eigen::Matrix<double, 6, 6> ad = Adjoint(rig_from_station[edges[k].first].Inverse());
    h += ad.transpose() * info[k] * ad;
    out.computed = true;
  }
  if (!out.computed || smooth.size() == 0) {
    out.computed = false;
    return out;
  }
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : smooth.points) c += rig_from_station[station] * p.cast<double>();
  c /= double(smooth.size());
  double sq = 0;
  for (const auto& p : smooth.points) sq += (rig_from_station[station] * p.cast<double>() - c).squaredNorm();
  const double size = std::max(1e-3, std::sqrt(sq / double(smooth.size())));
  out.centroid_rig = c, out.size_m = size;
  // [w, v_origin] = P [w * size, v_c]: v_origin = v_c + c x w.
  Eigen::Matrix<double, 6, 6> p = Eigen::Matrix<double, 6, 6>::Identity();
  p.block<3, 3>(0, 0) /= size;
  p.block<3, 3>(3, 0) = Skew(c) / size;
  const Eigen::Matrix<double, 6, 6> hc = p.transpose() * h * p;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(0.5 * (hc + hc.transpose()));
  const double top = std::max(es.eigenvalues()(5), 1e-300);
  for (int k = 0; k < 6; ++k) out.eigen_ratios[k] = std::max(0.0, es.eigenvalues()(k)) / top;
  out.min_eigen_ratio = out.eigen_ratios[0];
  const Eigen::Matrix<double, 6, 1> e = es.eigenvectors().col(0);
  for (int k = 0; k < 6; ++k) out.weakest_twist[k] = e(k);
  out.rotation_share = e.head<3>().squaredNorm();
  const Eigen::Vector3d w = e.head<3>() / size, v = e.tail<3>();
  if (out.rotation_share >= 0.5 && w.norm() > 0) {
    out.axis_rig = w.normalized();
    const Eigen::Vector3d q = c + w.cross(v) / w.squaredNorm();  // a point on the screw's axis
    const Eigen::Vector3d d = q - volume.centre_rig;
    out.axis_offset_m = (d - out.axis_rig * out.axis_rig.dot(d)).norm();
  } else {
    out.axis_rig = v.norm() > 0 ? Eigen::Vector3d(v.normalized()) : Eigen::Vector3d::Zero();
  }
  out.axis_from_up_deg = RadToDeg(std::acos(std::min(1.0, std::abs(out.axis_rig.dot(volume.up_rig.normalized())))));
  out.determined = out.min_eigen_ratio >= determined_ratio;
  return out;
}

}  // namespace

std::string StationObservability::Describe() const {
  if (!computed) return "not observed (no pair)";
  std::ostringstream o;
  o.precision(3);
  if (rotation_share >= 0.5)
    o << "turn about an axis " << axis_from_up_deg << " deg from vertical, " << axis_offset_m * 1e3 << " mm from the capture centre";
  else
    o << "shift along a direction " << axis_from_up_deg << " deg from vertical";
  return o.str();
}

const char* BackgroundMethodName(BackgroundMethod m) {
  switch (m) {
    case BackgroundMethod::kAuto: return "auto";
    case BackgroundMethod::kFace: return "face";
    case BackgroundMethod::kVolume: return "volume";
    case BackgroundMethod::kNone: return "none";
  }
  return "?";
}

Result<BackgroundMethod> ParseBackgroundMethod(const std::string& name) {
  for (auto m : {BackgroundMethod::kAuto, BackgroundMethod::kFace, BackgroundMethod::kVolume, BackgroundMethod::kNone})
    if (name == BackgroundMethodName(m)) return m;
  return InvalidArgument("background method '" + name + "': expected auto, face, volume or none");
}

Status FusionOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(face.Validate());
  HAIR_RETURN_IF_ERROR(volume.Validate());
  HAIR_RETURN_IF_ERROR(flying.Validate());
  HAIR_RETURN_IF_ERROR(outliers.Validate());
  HAIR_RETURN_IF_ERROR(dslr.Validate());
  HAIR_RETURN_IF_ERROR(icp.Validate());
  HAIR_RETURN_IF_ERROR(graph.Validate());
  if (normal_radius_px < 1 || normal_radius_px > 10) return InvalidArgument("fusion: normal_radius_px must be 1..10");
  if (!(fitness_voxel_m >= 0) || !(fitness_distance_m > 0)) return InvalidArgument("fusion: fitness_voxel_m must be >= 0 and fitness_distance_m > 0");
  if (!(voxel_m >= 0)) return InvalidArgument("fusion: voxel_m must be >= 0");
  if (threads < 1 || threads > 64) return InvalidArgument("fusion: threads must be 1..64");
  if (!(icp_max_incidence_deg > 0 && icp_max_incidence_deg <= 90))
    return InvalidArgument("fusion: icp_max_incidence_deg must be in (0, 90], got " + std::to_string(icp_max_incidence_deg));
  if (!(joint_min_eigen_ratio >= 0 && joint_min_eigen_ratio < 1))
    return InvalidArgument("fusion: joint_min_eigen_ratio must be in [0, 1), got " + std::to_string(joint_min_eigen_ratio));
  if (refine_passes < 1 || refine_passes > 20) return InvalidArgument("fusion: refine_passes must be 1..20, got " + std::to_string(refine_passes));
  if (!(refine_converged_deg >= 0) || !(refine_converged_m >= 0))
    return InvalidArgument("fusion: refine_converged_deg and refine_converged_m must be >= 0");
  if (!(max_correction_deg > 0) || !(max_correction_m > 0)) return InvalidArgument("fusion: max_correction_deg and max_correction_m must be > 0");
  if (!(drift_warning_deg > 0) || !(drift_warning_m > 0))
    return InvalidArgument("fusion: drift_warning_deg and drift_warning_m must be > 0, got " + std::to_string(drift_warning_deg) + " and " +
                           std::to_string(drift_warning_m));
  if (!(determined_min_eigen_ratio >= 0 && determined_min_eigen_ratio < 1))
    return InvalidArgument("fusion: determined_min_eigen_ratio must be in [0, 1), got " + std::to_string(determined_min_eigen_ratio));
  if (background == BackgroundMethod::kFace && face_cascade_xml.empty()) return InvalidArgument("fusion: the face box needs a face cascade");
  return Status::Ok();
}

std::string FusionSummary::BriefReport() const {
  std::ostringstream o;
  o << "fusion: background " << background << ", " << stations.size() << " stations, " << merged_points << " points merged, " << fused_points
    << " after downsampling; ";
  o << (refined ? "refined" : "calibration kept") << " (" << decision << "); " << time_s << " s";
  for (const auto& w : drift_warnings) o << "; DRIFT: " << w;
  return o.str();
}

PointCloud StationCloudInRig(const StationCloud& c, const RigidTransform& rig_from_station) {
  PointCloud out;
  const Eigen::Matrix3f r = rig_from_station.R().cast<float>();
  const Eigen::Vector3f t = rig_from_station.translation.cast<float>();
  out.points.reserve(c.cloud.size());
  for (const auto& p : c.cloud.points) out.points.push_back(r * p + t);
  for (const auto& n : c.cloud.normals) out.normals.push_back(r * n);
  const bool dslr = c.dslr_seen.size() == c.cloud.size();
  for (size_t i = 0; i < c.cloud.colors.size(); ++i) out.colors.push_back(dslr && c.dslr_seen[i] ? c.dslr_colors[i] : c.cloud.colors[i]);
  return out;
}

PointCloud VoxelDownsample(const PointCloud& c, double voxel_m) {
  if (voxel_m <= 0 || c.size() == 0) return c;
  pcl::VoxelGrid<pcl::PointXYZRGBNormal> grid;
  grid.setInputCloud(ToPcl(c));
  grid.setLeafSize(float(voxel_m), float(voxel_m), float(voxel_m));
  pcl::PointCloud<pcl::PointXYZRGBNormal> out;
  grid.filter(out);
  return FromPcl(out, c.colors.size() == c.size(), c.normals.size() == c.size());
}

Result<FusionResult> FuseStations(const FusionOptions& o, const RigCalibration& rig, const std::vector<StationInput>& inputs) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch t_all;
  if (inputs.empty()) return InvalidArgument("fusion: no stations to fuse");
  std::set<int> ids;
  std::vector<const StationCalibration*> cal;
  for (const auto& in : inputs) {
    if (!ids.insert(in.station_id).second) return InvalidArgument("fusion: station " + std::to_string(in.station_id) + " is given twice");
    const StationCalibration* s = rig.Station(in.station_id);
    if (!s) return InvalidArgument("fusion: station " + std::to_string(in.station_id) + " is not in the rig file");
    if (in.depth.width <= 0 || in.depth.data.size() != size_t(in.depth.width) * in.depth.height)
      return InvalidArgument("fusion: station " + std::to_string(in.station_id) + " has no depth image");
    if (in.depth.width != s->depth.width || in.depth.height != s->depth.height)
      return InvalidArgument("fusion: station " + std::to_string(in.station_id) + " depth is " + std::to_string(in.depth.width) + "x" +
                             std::to_string(in.depth.height) + ", the rig file's depth camera is " + std::to_string(s->depth.width) + "x" +
                             std::to_string(s->depth.height));
    cal.push_back(s);
  }
  const size_t n = inputs.size();
  FusionResult result;
  FusionSummary& sum = result.summary;
  sum.stations.resize(n);
  result.rig = rig;

  // Deprojection and flying pixels, per station.
  Stopwatch t;
  std::vector<OrganizedPoints> organized(n);
  ParallelFor(n, o.threads, [&](size_t i) {
    organized[i] = DepthToPoints(cal[i]->depth, inputs[i].depth);
    sum.stations[i].station_id = inputs[i].station_id;
    sum.stations[i].steps.push_back({"valid depth readings", CountValid(organized[i]), 0});
  });
  sum.times_s["deproject"] = t.ElapsedS();

  // Background: the face box of the front view, shared by every view, or the capture volume.
  t.Restart();
  BackgroundMethod method = o.background;
  if (method == BackgroundMethod::kAuto || method == BackgroundMethod::kFace) {
    const auto front = std::find_if(inputs.begin(), inputs.end(), [&](const StationInput& in) { return in.station_id == o.front_station; });
    if (o.face_cascade_xml.empty()) {
      sum.face.message = "no face cascade given";
    } else if (front == inputs.end()) {
      sum.face.message = "the front station " + std::to_string(o.front_station) + " is not in this capture";
    } else {
      const size_t fi = size_t(front - inputs.begin());
      HAIR_ASSIGN_OR_RETURN(sum.face, FindFaceBox(o.face, o.face_cascade_xml, front->kinect_rgb, organized[fi], *cal[fi]));
    }
    if (sum.face.found) {
      method = BackgroundMethod::kFace;
    } else if (method == BackgroundMethod::kFace) {
      return FailedPrecondition("fusion: background by face box: " + sum.face.message);
    } else {
      method = BackgroundMethod::kVolume;
    }
  }
  if (method == BackgroundMethod::kVolume) {
    HAIR_ASSIGN_OR_RETURN(sum.volume, CalibratedCaptureVolume(o.volume, rig));
    sum.volume_used = true;
  }
  sum.background = BackgroundMethodName(method);
  ParallelFor(n, o.threads, [&](size_t i) {
    auto& steps = sum.stations[i].steps;
    if (method == BackgroundMethod::kFace) {
      size_t d = CropToDepthRange(organized[i], sum.face.near_z_m, sum.face.far_z_m);
      steps.push_back({"face box", CountValid(organized[i]), d});
    } else if (method == BackgroundMethod::kVolume) {
      size_t d = CropToVolume(organized[i], sum.volume, cal[i]->rig_from_station);
      steps.push_back({"capture volume", CountValid(organized[i]), d});
    }
    size_t d = RemoveFlyingPixels(o.flying, organized[i]);
    steps.push_back({"flying pixels", CountValid(organized[i]), d});
  });
  sum.times_s["background"] = t.ElapsedS();

  // Normals, colour, outliers, DSLR texture.
  t.Restart();
  result.stations.resize(n);
  std::vector<Status> errors(n);
  std::vector<double> step_s(3 * n, 0);
  ParallelFor(n, o.threads, [&](size_t i) {
    auto& steps = sum.stations[i].steps;
    Stopwatch ts;
    std::vector<float> roughness;
    const auto normals = OrganizedNormals(organized[i], o.normal_radius_px, o.flying, &roughness);
    StationCloud c = CollectStationCloud(inputs[i].station_id, organized[i], normals, roughness, *cal[i], inputs[i].kinect_rgb);
    steps.push_back({"too few neighbours for a normal", c.cloud.size(), steps.back().kept - c.cloud.size()});
    step_s[3 * i] = ts.ElapsedS();
    ts.Restart();
    const std::vector<int> keep = StatisticalInliers(c.cloud.points, o.outliers);
    const size_t before = c.cloud.size();
    KeepPoints(c, keep);
    steps.push_back({"statistical outliers", c.cloud.size(), before - c.cloud.size()});
    step_s[3 * i + 1] = ts.ElapsedS();
    ts.Restart();
    if (o.dslr_texture && inputs[i].dslr) {
      auto tex = ProjectDslrTexture(o.dslr, *cal[i], inputs[i].dslr, c);
      if (!tex.ok()) {
        errors[i] = tex.status().WithContext("station " + std::to_string(inputs[i].station_id) + " DSLR texture");
      } else {
        sum.stations[i].dslr = *tex;
        sum.stations[i].dslr_used = true;
      }
    }
    step_s[3 * i + 2] = ts.ElapsedS();
    result.stations[i] = std::move(c);
  });
  for (const auto& e : errors) HAIR_RETURN_IF_ERROR(e);
  for (size_t i = 0; i < n; ++i) {
    sum.times_s["normals"] += step_s[3 * i];
    sum.times_s["outliers"] += step_s[3 * i + 1];
    sum.times_s["dslr_texture"] += step_s[3 * i + 2];
  }
  sum.times_s["station_clouds_wall"] = t.ElapsedS();
  organized.clear();

  // Alignment: pairwise ICP from the calibration, the pose graph, and the overlap test.
  std::vector<RigidTransform> initial(n), poses(n);
  for (size_t i = 0; i < n; ++i) initial[i] = poses[i] = cal[i]->rig_from_station;
  const std::vector<Pair> pairs = RingPairs(n);
  if (o.refine && !pairs.empty()) {
    t.Restart();
    // ICP and the overlap score see the smooth surfaces only: a Kinect's depth of hair depends on
    // where it looks from, so hair seen from two stations is not one surface to align.
    std::vector<PointCloud> smooth(n), thinned(n);
    const float min_cos_incidence = float(std::cos(DegToRad(o.icp_max_incidence_deg)));
    std::vector<std::unique_ptr<OverlapScorer>> scorers(n);
    ParallelFor(n, o.threads, [&](size_t i) {
      const StationCloud& sc = result.stations[i];
      for (size_t k = 0; k < sc.cloud.size(); ++k) {
        if (o.icp_max_roughness_m > 0 && sc.roughness[k] > o.icp_max_roughness_m) continue;
        const Eigen::Vector3f& p = sc.cloud.points[k];
        if (o.icp_max_incidence_deg < 90 && std::abs(sc.cloud.normals[k].dot(p)) < min_cos_incidence * p.norm()) continue;
        smooth[i].points.push_back(sc.cloud.points[k]);
        smooth[i].normals.push_back(sc.cloud.normals[k]);
        smooth[i].colors.push_back(sc.cloud.colors[k]);
      }
      thinned[i] = ThinCloud(smooth[i], o.fitness_voxel_m);
      scorers[i] = std::make_unique<OverlapScorer>(smooth[i]);
    });
    // Passes of ICP and the pose graph. Each pass aligns every ring pair from the poses the last
    // pass ended at (the calibration first), so the correspondences are found again from the
    // refined poses, and the graph holds the stations loosely to the given calibration throughout.
    // A pass that moves no station by more than refine_converged_deg / _m ends the refinement; a
    // later pass whose graph fails or does not converge is dropped, and the one before it stands.
    PoseGraphOptions go = o.graph;
    go.fixed_node = 0;
    for (size_t i = 0; i < n; ++i)
      if (inputs[i].station_id == o.front_station) go.fixed_node = int(i);
    std::vector<PoseGraphEdge> edges;
    std::vector<std::pair<size_t, size_t>> edge_nodes;
    std::vector<Eigen::Matrix<double, 6, 6>> edge_info;
    std::vector<RigidTransform> current = initial, info_poses = initial, refined;
    std::string graph_failure;
    sum.pairs.resize(pairs.size());
    double icp_s = 0, graph_s = 0;
    sum.refine_method = o.joint_icp ? "joint ICP" : "pairwise ICP and pose graph";
    if (o.joint_icp) {
      // One Gauss-Newton over every station (joint_icp.h), from the calibration.
      JointIcpOptions jo;
      jo.icp = o.icp;
      jo.fixed_station = go.fixed_node;
      jo.prior_rotation_deg = o.graph.prior_rotation_deg, jo.prior_translation_m = o.graph.prior_translation_m;
      jo.min_eigen_ratio = o.joint_min_eigen_ratio;
      jo.threads = o.threads;
      std::vector<std::pair<size_t, size_t>> jp;
      for (const auto& p : pairs) jp.push_back({p.target, p.source});
      auto joint = AlignJointly(jo, smooth, jp, initial, initial);
      HAIR_RETURN_IF_ERROR(joint.status());
      icp_s += joint->summary.time_s;
      sum.joint = joint->summary;
      for (size_t k = 0; k < pairs.size(); ++k) {
        const auto [a, b] = pairs[k];
        PairReport& pr = sum.pairs[k];
        pr.target_station = inputs[a].station_id, pr.source_station = inputs[b].station_id;
        const IcpResult& pair = joint->pairs[k];
        pr.icp = pair.summary;
        if (pair.summary.termination == Termination::kFailed) continue;
        pr.calibrated_target_from_source = initial[a].Inverse() * initial[b];
        pr.icp_target_from_source = pair.target_from_source;
        pr.correction = ComparePoses(pr.calibrated_target_from_source, pr.icp_target_from_source);
        pr.before = scorers[a]->Score(thinned[b], pr.calibrated_target_from_source, o.fitness_distance_m);
        edges.push_back({int(a), int(b), pair.target_from_source, pair.information});
        edge_nodes.push_back({a, b});
        edge_info.push_back(pair.information);
        pr.used = true;
      }
      refined = joint->rig_from_station;
      info_poses = refined;
      sum.refine_passes = 1;
      PoseError step;
      for (size_t i = 0; i < n; ++i) {
        const PoseError e = ComparePoses(initial[i], refined[i]);
        step.rotation_deg = std::max(step.rotation_deg, e.rotation_deg), step.translation_m = std::max(step.translation_m, e.translation_m);
      }
      sum.pass_steps.push_back(step);
      if (joint->summary.termination == Termination::kFailed) graph_failure = "joint ICP failed: " + joint->summary.message;
    }
    for (int pass = 1; pass <= o.refine_passes && !o.joint_icp; ++pass) {
      t.Restart();
      std::vector<IcpResult> pass_icp(pairs.size());
      std::vector<PairReport> pass_pairs(pairs.size());
      std::vector<Status> icp_errors(pairs.size());
      ParallelFor(pairs.size(), o.threads, [&](size_t k) {
        const auto [a, b] = pairs[k];
        const RigidTransform calibrated = initial[a].Inverse() * initial[b];
        const RigidTransform init = current[a].Inverse() * current[b];
        PairReport& pr = pass_pairs[k];
        pr.target_station = inputs[a].station_id, pr.source_station = inputs[b].station_id;
        if (smooth[a].size() == 0 || smooth[b].size() == 0) {
          pr.icp.termination = Termination::kFailed;
          pr.icp.message = "no smooth surface to align";
          pass_icp[k].summary = pr.icp;
          return;
        }
        auto r = AlignPointToPlane(o.icp, smooth[b], smooth[a], init);
        if (!r.ok()) {
          icp_errors[k] =
              r.status().WithContext("ICP of station " + std::to_string(pr.source_station) + " onto " + std::to_string(pr.target_station));
          return;
        }
        pass_icp[k] = *r;
        pr.icp = r->summary;
        pr.calibrated_target_from_source = calibrated;
        pr.icp_target_from_source = r->target_from_source;
        pr.correction = ComparePoses(calibrated, r->target_from_source);
        pr.before = scorers[a]->Score(thinned[b], calibrated, o.fitness_distance_m);
      });
      for (const auto& e : icp_errors) HAIR_RETURN_IF_ERROR(e);
      icp_s += t.ElapsedS();
      t.Restart();
      std::vector<PoseGraphEdge> pass_edges;
      std::vector<std::pair<size_t, size_t>> pass_nodes;
      std::vector<Eigen::Matrix<double, 6, 6>> pass_info;
      for (size_t k = 0; k < pairs.size(); ++k) {
        if (pass_icp[k].summary.termination == Termination::kFailed) continue;
        pass_edges.push_back({int(pairs[k].target), int(pairs[k].source), pass_icp[k].target_from_source, pass_icp[k].information});
        pass_nodes.push_back({pairs[k].target, pairs[k].source});
        pass_info.push_back(pass_icp[k].information);
        pass_pairs[k].used = true;
      }
      auto graph = OptimizePoseGraph(go, current, pass_edges, initial);
      graph_s += t.ElapsedS();
      const bool good = graph.ok() && graph->summary.converged();
      if (pass > 1 && !good) break;
      edges = std::move(pass_edges), edge_nodes = std::move(pass_nodes), edge_info = std::move(pass_info);
      sum.pairs = std::move(pass_pairs);
      info_poses = current;
      if (!graph.ok()) {
        graph_failure = graph.status().message();
        break;
      }
      sum.graph = graph->summary;
      sum.refine_passes = pass;
      // The fixed station's pose is the calibration's; the others follow from the graph.
      refined = graph->rig_from_node;
      PoseError step;
      for (size_t i = 0; i < n; ++i) {
        const PoseError e = ComparePoses(current[i], refined[i]);
        step.rotation_deg = std::max(step.rotation_deg, e.rotation_deg), step.translation_m = std::max(step.translation_m, e.translation_m);
      }
      sum.pass_steps.push_back(step);
      current = refined;
      if (!good || (step.rotation_deg <= o.refine_converged_deg && step.translation_m <= o.refine_converged_m)) break;
    }
    sum.times_s["icp"] = icp_s;
    sum.times_s["pose_graph"] = graph_s;
    // Which stations the data pins down, described against the rig's up and centre.
    CaptureVolume frame;
    if (auto v = CalibratedCaptureVolume(o.volume, rig); v.ok()) frame = *v;
    for (size_t i = 0; i < n; ++i)
      sum.stations[i].observability = Observe(i, edge_nodes, edge_info, info_poses, smooth[i], frame, o.determined_min_eigen_ratio);
    if (!graph_failure.empty()) {
      sum.decision = "calibration kept: " + graph_failure;
    } else {
      t.Restart();
      size_t in_before = 0, in_after = 0;
      double sq_before = 0, sq_after = 0, fit_before = 0, fit_after = 0;
      ParallelFor(pairs.size(), o.threads, [&](size_t k) {
        const auto [a, b] = pairs[k];
        sum.pairs[k].after = scorers[a]->Score(thinned[b], refined[a].Inverse() * refined[b], o.fitness_distance_m);
      });
      for (const auto& pr : sum.pairs) {
        fit_before += pr.before.fitness / double(pairs.size()), fit_after += pr.after.fitness / double(pairs.size());
        in_before += pr.before.inliers, in_after += pr.after.inliers;
        sq_before += pr.before.rmse_m * pr.before.rmse_m * double(pr.before.inliers);
        sq_after += pr.after.rmse_m * pr.after.rmse_m * double(pr.after.inliers);
      }
      sum.fitness_before = fit_before, sum.fitness_after = fit_after;
      sum.rmse_before_m = in_before ? std::sqrt(sq_before / double(in_before)) : 0;
      sum.rmse_after_m = in_after ? std::sqrt(sq_after / double(in_after)) : 0;
      sum.times_s["overlap_score"] = t.ElapsedS();
      const PoseError far = FarthestCorrection(initial, refined, thinned);
      // Whether the refinement that ran (joint ICP, or the last pass's pose graph) converged.
      const bool converged = o.joint_icp ? sum.joint.converged() : sum.graph.converged();
      const std::string not_converged = o.joint_icp ? "joint ICP did not converge (" + sum.joint.message + ")"
                                                    : "the pose graph did not converge (" + sum.graph.message + ")";
      const bool drift_checked = !edges.empty() && converged;
      sum.max_correction_deg = far.rotation_deg, sum.max_correction_m = far.translation_m;
      std::ostringstream why;
      why.precision(4);
      why << "overlap fitness " << fit_before << " -> " << fit_after << ", RMSE " << sum.rmse_before_m * 1e3 << " -> " << sum.rmse_after_m * 1e3
          << " mm";
      if (edges.empty()) {
        sum.decision = "calibration kept: every pairwise ICP failed";
      } else if (!converged) {
        sum.decision = "calibration kept: " + not_converged;
      } else if (far.rotation_deg > o.max_correction_deg || far.translation_m > o.max_correction_m) {
        std::ostringstream m;
        m.precision(3);
        m << "calibration kept: the refinement would turn a station by " << far.rotation_deg << " deg and move its points by "
          << far.translation_m * 1e3 << " mm, more than the " << o.max_correction_deg << " deg / " << o.max_correction_m * 1e3
          << " mm a refinement may correct (" << why.str() << ")";
        sum.decision = m.str();
      } else if (OverlapsBetter(fit_before, fit_after)) {
        sum.refined = true;
        sum.decision = "refined: " + why.str();
        poses = refined;
      } else {
        sum.decision = "calibration kept: " + why.str();
      }
      // Drift: how far the refinement found each station from where the calibration put it.
      for (size_t i = 0; i < n && drift_checked; ++i) {
        StationDrift& d = sum.stations[i].drift;
        d.computed = true;
        d.refined_vs_given = ComparePoses(initial[i], DeterminedPart(sum.stations[i].observability, initial[i], refined[i]));
        // Only a refinement the overlap test kept is believed: one it turned down (ICP slid on the
        // view-dependent depth of hair, say) proves nothing about the calibration.
        d.warning = sum.refined && (d.refined_vs_given.rotation_deg > o.drift_warning_deg || d.refined_vs_given.translation_m > o.drift_warning_m);
        if (!d.warning) continue;
        std::ostringstream m;
        m.precision(3);
        m << "station " << inputs[i].station_id << " calibration moved " << d.refined_vs_given.rotation_deg << " deg, "
          << d.refined_vs_given.translation_m * 1e3 << " mm (more than " << o.drift_warning_deg << " deg / " << o.drift_warning_m * 1e3
          << " mm; the refinement fits the clouds better): recalibrate the rig";
        if (!sum.stations[i].observability.determined)
          m << "; its " << sum.stations[i].observability.Describe() << " is not determined by the data, and the move along it is left out";
        sum.drift_warnings.push_back(m.str());
      }
    }
  } else {
    sum.decision = o.refine ? "calibration kept: one station has no pair" : "calibration kept: refinement off";
  }
  for (size_t i = 0; i < n; ++i)
    for (auto& s : result.rig.stations)
      if (s.station_id == inputs[i].station_id) s.rig_from_station = poses[i];
  if (sum.refined) result.rig.source = rig.source + ", poses refined by fusion ICP";

  // Merge.
  t.Restart();
  PointCloud merged;
  for (size_t i = 0; i < n; ++i) {
    PointCloud c = StationCloudInRig(result.stations[i], poses[i]);
    merged.points.insert(merged.points.end(), c.points.begin(), c.points.end());
    merged.colors.insert(merged.colors.end(), c.colors.begin(), c.colors.end());
    merged.normals.insert(merged.normals.end(), c.normals.begin(), c.normals.end());
  }
  sum.merged_points = merged.size();
  result.fused = VoxelDownsample(merged, o.voxel_m);
  sum.fused_points = result.fused.size();
  sum.times_s["merge"] = t.ElapsedS();
  sum.termination = Termination::kConverged;
  sum.message = "fused " + std::to_string(sum.stations.size()) + " stations";
  sum.time_s = t_all.ElapsedS();
  return result;
}

}  // namespace hair::fusion
