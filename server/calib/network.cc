#include "server/calib/network.h"

#include "server/calib/intrinsics.h"

#include "common/core/clock.h"
#include "common/core/pose6.h"
#include "common/core/stopwatch.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <set>

namespace hair::calib {
namespace {

template <typename T>
void Apply(const T* pose, const T* in, T* out) {
  ceres::AngleAxisRotatePoint(pose, in, out);
  for (int i = 0; i < 3; ++i) out[i] += pose[3 + i];
}

template <typename T>
void ApplyInverse(const T* pose, const T* in, T* out) {
  const T d[3] = {in[0] - pose[3], in[1] - pose[4], in[2] - pose[5]};
  const T back[3] = {-pose[0], -pose[1], -pose[2]};
  ceres::AngleAxisRotatePoint(back, d, out);
}

// Intrinsics as Ceres sees them: fx, fy, cx, cy, k1, k2, p1, p2, k3 (OpenCV's order).
struct K9 {
  double p[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  double* data() { return p; }
};
K9 ToK9(const Intrinsics& k) {
  K9 o;
  const double v[9] = {k.fx, k.fy, k.cx, k.cy, k.distortion[0], k.distortion[1], k.distortion[2], k.distortion[3], k.distortion[4]};
  std::copy(v, v + 9, o.data());
  return o;
}
Intrinsics FromK9(const K9& o, Intrinsics k) {
  k.fx = o.p[0], k.fy = o.p[1], k.cx = o.p[2], k.cy = o.p[3];
  for (int i = 0; i < 5; ++i) k.distortion[size_t(i)] = o.p[4 + i];
  return k;
}

template <typename T>
void DistortNormalized(const T* k, const T& x, const T& y, T* xd, T* yd) {
  const T r2 = x * x + y * y;
  const T radial = T(1) + k[4] * r2 + k[5] * r2 * r2 + k[8] * r2 * r2 * r2;
  *xd = x * radial + T(2) * k[6] * x * y + k[7] * (r2 + T(2) * x * x);
  *yd = y * radial + k[6] * (r2 + T(2) * y * y) + T(2) * k[7] * x * y;
}

// OpenCV's pinhole with k1, k2, p1, p2, k3.
template <typename T>
bool ProjectPoint(const T* k, const T* p, T* uv) {
  if (!(p[2] > T(1e-6))) return false;
  T xd, yd;
  DistortNormalized(k, p[0] / p[2], p[1] / p[2], &xd, &yd);
  uv[0] = k[0] * xd + k[2];
  uv[1] = k[1] * yd + k[3];
  return true;
}

// A depth pixel (u, v) at depth z through the IR camera's intrinsics: the pixel sees IR pixel
// (u, v) + offset; undistorted by fixed-point iteration, as Undistort does.
template <typename T>
void DeprojectDepth(const T* k, double u, double v, double z, const T* offset, T* p) {
  const T xd = (T(u) + offset[0] - k[2]) / k[0], yd = (T(v) + offset[1] - k[3]) / k[1];
  T x = xd, y = yd;
  for (int i = 0; i < 8; ++i) {
    T dx, dy;
    DistortNormalized(k, x, y, &dx, &dy);
    x = x - (dx - xd);
    y = y - (dy - yd);
  }
  p[0] = x * T(z), p[1] = y * T(z), p[2] = T(z);
}

// One corner in one camera; the camera sits `chain` transforms from the station's depth frame
// (0 the IR camera, 1 the Kinect RGB, 2 the DSLR).
struct CornerCost {
  Eigen::Vector3d board_point;
  Eigen::Vector2d observed;
  int chain = 0;
  template <typename T>
  bool Residual(const T* board, const T* station, const T* rgb_from_depth, const T* dslr_from_rgb, const T* k, T* r) const {
    const T x[3] = {T(board_point.x()), T(board_point.y()), T(board_point.z())};
    T rig[3], st[3], rgb[3], dslr[3], uv[2];
    Apply(board, x, rig);
    Apply(station, rig, st);
    const T* cam = st;
    if (chain >= 1) Apply(rgb_from_depth, st, rgb), cam = rgb;
    if (chain >= 2) Apply(dslr_from_rgb, rgb, dslr), cam = dslr;
    if (!ProjectPoint(k, cam, uv)) return false;
    r[0] = uv[0] - observed.x();
    r[1] = uv[1] - observed.y();
    return true;
  }
};
struct IrCost : CornerCost {
  template <typename T>
  bool operator()(const T* b, const T* s, const T* k, T* r) const {
    return Residual<T>(b, s, nullptr, nullptr, k, r);
  }
};
struct RgbCost : CornerCost {
  template <typename T>
  bool operator()(const T* b, const T* s, const T* e, const T* k, T* r) const {
    return Residual<T>(b, s, e, nullptr, k, r);
  }
};
struct DslrCost : CornerCost {
  template <typename T>
  bool operator()(const T* b, const T* s, const T* e, const T* d, const T* k, T* r) const {
    return Residual<T>(b, s, e, d, k, r);
  }
};

// A depth reading's distance to its board's plane, in sigmas; the reading is deprojected through
// the IR camera's intrinsics and the IR-to-depth offset as they are refined. On a tilted board a
// sideways shift of the readings moves them off the plane, which is what makes the offset
// observable.
struct PlaneCost {
  Eigen::Vector3d pixel;  // depth pixel u, v and z in metres
  double inv_sigma = 1;
  template <typename T>
  bool operator()(const T* board, const T* station, const T* k_ir, const T* offset, T* r) const {
    T q[3], rig[3], b[3];
    DeprojectDepth(k_ir, pixel.x(), pixel.y(), pixel.z(), offset, q);
    ApplyInverse(station, q, rig);
    ApplyInverse(board, rig, b);
    r[0] = b[2] * inv_sigma;
    return true;
  }
};

}  // namespace

const char* NetworkCameraName(NetworkCamera c) {
  switch (c) {
    case NetworkCamera::kIr: return "ir";
    case NetworkCamera::kRgb: return "kinect_rgb";
    case NetworkCamera::kDslr: return "dslr";
  }
  return "?";
}

Status NetworkOptions::Validate() const {
  if (!(pixel_loss_px > 0)) return InvalidArgument("pixel_loss_px must be positive");
  if (!(depth_sigma_m > 0)) return InvalidArgument("depth_sigma_m must be positive");
  if (max_iterations < 1) return InvalidArgument("max_iterations must be at least 1");
  if (threads < 1) return InvalidArgument("threads must be at least 1");
  return Status::Ok();
}

std::string NetworkSummary::BriefReport() const {
  return "network refinement " + StageSummary::BriefReport() + "; " + std::to_string(iterations) + " iterations, cost " +
         std::to_string(initial_cost) + " -> " + std::to_string(final_cost);
}

Result<NetworkResult> RefineNetwork(const NetworkOptions& o, const NetworkProblem& pr) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  HAIR_RETURN_IF_ERROR(pr.board.Validate());
  const Stopwatch watch;
  const size_t n = pr.stations.size();
  if (n < 2) return InvalidArgument("the network needs at least 2 stations, got " + std::to_string(n));
  if (pr.fixed_station >= n) return InvalidArgument("the fixed station index is out of range");
  const std::vector<Eigen::Vector3d> object = pr.board.ObjectPoints();

  // Parameters: station_from_rig, rgb_from_depth, dslr_from_rgb and the three cameras'
  // intrinsics per station; rig_from_board per placement.
  std::vector<Pose6> station(n), rgb(n), dslr(n);
  std::vector<K9> k_ir(n), k_rgb(n), k_dslr(n);
  std::vector<std::array<double, 2>> offset(n);
  for (size_t s = 0; s < n; ++s) {
    offset[s] = {pr.stations[s].ir_to_depth_offset_px.x(), pr.stations[s].ir_to_depth_offset_px.y()};
    station[s] = ToPose6(pr.stations[s].rig_from_station.Inverse());
    rgb[s] = ToPose6(pr.stations[s].rgb_from_depth);
    dslr[s] = ToPose6(pr.stations[s].dslr_from_rgb);
    k_ir[s] = ToK9(pr.stations[s].ir);
    k_rgb[s] = ToK9(pr.stations[s].rgb);
    k_dslr[s] = ToK9(pr.stations[s].dslr);
  }
  // Boards, placed by PnP from the first station whose RGB, else IR, saw them.
  std::map<std::string, Pose6> boards;
  for (NetworkCamera want : {NetworkCamera::kRgb, NetworkCamera::kIr})
    for (const auto& c : pr.corners) {
      if (c.station >= n) return InvalidArgument("an observation names station index " + std::to_string(c.station) + " of " + std::to_string(n));
      if (c.camera != want || boards.count(c.board)) continue;
      const StationCalibration& sc = pr.stations[c.station];
      HAIR_ASSIGN_OR_RETURN(RigidTransform cam_from_board, BoardPose(c.corners, want == NetworkCamera::kRgb ? sc.rgb : sc.ir, pr.board));
      const RigidTransform depth_from_board = want == NetworkCamera::kRgb ? sc.rgb_from_depth.Inverse() * cam_from_board : cam_from_board;
      boards[c.board] = ToPose6(sc.rig_from_station * depth_from_board);
    }
  for (const auto& s : pr.surfaces)
    if (s.station >= n) return InvalidArgument("a surface names station index " + std::to_string(s.station) + " of " + std::to_string(n));

  ceres::Problem problem;
  std::vector<std::set<NetworkCamera>> used(n);
  std::map<std::string, int> count;
  auto intrinsics_of = [&](size_t s, NetworkCamera c) -> double* {
    return c == NetworkCamera::kIr ? k_ir[s].data() : c == NetworkCamera::kRgb ? k_rgb[s].data() : k_dslr[s].data();
  };
  for (const auto& c : pr.corners) {
    auto b = boards.find(c.board);
    if (b == boards.end()) continue;  // a board only a DSLR saw cannot be placed
    const StationCalibration& sc = pr.stations[c.station];
    if (c.corners.size() != object.size())
      return InvalidArgument("station " + std::to_string(sc.station_id) + " " + NetworkCameraName(c.camera) + " view of " + c.board + " holds " +
                             std::to_string(c.corners.size()) + " corners, the board has " + std::to_string(object.size()));
    double* k = intrinsics_of(c.station, c.camera);
    for (size_t i = 0; i < object.size(); ++i) {
      auto* loss = new ceres::HuberLoss(o.pixel_loss_px);
      switch (c.camera) {
        case NetworkCamera::kIr: {
          auto* f = new IrCost;
          f->board_point = object[i], f->observed = c.corners[i], f->chain = 0;
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<IrCost, 2, 6, 6, 9>(f), loss, b->second.data(), station[c.station].data(), k);
          break;
        }
        case NetworkCamera::kRgb: {
          auto* f = new RgbCost;
          f->board_point = object[i], f->observed = c.corners[i], f->chain = 1;
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RgbCost, 2, 6, 6, 6, 9>(f), loss, b->second.data(), station[c.station].data(),
                                   rgb[c.station].data(), k);
          break;
        }
        case NetworkCamera::kDslr: {
          auto* f = new DslrCost;
          f->board_point = object[i], f->observed = c.corners[i], f->chain = 2;
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DslrCost, 2, 6, 6, 6, 6, 9>(f), loss, b->second.data(), station[c.station].data(),
                                   rgb[c.station].data(), dslr[c.station].data(), k);
          break;
        }
      }
    }
    used[c.station].insert(c.camera);
    ++count["station_" + std::to_string(sc.station_id) + "_" + NetworkCameraName(c.camera) + "_views"];
  }
  if (o.use_depth)
    for (const auto& s : pr.surfaces) {
      auto b = boards.find(s.board);
      if (b == boards.end()) continue;
      for (const auto& p : s.readings) {
        auto* f = new PlaneCost;
        f->pixel = p, f->inv_sigma = 1 / o.depth_sigma_m;
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PlaneCost, 1, 6, 6, 9, 2>(f), new ceres::HuberLoss(2.0), b->second.data(),
                                 station[s.station].data(), k_ir[s.station].data(), offset[s.station].data());
      }
      count["station_" + std::to_string(pr.stations[s.station].station_id) + "_depth_points"] += int(s.readings.size());
    }
  for (size_t s = 0; s < n; ++s) {
    const std::string name = "station " + std::to_string(pr.stations[s].station_id);
    if (used[s].empty() || !problem.HasParameterBlock(station[s].data()))
      return FailedPrecondition(name + " has no board observation that another camera could place; it cannot join the network");
    if (s == pr.fixed_station) problem.SetParameterBlockConstant(station[s].data());
    if (problem.HasParameterBlock(rgb[s].data()) && (!o.refine_station_extrinsics || !used[s].count(NetworkCamera::kIr)))
      problem.SetParameterBlockConstant(rgb[s].data());  // without IR views nothing ties RGB to the depth frame
    if (problem.HasParameterBlock(dslr[s].data()) && !o.refine_station_extrinsics) problem.SetParameterBlockConstant(dslr[s].data());
    if (problem.HasParameterBlock(offset[s].data()) && !o.estimate_ir_offset) problem.SetParameterBlockConstant(offset[s].data());
    for (NetworkCamera c : {NetworkCamera::kIr, NetworkCamera::kRgb, NetworkCamera::kDslr}) {
      double* k = intrinsics_of(s, c);
      if (!problem.HasParameterBlock(k)) continue;
      if (!o.refine_intrinsics)
        problem.SetParameterBlockConstant(k);
      else if (!o.refine_k3)
        problem.SetManifold(k, new ceres::SubsetManifold(9, {8}));
    }
  }

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = o.max_iterations;
  so.num_threads = o.threads;
  so.function_tolerance = 1e-10;
  so.parameter_tolerance = 1e-10;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  NetworkResult out;
  out.summary.initial_cost = summary.initial_cost;
  out.summary.final_cost = summary.final_cost;
  out.summary.iterations = int(summary.iterations.size());
  out.summary.ceres_report = summary.BriefReport();
  out.observations = count;
  out.stations = pr.stations;
  if (summary.termination_type != ceres::CONVERGENCE) {
    out.summary.termination = summary.termination_type == ceres::NO_CONVERGENCE ? Termination::kNoConvergence : Termination::kFailed;
    out.summary.message = "the network refinement did not converge (" + summary.message + ") after " + std::to_string(out.summary.iterations) +
                          " iterations, cost " + std::to_string(summary.initial_cost) + " -> " + std::to_string(summary.final_cost) +
                          "; check the boards each station pair saw";
    out.summary.time_s = watch.ElapsedS();
    return out;
  }

  for (size_t s = 0; s < n; ++s) {
    StationCalibration& sc = out.stations[s];
    sc.rig_from_station = FromPose6(station[s]).Inverse();
    sc.rgb_from_depth = FromPose6(rgb[s]);
    sc.dslr_from_rgb = FromPose6(dslr[s]);
    sc.ir = FromK9(k_ir[s], sc.ir);
    sc.rgb = FromK9(k_rgb[s], sc.rgb);
    sc.dslr = FromK9(k_dslr[s], sc.dslr);
    sc.ir_to_depth_offset_px = Eigen::Vector2d(offset[s][0], offset[s][1]);
    sc.depth = sc.ir;  // the depth camera is the IR camera, its principal point moved by the offset
    sc.depth.cx -= sc.ir_to_depth_offset_px.x();
    sc.depth.cy -= sc.ir_to_depth_offset_px.y();
  }
  for (const auto& [name, p] : boards) out.rig_from_board[name] = FromPose6(p);
  // Plain RMS per station and camera, without the robust loss.
  std::map<std::string, std::pair<double, int>> sums;
  for (const auto& c : pr.corners) {
    auto b = boards.find(c.board);
    if (b == boards.end()) continue;
    const std::string camera = "station_" + std::to_string(pr.stations[c.station].station_id) + "_" + NetworkCameraName(c.camera);
    double view_sum = 0;
    int view_n = 0;
    for (size_t i = 0; i < object.size(); ++i) {
      double r[2] = {0, 0};
      CornerCost f;
      f.board_point = object[i], f.observed = c.corners[i], f.chain = int(c.camera);
      if (!f.Residual<double>(b->second.data(), station[c.station].data(), rgb[c.station].data(), dslr[c.station].data(),
                              intrinsics_of(c.station, c.camera), r))
        continue;
      auto& s = sums[camera];
      s.first += r[0] * r[0] + r[1] * r[1];
      s.second += 1;
      view_sum += r[0] * r[0] + r[1] * r[1];
      ++view_n;
    }
    if (view_n) out.view_rms[camera][c.board] = std::sqrt(view_sum / view_n);
  }
  for (const auto& s : pr.surfaces) {
    auto b = boards.find(s.board);
    if (b == boards.end()) continue;
    auto& acc = sums["station_" + std::to_string(pr.stations[s.station].station_id) + "_depth_plane"];
    for (const auto& p : s.readings) {
      PlaneCost f;
      f.pixel = p;
      double r = 0;
      f(b->second.data(), station[s.station].data(), k_ir[s.station].data(), offset[s.station].data(), &r);
      acc.first += r * r * 1e6;  // mm^2
      acc.second += 1;
    }
  }
  for (const auto& [k, s] : sums) out.rms[k] = std::sqrt(s.first / std::max(1, s.second));
  out.summary.termination = Termination::kConverged;
  out.summary.message = summary.message;
  out.summary.time_s = watch.ElapsedS();
  return out;
}

}  // namespace hair::calib
