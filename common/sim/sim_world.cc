#include "common/sim/sim_world.h"

#include "common/io/file_util.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace hair::sim {

Result<SimWorld> ReadSimWorld(const std::string& path) {
  SimWorld w;
  std::ifstream in(path);
  if (!in) {
    if (!std::filesystem::exists(path)) return w;
    return IoError("cannot read the simulated world file " + path);
  }
  std::stringstream ss;
  ss << in.rdbuf();
  nlohmann::json j = nlohmann::json::parse(ss.str(), nullptr, false);
  if (!j.is_object()) return InvalidArgument("simulated world file " + path + " is not a JSON object");
  try {
    w.generation = j.at("generation").get<int64_t>();
    w.board = j.value("board", -1);
    if (j.contains("plan")) {
      const auto& p = j["plan"];
      w.plan.seed = p.value("seed", w.plan.seed);
      w.plan.poses_per_pair = p.value("pair_poses", w.plan.poses_per_pair);
      w.plan.poses_per_station = p.value("intrinsic_poses", w.plan.poses_per_station);
      w.plan.board.cols = p.value("cols", w.plan.board.cols);
      w.plan.board.rows = p.value("rows", w.plan.board.rows);
      w.plan.board.square_m = p.value("square_m", w.plan.board.square_m);
    }
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgument("simulated world file " + path + ": " + e.what() + "; expected {\"generation\": N, \"board\": K, \"plan\": {...}}");
  }
  if (w.board < -1) return InvalidArgument("simulated world file " + path + ": board must be a placement index or -1");
  return w;
}

Status WriteSimWorld(const std::string& path, const SimWorld& w) {
  nlohmann::json j{{"generation", w.generation},
                   {"board", w.board},
                   {"plan",
                    {{"seed", w.plan.seed},
                     {"pair_poses", w.plan.poses_per_pair},
                     {"intrinsic_poses", w.plan.poses_per_station},
                     {"cols", w.plan.board.cols},
                     {"rows", w.plan.board.rows},
                     {"square_m", w.plan.board.square_m}}}};
  return WriteFileAtomic(path, j.dump(2) + "\n");
}

Result<const std::vector<BoardPlacement>*> SimWorldScenes::Plan(const CalibrationPlanOptions& p) {
  std::ostringstream key;
  key << p.seed << "/" << p.poses_per_pair << "/" << p.poses_per_station << "/" << p.board.cols << "x" << p.board.rows << "/" << p.board.square_m;
  if (key.str() != plan_key_) {
    HAIR_ASSIGN_OR_RETURN(plan_, PlanCalibrationBoards(rig_, p));
    plan_key_ = key.str();
  }
  return &plan_;
}

Result<Scene> SimWorldScenes::SceneFor(const SimWorld& w) {
  if (w.board < 0) return base_;
  HAIR_ASSIGN_OR_RETURN(const std::vector<BoardPlacement>* plan, Plan(w.plan));
  if (size_t(w.board) >= plan->size())
    return InvalidArgument("board placement " + std::to_string(w.board) + " is not in the plan of " + std::to_string(plan->size()) + " placements");
  Scene s = MakeStudio();
  s.board = (*plan)[size_t(w.board)].board;
  return s;
}

}  // namespace hair::sim
