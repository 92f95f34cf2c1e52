#include "server/eval/calibration_error.h"

#include <algorithm>
#include <cstdio>

#include "common/core/clock.h"
#include "common/core/stopwatch.h"

namespace hair::eval {

Status CalibrationErrorOptions::Validate() const {
  if (reference_station < 1) return InvalidArgument("reference_station must be a station id (1 or more)");
  return Status::Ok();
}

std::string CalibrationErrorSummary::BriefReport() const {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%zu stations: max rotation error %.3f deg, max translation error %.2f mm", stations.size(), max_rotation_deg,
                max_translation_mm);
  std::string s = buf;
  if (!converged()) s += "; " + StageSummary::BriefReport();
  if (!missing_stations.empty()) s += "; " + std::to_string(missing_stations.size()) + " station(s) missing from the estimate";
  return s;
}

namespace {
double FocalError(const Intrinsics& a, const Intrinsics& b) { return std::max(std::abs(a.fx - b.fx), std::abs(a.fy - b.fy)); }
double PrincipalError(const Intrinsics& a, const Intrinsics& b) { return std::hypot(a.cx - b.cx, a.cy - b.cy); }
}  // namespace

Result<CalibrationErrorSummary> CompareCalibration(const CalibrationErrorOptions& o, const RigCalibration& est, const RigCalibration& truth) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch watch;
  const StationCalibration* er = est.Station(o.reference_station);
  const StationCalibration* tr = truth.Station(o.reference_station);
  if (!er || !tr)
    return InvalidArgument("reference station " + std::to_string(o.reference_station) + " is missing from the " + (er ? "truth" : "estimate"));
  // Maps the estimate's rig frame onto the truth's, through the reference station.
  RigidTransform truth_from_est = tr->rig_from_station * er->rig_from_station.Inverse();
  CalibrationErrorSummary s;
  s.residuals = est.residuals;
  s.loop_closure_rotation_deg = est.loop_closure_rotation_deg;
  s.loop_closure_translation_mm = est.loop_closure_translation_mm;
  for (const auto& t : truth.stations) {
    const StationCalibration* e = est.Station(t.station_id);
    if (!e) {
      s.missing_stations.push_back(t.station_id);
      continue;
    }
    StationCalibrationError r;
    r.station_id = t.station_id;
    PoseError pe = ComparePoses(truth_from_est * e->rig_from_station, t.rig_from_station);
    r.rotation_deg = pe.rotation_deg;
    r.translation_mm = pe.translation_m * 1e3;
    PoseError rd = ComparePoses(e->rgb_from_depth, t.rgb_from_depth);
    r.rgb_from_depth_rotation_deg = rd.rotation_deg;
    r.rgb_from_depth_translation_mm = rd.translation_m * 1e3;
    PoseError dr = ComparePoses(e->dslr_from_rgb, t.dslr_from_rgb);
    r.dslr_from_rgb_rotation_deg = dr.rotation_deg;
    r.dslr_from_rgb_translation_mm = dr.translation_m * 1e3;
    r.depth_focal_error_px = FocalError(e->depth, t.depth);
    r.rgb_focal_error_px = FocalError(e->rgb, t.rgb);
    r.dslr_focal_error_px = FocalError(e->dslr, t.dslr);
    r.depth_principal_error_px = PrincipalError(e->depth, t.depth);
    r.rgb_principal_error_px = PrincipalError(e->rgb, t.rgb);
    r.dslr_principal_error_px = PrincipalError(e->dslr, t.dslr);
    r.ir_offset_error_px = (e->ir_to_depth_offset_px - t.ir_to_depth_offset_px).norm();
    s.max_rotation_deg = std::max(s.max_rotation_deg, r.rotation_deg);
    s.max_translation_mm = std::max(s.max_translation_mm, r.translation_mm);
    s.stations.push_back(r);
  }
  s.termination = Termination::kConverged;
  s.message = "compared " + std::to_string(s.stations.size()) + " stations";
  s.time_s = watch.ElapsedS();
  return s;
}

}  // namespace hair::eval
