// hair-sim's output: sessions in exactly the store format of a real capture, plus a separate truth/ tree.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/sim/rig.h"
#include "common/sim/simulator.h"

namespace hair::sim {

namespace fs = std::filesystem;

struct SimCaptureOptions {
  // Sessions go to <out>/sessions/<UTC>-<label>/, truth to <out>/truth/<same name>/.
  fs::path out;
  std::string label = "sim";
  bool calibration = false;
  StationRenderOptions render;
  // Worker threads over stations; 0 means one per core.
  int threads = 0;
  // Session time, UTC nanoseconds; 0 means now.
  int64_t wall_ns = 0;
  // Free-form facts about the scene, recorded in truth/<session>/scene.json.
  std::string scene_json = "{}";
  // `out` must be given; the render options must be valid.
  Status Validate() const;
};

struct SimCaptureResult {
  fs::path session_dir;
  fs::path truth_dir;
  double seconds = 0;
  std::vector<double> station_seconds;
  uint64_t bytes = 0;
};

Result<SimCaptureResult> WriteSimCapture(const SimRig& rig, const Scene& scene, const SimCaptureOptions& options);

// truth/rig.yaml: the true calibration, in the same format hair-calibrate writes.
Status WriteRigTruth(const SimRig& rig, const fs::path& out);

// One calibration board placement, and which stations it was placed for.
struct BoardPlacement {
  Board board;
  std::string label;          // "calib-pair-1-2-07", "calib-intrinsics-3-02"
  std::vector<int> stations;  // the stations that see the whole board
};
struct CalibrationPlanOptions {
  BoardOptions board;
  // Board poses seen by each adjacent pair of stations.
  int poses_per_pair = 20;
  // Board poses close in front of each single station, for its intrinsics.
  int poses_per_station = 10;
  uint64_t seed = 1;
  Status Validate() const;
};
// Seeded board poses that every named station sees entirely, in its RGB, DSLR and depth views.
Result<std::vector<BoardPlacement>> PlanCalibrationBoards(const SimRig& rig, const CalibrationPlanOptions& options);

}  // namespace hair::sim
