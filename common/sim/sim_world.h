// The simulated world outside the cameras, which can change while stations stream: a small JSON
// file that says what stands in front of the rig, the head of hair or one calibration board
// placement. `hair-sim --world FILE --place-board K` moves the board, as a person moves a real
// one between calibration captures; simulated stations (hairsim://...&world=FILE) watch the file.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/sim/rig.h"
#include "common/sim/sim_session.h"
#include "common/sim/simulator.h"

namespace hair::sim {

struct SimWorld {
  // Increases with every change; stations report the generation they render.
  int64_t generation = 0;
  // The board placement in front of the rig (an index into the plan), or -1 for the head of hair.
  int board = -1;
  CalibrationPlanOptions plan;
};

// Reads the world file; a missing file is generation 0 with the head of hair.
Result<SimWorld> ReadSimWorld(const std::string& path);
// Writes it atomically (a temporary file renamed over it).
Status WriteSimWorld(const std::string& path, const SimWorld& world);

// The scene a station sees in a world: the base scene, or the studio with the placed board and no
// head. Plans are cached per plan options, as planning walks many candidate poses.
class SimWorldScenes {
 public:
  SimWorldScenes(const SimRig& rig, const Scene& base) : rig_(rig), base_(base) {}
  Result<Scene> SceneFor(const SimWorld& world);
  Result<const std::vector<BoardPlacement>*> Plan(const CalibrationPlanOptions& options);

 private:
  const SimRig& rig_;
  const Scene& base_;
  std::string plan_key_;
  std::vector<BoardPlacement> plan_;
};

}  // namespace hair::sim
