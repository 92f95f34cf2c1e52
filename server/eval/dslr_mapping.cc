#include "server/eval/dslr_mapping.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "common/geometry/camera.h"

namespace hair::eval {
namespace {

DslrErrorStats Stats(std::vector<double> e) {
  DslrErrorStats s;
  s.points = int(e.size());
  if (e.empty()) return s;
  std::sort(e.begin(), e.end());
  double sq = 0;
  for (double v : e) sq += v * v;
  s.rms_px = std::sqrt(sq / double(e.size()));
  s.median_px = e[e.size() / 2];
  s.p95_px = e[std::min(e.size() - 1, size_t(0.95 * double(e.size())))];
  return s;
}

bool Inside(const Intrinsics& k, const Eigen::Vector2d& p) { return p.x() >= 0 && p.y() >= 0 && p.x() <= k.width - 1 && p.y() <= k.height - 1; }

}  // namespace

Status DslrMappingOptions::Validate() const {
  if (!(depth_noise_per_m2 >= 0)) return InvalidArgument("depth noise must be non-negative");
  return Status::Ok();
}

Result<std::vector<DslrMappingError>> EvaluateDslrMapping(const DslrMappingOptions& o, const RigCalibration& estimate, const RigCalibration& truth,
                                                          const std::map<int, std::function<Eigen::Vector2d(const Eigen::Vector2d&)>>& piecewise,
                                                          const std::map<std::string, std::vector<Eigen::Vector3d>>& sets) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::vector<DslrMappingError> out;
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> unit(0, 1);
  for (const auto& ts : truth.stations) {
    const StationCalibration* es = estimate.Station(ts.station_id);
    if (!es) return NotFound("the estimate has no station " + std::to_string(ts.station_id));
    auto pl = piecewise.find(ts.station_id);
    if (pl == piecewise.end()) return NotFound("no piecewise-linear map for station " + std::to_string(ts.station_id));
    if (es->dslr.width <= 0 || ts.dslr.width <= 0) return FailedPrecondition("station " + std::to_string(ts.station_id) + " has no DSLR intrinsics");
    const RigidTransform station_from_rig = ts.rig_from_station.Inverse();
    for (const auto& [name, pts] : sets) {
      std::vector<double> e_pl, e_proj;
      for (const auto& p_rig : pts) {
        const Eigen::Vector3d p = station_from_rig * p_rig;  // true depth frame
        const auto rgb = Project(ts.rgb, ts.rgb_from_depth * p);
        const auto dslr = Project(ts.dslr, ts.dslr_from_rgb * (ts.rgb_from_depth * p));
        const auto depth_px = Project(ts.depth, p);
        if (!rgb || !dslr || !depth_px || !Inside(ts.rgb, *rgb) || !Inside(ts.dslr, *dslr) || !Inside(ts.depth, *depth_px)) continue;
        // The thesis's map from the true RGB pixel: the most it could do.
        e_pl.push_back((pl->second(*rgb) - *dslr).norm());
        // The projective model from the depth reading.
        const double z = p.z() + o.depth_noise_per_m2 * p.z() * p.z() * unit(rng);
        const auto est = Project(es->dslr, es->dslr_from_rgb * (es->rgb_from_depth * Deproject(es->depth, *depth_px, z)));
        e_proj.push_back(est ? (*est - *dslr).norm() : 1e6);
      }
      DslrMappingError r;
      r.station_id = ts.station_id;
      r.points = name;
      r.piecewise_linear = Stats(std::move(e_pl));
      r.projective = Stats(std::move(e_proj));
      out.push_back(r);
    }
  }
  return out;
}

}  // namespace hair::eval
