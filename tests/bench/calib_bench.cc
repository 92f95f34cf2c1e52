// Benchmark: the whole rig calibration (4 stations, 20 board poses per adjacent pair; target
// 30 s on this machine), board detection and solving timed apart. Side by side in the same run:
// the same observations calibrated without the network refinement (the pairwise chain the thesis
// builds), so the refinement's cost and what it buys in accuracy sit in one table.
//
//   hair-sim --out DIR --calibration --pair-poses 20 --intrinsic-poses 4   (about 25 min, once)
//   calib_bench --sessions DIR/sessions --truth DIR/truth/rig.yaml
#include <CLI/CLI.hpp>

#include <cstdio>

#include "common/core/rigid_transform.h"
#include "common/core/stopwatch.h"
#include "common/io/rig_calibration.h"
#include "server/calib/rig.h"
#include "server/pipeline/calibration_inputs.h"

namespace {

hair::PoseError Worst(const hair::RigCalibration& est, const hair::RigCalibration& truth) {
  const hair::RigidTransform align = truth.Station(1)->rig_from_station * est.Station(1)->rig_from_station.Inverse();
  hair::PoseError w;
  for (const auto& s : est.stations) {
    hair::PoseError e = hair::ComparePoses(align * s.rig_from_station, truth.Station(s.station_id)->rig_from_station);
    w.rotation_deg = std::max(w.rotation_deg, e.rotation_deg);
    w.translation_m = std::max(w.translation_m, e.translation_m);
  }
  return w;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"calib_bench: the rig calibration's time, with and without the network refinement"};
  std::string sessions, truth_path;
  int threads = 2;
  app.add_option("--sessions", sessions, "calibration sessions (hair-sim --calibration --pair-poses 20)")->required();
  app.add_option("--truth", truth_path, "their truth/rig.yaml")->required();
  app.add_option("--threads", threads, "detection threads");
  CLI11_PARSE(app, argc, argv);
  auto truth = hair::ReadRigCalibration(truth_path);
  if (!truth.ok()) return std::fprintf(stderr, "%s\n", truth.status().ToString().c_str()), 2;
  auto dirs = hair::pipeline::CalibrationSessions({sessions});
  if (!dirs.ok()) return std::fprintf(stderr, "%s\n", dirs.status().ToString().c_str()), 2;
  hair::calib::RigCalibrationOptions o;
  const hair::Stopwatch detect;
  auto obs = hair::pipeline::LoadRigObservations(*dirs, o.board, threads);
  if (!obs.ok()) return std::fprintf(stderr, "%s\n", obs.status().ToString().c_str()), 2;
  const double detect_s = detect.ElapsedS();
  size_t images = 0;
  for (const auto& [id, cams] : obs->views)
    for (const auto& [cam, views] : cams) images += views.size();
  std::printf("%zu sessions, %zu images: boards found in %.2f s (%.1f ms per image, %d threads)\n\n", dirs->size(), images, detect_s,
              1e3 * detect_s / double(images), threads);
  std::printf("%-34s %9s %9s %12s %12s %12s %12s\n", "run", "solve s", "total s", "worst deg", "worst mm", "loop deg", "loop mm");
  for (bool refine : {false, true}) {
    o.refine = refine;
    const hair::Stopwatch solve;
    auto r = hair::calib::CalibrateRig(o, *obs);
    const double solve_s = solve.ElapsedS();
    if (!r.ok()) return std::fprintf(stderr, "%s\n", r.status().ToString().c_str()), 2;
    if (!r->report.converged()) return std::fprintf(stderr, "%s\n", r->report.BriefReport().c_str()), 2;
    const hair::PoseError w = Worst(r->rig, *truth);
    std::printf("%-34s %9.2f %9.2f %12.4f %12.3f %12.4f %12.3f\n", refine ? "pairwise + Ceres network refinement" : "pairwise PnP chain (baseline)",
                solve_s, detect_s + solve_s, w.rotation_deg, w.translation_m * 1e3, r->rig.loop_closure_rotation_deg,
                r->rig.loop_closure_translation_mm);
  }
  std::printf("\ntarget: the whole calibration (detection + solve, refined) within 30 s\n");
  return 0;
}
