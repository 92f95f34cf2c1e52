#include "server/calib/rig.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "common/core/clock.h"

namespace hair::calib {
namespace {

constexpr const char* kCameras[] = {"ir", "kinect_rgb", "dslr"};

std::string PoseErrorText(const RigidTransform& t) {
  std::ostringstream s;
  s << t.RotationAngleDeg() << " deg, " << t.translation.norm() * 1e3 << " mm";
  return s.str();
}

}  // namespace

Status RigCalibrationOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(board.Validate());
  return intrinsics.Validate();
}

std::string RigCalibrationReport::BriefReport() const {
  std::ostringstream s;
  for (const auto& c : cameras)
    s << "station " << c.station_id << " " << c.camera << ": " << c.used << " of " << c.views << " views, RMS " << c.rms_px << " px"
      << (c.note.empty() ? "" : " (" + c.note + ")") << "\n";
  for (const auto& p : pairs)
    s << "stations " << p.from << "->" << p.to << ": " << p.boards_seen_by_both << " boards seen by both, RMS " << p.rms_px << " px"
      << (p.note.empty() ? "" : " (" + p.note + ")") << "\n";
  return s.str();
}

Result<RigCalibrationResult> CalibrateRig(const RigObservations& observations, const RigCalibrationOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (observations.sessions.empty()) return InvalidArgument("no calibration sessions given");
  RigCalibrationResult out;
  RigCalibrationReport& rep = out.report;
  RigObservations obs = observations;
  out.rig.sessions = obs.sessions;
  std::vector<int> ids;
  for (const auto& [id, cams] : obs.views) ids.push_back(id);
  if (ids.size() < 2) return FailedPrecondition("the sessions hold " + std::to_string(ids.size()) + " station(s); a rig needs at least 2");
  rep.steps.push_back("board views from " + std::to_string(obs.sessions.size()) + " sessions");

  // Per station: intrinsics, then depth->RGB and RGB->DSLR.
  std::map<int, IntrinsicsResult> rgb_k;
  for (int id : ids) {
    StationCalibration sc;
    sc.station_id = id;
    auto& cams = obs.views[id];
    std::map<std::string, Result<IntrinsicsResult>> k;
    for (const char* cam : kCameras) {
      RigCalibrationReport::Camera c;
      c.station_id = id;
      c.camera = cam;
      c.views = int(cams[cam].size());
      auto r = CalibrateIntrinsics(cams[cam], o.board, o.intrinsics);
      if (r.ok()) {
        c.used = int(r->used_names.size());
        c.rms_px = r->rms_px;
        for (const auto& v : r->views)
          if (!v.used) rep.dropped.push_back({"station-" + std::to_string(id) + "/" + cam + " " + v.name, false, v.corners, v.rms_px, v.dropped_because});
        out.rig.residuals["station_" + std::to_string(id) + "_" + cam + "_rms_px"] = r->rms_px;
      } else {
        c.note = r.status().message();
      }
      rep.cameras.push_back(c);
      k.emplace(cam, std::move(r));
    }
    if (!k.at("ir").ok()) return k.at("ir").status().WithContext("station " + std::to_string(id) + " IR camera");
    if (!k.at("kinect_rgb").ok()) return k.at("kinect_rgb").status().WithContext("station " + std::to_string(id) + " Kinect RGB camera");
    sc.ir = k.at("ir")->intrinsics;
    sc.rgb = k.at("kinect_rgb")->intrinsics;
    sc.ir_to_depth_offset_px = Eigen::Vector2d(o.ir_to_depth_offset_x_px, o.ir_to_depth_offset_y_px);
    sc.depth = sc.ir;
    sc.depth.cx = sc.ir.cx - o.ir_to_depth_offset_x_px;
    sc.depth.cy = sc.ir.cy - o.ir_to_depth_offset_y_px;
    // The depth camera is the IR camera: its frame, with the principal point moved by the offset.
    auto ir_rgb = CalibrateStereo(cams["ir"], cams["kinect_rgb"], sc.ir, sc.rgb, o.board);
    if (!ir_rgb.ok()) return ir_rgb.status().WithContext("station " + std::to_string(id) + " IR to RGB");
    sc.rgb_from_depth = ir_rgb->right_from_left;
    out.rig.residuals["station_" + std::to_string(id) + "_rgb_from_depth_rms_px"] = ir_rgb->rms_px;
    if (k.at("dslr").ok()) {
      sc.dslr = k.at("dslr")->intrinsics;
      auto rgb_dslr = CalibrateStereo(cams["kinect_rgb"], cams["dslr"], sc.rgb, sc.dslr, o.board);
      if (rgb_dslr.ok()) {
        sc.dslr_from_rgb = rgb_dslr->right_from_left;
        out.rig.residuals["station_" + std::to_string(id) + "_dslr_from_rgb_rms_px"] = rgb_dslr->rms_px;
      } else {
        rep.cameras.back().note = "DSLR extrinsic not calibrated: " + rgb_dslr.status().message();
      }
    } else {
      // No usable DSLR views: the factory intrinsics stand in, and the report says so.
      if (obs.factory_dslr.count(id)) sc.dslr = obs.factory_dslr.at(id);
      rep.cameras.back().note = (cams["dslr"].empty() ? std::string("no DSLR images in the sessions") : rep.cameras.back().note) +
                                "; NOT CALIBRATED: the factory intrinsics stand in and dslr_from_rgb is the identity";
      out.rig.residuals["station_" + std::to_string(id) + "_dslr_calibrated"] = 0;
    }
    rgb_k[id] = *k.at("kinect_rgb");
    out.rig.stations.push_back(sc);
  }
  rep.steps.push_back("per-station intrinsics (Zhang), IR->RGB and RGB->DSLR stereo with fixed intrinsics");

  // Adjacent pairs around the ring, each by stereo of the two Kinect RGB cameras.
  auto station = [&](int id) -> StationCalibration& {
    return *std::find_if(out.rig.stations.begin(), out.rig.stations.end(), [&](const StationCalibration& s) { return s.station_id == id; });
  };
  std::vector<RigidTransform> next_from_this;  // station ids[k+1] from station ids[k], and last -> first
  const size_t n_pairs = ids.size() >= 3 ? ids.size() : 1;
  for (size_t p = 0; p < n_pairs; ++p) {
    const int a = ids[p], b = ids[(p + 1) % ids.size()];
    RigCalibrationReport::Pair pr;
    pr.from = a;
    pr.to = b;
    std::set<std::string> seen_a, both;
    for (const auto& v : obs.views[a]["kinect_rgb"])
      if (v.found) seen_a.insert(v.name);
    for (const auto& v : obs.views[b]["kinect_rgb"])
      if (v.found && seen_a.count(v.name)) both.insert(v.name);
    pr.boards_seen_by_both = int(both.size());
    auto s = CalibrateStereo(obs.views[a]["kinect_rgb"], obs.views[b]["kinect_rgb"], station(a).rgb, station(b).rgb, o.board);
    if (!s.ok()) {
      pr.note = s.status().message();
      rep.pairs.push_back(pr);
      if (p + 1 < ids.size())
        return s.status().WithContext("stations " + std::to_string(a) + " and " + std::to_string(b) + " (the chain around the rig breaks here)");
      continue;  // the closing pair only measures the loop
    }
    pr.rms_px = s->rms_px;
    rep.pairs.push_back(pr);
    out.rig.residuals["pair_" + std::to_string(a) + "_" + std::to_string(b) + "_stereo_rms_px"] = s->rms_px;
    next_from_this.push_back(station(b).rgb_from_depth.Inverse() * s->right_from_left * station(a).rgb_from_depth);
  }
  rep.steps.push_back("pairwise station extrinsics by stereo of adjacent Kinect RGB cameras");

  // Station 1's frame is the rig frame; the others follow around the ring.
  station(ids[0]).rig_from_station = RigidTransform();
  for (size_t k = 0; k + 1 < ids.size(); ++k) station(ids[k + 1]).rig_from_station = station(ids[k]).rig_from_station * next_from_this[k].Inverse();
  if (ids.size() >= 3 && next_from_this.size() == ids.size()) {
    RigidTransform loop;
    for (const auto& t : next_from_this) loop = t * loop;
    out.rig.loop_closure_rotation_deg = loop.RotationAngleDeg();
    out.rig.loop_closure_translation_mm = loop.translation.norm() * 1e3;
    rep.steps.push_back("loop closure around the ring: " + PoseErrorText(loop) + " (pairwise only: no network refinement yet)");
  } else {
    rep.steps.push_back("no loop closure: the last pair saw no boards together");
  }
  out.rig.source = std::string("hair-calibrate ") + HAIR_VERSION + " (pairwise stereo, no network refinement)";
  out.rig.created_utc = UtcIso8601(WallClockNs());
  return out;
}

}  // namespace hair::calib
