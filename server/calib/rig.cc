#include "server/calib/rig.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "common/core/clock.h"
#include "common/core/stopwatch.h"
#include "server/calib/pairwise.h"

namespace hair::calib {
namespace {

constexpr const char* kCameras[] = {"ir", "kinect_rgb", "dslr"};

std::string PoseErrorText(const RigidTransform& t) {
  std::ostringstream s;
  s << t.RotationAngleDeg() << " deg, " << t.translation.norm() * 1e3 << " mm";
  return s.str();
}

// One station's views from one camera, none if it has none.
const std::vector<BoardView>& Views(const RigObservations& obs, int id, const std::string& camera) {
  static const std::vector<BoardView> kNone;
  auto s = obs.views.find(id);
  if (s == obs.views.end()) return kNone;
  auto c = s->second.find(camera);
  return c == s->second.end() ? kNone : c->second;
}

const DepthPatch* Depth(const RigObservations& obs, int id, const std::string& session) {
  auto s = obs.depth.find(id);
  if (s == obs.depth.end()) return nullptr;
  auto d = s->second.find(session);
  return d == s->second.end() ? nullptr : &d->second;
}

// " (at 3.2 s)": when a step ended, from the start of the calibration.
std::string Took(const Stopwatch& start) {
  char b[32];
  std::snprintf(b, sizeof b, " (at %.1f s)", start.ElapsedS());
  return b;
}

}  // namespace

Status RigCalibrationOptions::Validate() const {
  HAIR_RETURN_IF_ERROR(board.Validate());
  HAIR_RETURN_IF_ERROR(stereo.Validate());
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
  if (!converged()) s << "rig calibration " << StageSummary::BriefReport() << "\n";
  return s.str();
}

Result<RigCalibrationResult> CalibrateRig(const RigCalibrationOptions& o, const RigObservations& observations) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch start;
  auto step = [&](const std::string& name) { return !o.progress || o.progress(name); };
  if (!step("per-camera intrinsics")) return Cancelled("calibration cancelled");
  if (observations.sessions.empty()) return InvalidArgument("no calibration sessions given");
  RigCalibrationResult out;
  RigCalibrationReport& rep = out.report;
  auto finish = [&](Termination t, std::string message) {
    rep.termination = t;
    rep.message = std::move(message);
    rep.time_s = start.ElapsedS();
    return out;
  };
  const RigObservations& obs = observations;
  out.rig.sessions = obs.sessions;
  std::vector<int> ids;
  for (const auto& [id, cams] : obs.views) ids.push_back(id);
  if (ids.size() < 2) return FailedPrecondition("the sessions hold " + std::to_string(ids.size()) + " station(s); a rig needs at least 2");
  rep.steps.push_back("board views from " + std::to_string(obs.sessions.size()) + " sessions");

  // Per station: intrinsics, then depth->RGB and RGB->DSLR.
  std::map<int, std::map<std::string, std::set<std::string>>> used_views;  // per station and camera, the views its intrinsics kept
  // A stereo's pairs whose corners disagree: named in the report, and kept out of the network
  // refinement in both cameras (which of the two views is wrong is not known).
  auto note_dropped_pairs = [&](const StereoResult& s, int station_a, const std::string& cam_a, int station_b, const std::string& cam_b) {
    for (const auto& v : s.dropped) {
      ViewReport d = v;
      d.name = "station-" + std::to_string(station_a) + "/" + cam_a + " | station-" + std::to_string(station_b) + "/" + cam_b + " " + v.name;
      rep.dropped.push_back(d);
      used_views[station_a][cam_a].erase(v.name);
      used_views[station_b][cam_b].erase(v.name);
    }
  };
  for (int id : ids) {
    StationCalibration sc;
    sc.station_id = id;
    std::map<std::string, Result<IntrinsicsResult>> k;
    for (const char* cam : kCameras) {
      RigCalibrationReport::Camera c;
      c.station_id = id;
      c.camera = cam;
      c.views = int(Views(obs, id, cam).size());
      auto r = CalibrateIntrinsics(o.intrinsics, Views(obs, id, cam), o.board);
      if (r.ok() && r->summary.converged()) {
        c.used = int(r->used_names.size());
        used_views[id][cam] = std::set<std::string>(r->used_names.begin(), r->used_names.end());
        c.rms_px = r->summary.rms_px;
        for (const auto& v : r->views)
          if (!v.used)
            rep.dropped.push_back({"station-" + std::to_string(id) + "/" + cam + " " + v.name, false, v.corners, v.rms_px, v.dropped_because});
        out.rig.residuals["station_" + std::to_string(id) + "_" + cam + "_rms_px"] = r->summary.rms_px;
      } else {
        c.note = r.ok() ? r->summary.message : r.status().message();
      }
      rep.cameras.push_back(c);
      k.emplace(cam, std::move(r));
    }
    for (const auto& [cam, what] : {std::pair{"ir", " IR camera"}, {"kinect_rgb", " Kinect RGB camera"}}) {
      const std::string where = "station " + std::to_string(id) + what;
      const Result<IntrinsicsResult>& kr = k.at(cam);
      const bool ir = std::string(cam) == "ir";
      const std::map<int, Intrinsics>& factory = ir ? obs.factory_depth : obs.factory_rgb;
      if (kr.ok() && kr->summary.converged()) {
        (ir ? sc.ir : sc.rgb) = kr->intrinsics;
        continue;
      }
      const std::string why = kr.ok() ? kr->summary.message : kr.status().message();
      if (!o.factory_intrinsics_fallback || !factory.count(id)) {
        if (!kr.ok()) return kr.status().WithContext(where);
        return finish(kr->summary.termination, where + ": " + kr->summary.message);
      }
      // Too few boards for Zhang's method: the factory intrinsics stand in, and the report says so.
      (ir ? sc.ir : sc.rgb) = factory.at(id);
      if (ir) sc.ir.cx += o.ir_to_depth_offset_x_px, sc.ir.cy += o.ir_to_depth_offset_y_px;  // depth -> IR
      auto cam_report = std::find_if(rep.cameras.begin(), rep.cameras.end(),
                                     [&](const RigCalibrationReport::Camera& c) { return c.station_id == id && c.camera == cam; });
      cam_report->note = why + "; NOT CALIBRATED: the factory intrinsics stand in";
      out.rig.residuals["station_" + std::to_string(id) + "_" + cam + "_calibrated"] = 0;
      rep.steps.push_back(where + ": factory intrinsics (" + why.substr(0, why.find(';')) + ")");
    }
    sc.ir_to_depth_offset_px = Eigen::Vector2d(o.ir_to_depth_offset_x_px, o.ir_to_depth_offset_y_px);
    sc.depth = sc.ir;
    sc.depth.cx = sc.ir.cx - o.ir_to_depth_offset_x_px;
    sc.depth.cy = sc.ir.cy - o.ir_to_depth_offset_y_px;
    // The depth camera is the IR camera: its frame, with the principal point moved by the offset.
    auto ir_rgb = CalibrateStereo(o.stereo, Views(obs, id, "ir"), Views(obs, id, "kinect_rgb"), sc.ir, sc.rgb, o.board);
    if (!ir_rgb.ok()) return ir_rgb.status().WithContext("station " + std::to_string(id) + " IR to RGB");
    if (!ir_rgb->summary.converged())
      return finish(ir_rgb->summary.termination, "station " + std::to_string(id) + " IR to RGB: " + ir_rgb->summary.message);
    sc.rgb_from_depth = ir_rgb->right_from_left;
    note_dropped_pairs(*ir_rgb, id, "ir", id, "kinect_rgb");
    out.rig.residuals["station_" + std::to_string(id) + "_rgb_from_depth_rms_px"] = ir_rgb->summary.rms_px;
    // The DSLR: Zhang's intrinsics where it saw enough boards, else (with the fallback) the factory
    // intrinsics; then RGB->DSLR stereo with the intrinsics fixed, from every board both saw.
    const bool dslr_calibrated = k.at("dslr").ok() && k.at("dslr")->summary.converged();
    auto dslr_report = std::find_if(rep.cameras.begin(), rep.cameras.end(),
                                    [&](const RigCalibrationReport::Camera& c) { return c.station_id == id && c.camera == std::string("dslr"); });
    if (dslr_calibrated) {
      sc.dslr = k.at("dslr")->intrinsics;
    } else if (obs.factory_dslr.count(id)) {
      sc.dslr = obs.factory_dslr.at(id);
      dslr_report->note = (Views(obs, id, "dslr").empty() ? std::string("no DSLR images in the sessions") : dslr_report->note) +
                          "; NOT CALIBRATED: the factory intrinsics stand in";
      out.rig.residuals["station_" + std::to_string(id) + "_dslr_calibrated"] = 0;
    }
    const bool try_stereo = dslr_calibrated || (o.factory_intrinsics_fallback && obs.factory_dslr.count(id) && !Views(obs, id, "dslr").empty());
    bool dslr_extrinsic = false;
    if (try_stereo) {
      auto rgb_dslr = CalibrateStereo(o.stereo, Views(obs, id, "kinect_rgb"), Views(obs, id, "dslr"), sc.rgb, sc.dslr, o.board);
      if (rgb_dslr.ok() && rgb_dslr->summary.converged()) {
        sc.dslr_from_rgb = rgb_dslr->right_from_left;
        note_dropped_pairs(*rgb_dslr, id, "kinect_rgb", id, "dslr");
        out.rig.residuals["station_" + std::to_string(id) + "_dslr_from_rgb_rms_px"] = rgb_dslr->summary.rms_px;
        dslr_extrinsic = true;
      } else {
        dslr_report->note += std::string(dslr_report->note.empty() ? "" : "; ") +
                             "DSLR extrinsic not calibrated: " + (rgb_dslr.ok() ? rgb_dslr->summary.message : rgb_dslr.status().message());
      }
    }
    if (!dslr_extrinsic) dslr_report->note += std::string(dslr_report->note.empty() ? "" : "; ") + "dslr_from_rgb is the identity";
    out.rig.stations.push_back(sc);
  }
  rep.steps.push_back("per-station intrinsics (Zhang), IR->RGB and RGB->DSLR stereo with fixed intrinsics" + Took(start));

  if (!step("pairwise station extrinsics")) return Cancelled("calibration cancelled");
  // Adjacent pairs around the ring, each by three methods.
  auto station = [&](int id) -> StationCalibration& {
    return *std::find_if(out.rig.stations.begin(), out.rig.stations.end(), [&](const StationCalibration& s) { return s.station_id == id; });
  };
  // Per method, station ids[k+1] from station ids[k], and last -> first; a method missing for a pair is absent.
  std::map<std::string, std::vector<std::optional<RigidTransform>>> next_from_this;
  const size_t n_pairs = ids.size() >= 3 ? ids.size() : 1;
  std::set<std::string> closing_boards;  // seen by the last and the first station
  for (size_t p = 0; p < n_pairs; ++p) {
    const int a = ids[p], b = ids[(p + 1) % ids.size()];
    RigCalibrationReport::Pair pr;
    pr.from = a;
    pr.to = b;
    std::set<std::string> seen_a, both;
    for (const auto& v : Views(obs, a, "kinect_rgb"))
      if (v.found) seen_a.insert(v.name);
    for (const auto& v : Views(obs, b, "kinect_rgb"))
      if (v.found && seen_a.count(v.name)) both.insert(v.name);
    pr.boards_seen_by_both = int(both.size());
    if (p + 1 == ids.size() && ids.size() >= 3) closing_boards = both;
    for (const char* m : {"plane", "correspondence", "pnp"}) next_from_this[m].emplace_back();
    // (c) PnP of the RGB corners: stereo with fixed intrinsics, moved into the depth frames.
    auto s = CalibrateStereo(o.stereo, Views(obs, a, "kinect_rgb"), Views(obs, b, "kinect_rgb"), station(a).rgb, station(b).rgb, o.board);
    if (!s.ok() || !s->summary.converged()) {
      pr.note = s.ok() ? s->summary.message : s.status().message();
      rep.pairs.push_back(pr);
      if (p + 1 < ids.size()) {
        const std::string where = "stations " + std::to_string(a) + " and " + std::to_string(b) + " (the chain around the rig breaks here)";
        if (!s.ok()) return s.status().WithContext(where);
        return finish(s->summary.termination, where + ": " + s->summary.message);
      }
      continue;  // the closing pair only measures the loop
    }
    pr.rms_px = s->summary.rms_px;
    pr.pairs_dropped = s->summary.dropped_pairs;
    note_dropped_pairs(*s, a, "kinect_rgb", b, "kinect_rgb");
    out.rig.residuals["pair_" + std::to_string(a) + "_" + std::to_string(b) + "_stereo_rms_px"] = s->summary.rms_px;
    next_from_this["pnp"].back() = station(b).rgb_from_depth.Inverse() * s->right_from_left * station(a).rgb_from_depth;
    // (a) and (b) from the IR corners lifted through each station's depth image.
    std::map<std::string, const BoardView*> ir_b;
    for (const auto& v : Views(obs, b, "ir"))
      if (v.found) ir_b[v.name] = &v;
    CornerPairs all;
    all.cols = o.board.cols;
    std::vector<RigidTransform> per_board;
    for (const auto& va : Views(obs, a, "ir")) {
      const DepthPatch *da = Depth(obs, a, va.name), *db = Depth(obs, b, va.name);
      if (!va.found || !ir_b.count(va.name) || !da || !db) continue;
      const auto la = LiftCorners(*da, station(a).depth, va.corners, station(a).ir_to_depth_offset_px);
      const auto lb = LiftCorners(*db, station(b).depth, ir_b[va.name]->corners, station(b).ir_to_depth_offset_px);
      CornerPairs one;
      one.cols = o.board.cols;
      bool complete = true;
      for (size_t i = 0; i < la.size() && i < lb.size(); ++i) {
        if (la[i] && lb[i]) {
          one.in_a.push_back(*la[i]), one.in_b.push_back(*lb[i]);
          all.in_a.push_back(*la[i]), all.in_b.push_back(*lb[i]);
        } else {
          complete = false;
        }
      }
      ++pr.boards_lifted;
      if (complete)  // the plane method needs whole rows to find the board's in-plane axis
        if (auto t = BoardPlaneExtrinsic(one); t.ok()) per_board.push_back(*t);
    }
    if (!per_board.empty()) {
      // The mean of the boards' estimates: quaternions in one hemisphere, averaged and normalised.
      Eigen::Vector4d q = Eigen::Vector4d::Zero();
      Eigen::Vector3d t = Eigen::Vector3d::Zero();
      for (const auto& e : per_board) {
        Eigen::Vector4d c = e.rotation.coeffs();
        if (c.dot(per_board[0].rotation.coeffs()) < 0) c = -c;
        q += c, t += e.translation;
      }
      next_from_this["plane"].back() = RigidTransform(Eigen::Quaterniond(q.normalized()), t / double(per_board.size()));
    }
    if (auto c = CornerCorrespondenceExtrinsic({}, all); c.ok()) {
      next_from_this["correspondence"].back() = c->b_from_a;
      pr.correspondence_rms_mm = c->rms_m * 1e3;
      pr.corners_dropped = c->dropped;
    } else if (pr.boards_lifted > 0) {
      pr.note = "3D correspondences: " + c.status().message();
    }
    if (pr.boards_lifted == 0) pr.note = "no board seen in both IR images with depth: methods (a) and (b) did not run";
    rep.pairs.push_back(pr);
  }
  rep.steps.push_back(
      "pairwise station extrinsics: (c) PnP/stereo of adjacent Kinect RGB cameras, (a) board plane and (b) 3D corner correspondences from "
      "depth-lifted IR corners" +
      Took(start));

  // Station 1's frame is the rig frame; the others follow around the ring, per method.
  auto chain = [&](const std::vector<std::optional<RigidTransform>>& steps, RigCalibration* rig) -> bool {
    for (size_t k = 0; k + 1 < ids.size(); ++k)
      if (!steps[k]) return false;
    for (auto& s : rig->stations) s.rig_from_station = RigidTransform();
    auto at = [&](int id) -> StationCalibration& {
      return *std::find_if(rig->stations.begin(), rig->stations.end(), [&](const StationCalibration& s) { return s.station_id == id; });
    };
    for (size_t k = 0; k + 1 < ids.size(); ++k) at(ids[k + 1]).rig_from_station = at(ids[k]).rig_from_station * steps[k]->Inverse();
    if (ids.size() >= 3 && steps.size() == ids.size() && steps.back()) {
      RigidTransform loop;
      for (const auto& t : steps) loop = *t * loop;
      rig->loop_closure_rotation_deg = loop.RotationAngleDeg();
      rig->loop_closure_translation_mm = loop.translation.norm() * 1e3;
    }
    return true;
  };
  for (const auto& [m, steps] : next_from_this) {
    RigCalibration r = out.rig;
    if (!chain(steps, &r)) continue;
    r.source = std::string("hair-calibrate ") + HAIR_VERSION + " (pairwise " + m + ", chained, not refined)";
    out.methods[m] = r;
    rep.steps.push_back("method " + m + ": loop closure " + std::to_string(r.loop_closure_rotation_deg) + " deg, " +
                        std::to_string(r.loop_closure_translation_mm) + " mm");
  }
  chain(next_from_this["pnp"], &out.rig);
  const bool closed = ids.size() >= 3 && next_from_this["pnp"].back().has_value();
  out.rig.residuals["loop_closure_pairwise_rotation_deg"] = out.rig.loop_closure_rotation_deg;
  out.rig.residuals["loop_closure_pairwise_translation_mm"] = out.rig.loop_closure_translation_mm;
  if (!closed) rep.steps.push_back("no loop closure: the last pair saw no boards together");
  out.rig.source = std::string("hair-calibrate ") + HAIR_VERSION + " (pairwise PnP, chained)";

  std::vector<std::string> disagreements;  // cameras whose refined RMS is far above their intrinsics' own
  if (o.refine) {
    // Every used view and every lifted board surface, jointly.
    auto problem_for = [&](const std::set<std::string>& without, const std::vector<int>& members) {
      NetworkProblem np;
      np.board = o.board;
      for (int id : members) np.stations.push_back(station(id));
      np.fixed_station = 0;
      for (size_t s = 0; s < members.size(); ++s) {
        const int id = members[s];
        for (const char* cam : kCameras) {
          const NetworkCamera nc = std::string(cam) == "ir"           ? NetworkCamera::kIr
                                   : std::string(cam) == "kinect_rgb" ? NetworkCamera::kRgb
                                                                      : NetworkCamera::kDslr;
          if (nc == NetworkCamera::kDslr && out.rig.residuals.count("station_" + std::to_string(id) + "_dslr_calibrated")) continue;
          const std::set<std::string>& ok = used_views[id][cam];
          for (const auto& v : Views(obs, id, cam))
            if (v.found && ok.count(v.name) && !without.count(v.name)) np.corners.push_back({s, nc, v.name, v.corners});
        }
        for (const auto& v : Views(obs, id, "ir")) {
          const DepthPatch* d = Depth(obs, id, v.name);
          if (!v.found || !used_views[id]["ir"].count(v.name) || without.count(v.name) || !d) continue;
          auto pts = BoardSurfaceReadings(*d, v.corners, o.board.cols, station(id).ir_to_depth_offset_px);
          if (!pts.empty()) np.surfaces.push_back({s, v.name, std::move(pts)});
        }
      }
      return np;
    };
    if (!step("network refinement")) return Cancelled("calibration cancelled");
    auto refined = RefineNetwork(o.network, problem_for({}, ids));
    if (!refined.ok()) return refined.status().WithContext("network refinement");
    if (!refined->summary.converged()) return finish(refined->summary.termination, "network refinement: " + refined->summary.message);
    const NetworkResult& net = *refined;
    rep.steps.push_back("network refinement (Ceres): " + std::to_string(net.summary.iterations) + " iterations, cost " +
                        std::to_string(net.summary.initial_cost) + " -> " + std::to_string(net.summary.final_cost) + Took(start));
    out.rig.stations = net.stations;
    for (const auto& [k, v] : net.rms) out.rig.residuals["refined_" + k + (k.ends_with("depth_plane") ? "_rms_mm" : "_rms_px")] = v;
    // A camera whose corners fit its own intrinsics well but the network far worse: its views
    // disagree with the other cameras' views of the same boards. Named, worst views first.
    for (auto& c : rep.cameras) {
      const std::string key = "station_" + std::to_string(c.station_id) + "_" + c.camera;
      auto refined_rms = net.rms.find(key);
      if (c.rms_px <= 0 || refined_rms == net.rms.end()) continue;
      if (!(refined_rms->second > o.stereo.min_pair_rms_px && refined_rms->second > o.stereo.disagreement_factor * c.rms_px)) continue;
      std::vector<std::pair<double, std::string>> worst;
      if (auto v = net.view_rms.find(key); v != net.view_rms.end())
        for (const auto& [board, e] : v->second) worst.emplace_back(e, board);
      std::sort(worst.rbegin(), worst.rend());
      std::ostringstream d;
      d.setf(std::ios::fixed);
      d.precision(2);
      d << "station " << c.station_id << " " << c.camera << ": the correspondences disagree, refined RMS " << refined_rms->second << " px against "
        << c.rms_px << " px for its intrinsics alone; the views that fit worst:";
      for (size_t i = 0; i < worst.size() && i < 5; ++i) d << (i ? ";" : "") << " " << worst[i].second << " (" << worst[i].first << " px)";
      c.note += (c.note.empty() ? "" : "; ") + d.str();
      disagreements.push_back(d.str());
      rep.steps.push_back(d.str());
    }
    out.rig.residuals["refined_final_cost"] = net.summary.final_cost;
    out.rig.residuals["refined_initial_cost"] = net.summary.initial_cost;
    out.rig.source = std::string("hair-calibrate ") + HAIR_VERSION + " (pairwise PnP, refined over the network with Ceres)";
    if (closed) {
      // The loop after refinement: the chain first..last refined without the closing pair's
      // boards, against the closing pair refined on its own (its two stations and their views).
      // With every board in one network the refined poses compose to the identity by
      // construction, which would measure nothing.
      if (!step("loop closure after refinement")) return Cancelled("calibration cancelled");
      auto open = RefineNetwork(o.network, problem_for(closing_boards, ids));
      auto pair = RefineNetwork(o.network, problem_for({}, {ids.back(), ids.front()}));
      if (open.ok() && pair.ok() && open->summary.converged() && pair->summary.converged()) {
        const auto& st = open->stations;
        const RigidTransform last_from_first = st.back().rig_from_station.Inverse() * st.front().rig_from_station;
        const RigidTransform first_from_last =
            pair->stations.back().rig_from_station.Inverse() * pair->stations.front().rig_from_station;  // stations {last, first}
        const RigidTransform loop = first_from_last * last_from_first;
        out.rig.loop_closure_rotation_deg = loop.RotationAngleDeg();
        out.rig.loop_closure_translation_mm = loop.translation.norm() * 1e3;
        rep.steps.push_back("loop closure after refinement (the chain refined without the closing pair's " + std::to_string(closing_boards.size()) +
                            " boards, against that pair refined on its own): " + PoseErrorText(loop) + Took(start));
      } else {
        const std::string why = !open.ok()                   ? open.status().message()
                                : !pair.ok()                 ? pair.status().message()
                                : !open->summary.converged() ? open->summary.message
                                                             : pair->summary.message;
        rep.steps.push_back("loop closure after refinement not measured: " + why);
      }
    }
  }
  std::string message = "calibrated " + std::to_string(ids.size()) + " stations from " + std::to_string(obs.sessions.size()) + " sessions";
  for (const auto& d : disagreements) message += "; " + d;
  return finish(Termination::kConverged, message);
}

}  // namespace hair::calib
