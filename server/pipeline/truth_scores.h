// A reconstruction's files scored against the simulator's truth/<session> (DESIGN §7): the file
// side of server/eval, shared by hair-eval and the accuracy stage (accuracy_session.h) so that
// both compute every figure the same way.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/rig_calibration.h"
#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/types.h"
#include "server/eval/connection_accuracy.h"
#include "server/eval/mask_metrics.h"
#include "server/eval/skull_error.h"
#include "server/eval/strand_metrics.h"
#include "server/eval/surface_distance.h"

namespace hair::pipeline {

// The truth's rig.yaml of a session's truth folder: truth/<session>/../rig.yaml.
std::filesystem::path TruthRigOf(std::filesystem::path truth_dir);

// The rigid move from an estimated calibration's rig frame into the truth's, through station 1
// (a calibration's rig frame is its own choice; station 1's pose ties the two). Error: either
// calibration lacks station 1.
Result<RigidTransform> TruthFromEstimate(const RigCalibration& estimate, const RigCalibration& truth);
// The same from the two YAML files.
Result<RigidTransform> TruthFromEstimate(const std::filesystem::path& calibration, const std::filesystem::path& truth_rig);

void MoveStrands(const RigidTransform& target_from_source, std::vector<Strand>* strands);
void MoveCloud(const RigidTransform& target_from_source, PointCloud* cloud);

// The true solid surfaces and hair of truth_dir: head.ply, body.ply (where the truth has one) and
// strands.hair. `parts` names those found ("head", "body", "hair"). Error: an unreadable file, named.
struct TrueScene {
  eval::TrueSurface surface;  // its strands are the true strands, truth frame, metres
  std::vector<std::string> parts;
};
Result<TrueScene> LoadTrueScene(const std::filesystem::path& truth_dir);

// The truth's head from truth_dir/scene.json ("head_centre_m", "head_semi_axes_m").
Result<eval::TruthHead> LoadTruthHead(const std::filesystem::path& truth_dir);

// A cloud (already in the truth frame) against the true surface, as "hair-eval cloud" prints it.
nlohmann::json CloudScoreJson(const eval::SurfaceDistanceSummary& s);

// Strands against all true strands and, with a visibility file, against the true points visible
// from at least one station (each true strand's visible runs).
struct StrandScores {
  eval::StrandMetricsSummary all;
  std::optional<eval::StrandMetricsSummary> visible;
  size_t stations = 0, truth_points = 0, visible_points = 0, lone_visible_points = 0, visible_runs = 0;
  std::string BriefReport() const;
};
// `visibility_json` empty: only against all. Error: a visibility file that does not fit the truth.
Result<StrandScores> ScoreStrands(const std::vector<Strand>& estimate, const std::vector<Strand>& truth,
                                  const std::filesystem::path& visibility_json);
// One summary's counts and scores (estimate/truth strands and points, scores[] of distance_mm,
// angle_deg, precision, recall, f1).
nlohmann::json StrandMetricsJson(const eval::StrandMetricsSummary& s);

// skull.json's fits ("thesis", "robust", "scalp": spheres; "ellipsoid") against the true head;
// centres are moved by truth_from_estimate first. Result: per fit centre_error_mm and
// radius_error_mm (the ellipsoid also axes_error_mm), and truth_radius_m.
struct SkullScore {
  std::string fit;  // "thesis", "robust", "scalp", "ellipsoid"
  eval::SkullError error;
};
Result<std::vector<SkullScore>> ScoreSkullFile(const std::filesystem::path& skull_json, const eval::TruthHead& truth,
                                               const RigidTransform& truth_from_estimate);
nlohmann::json SkullScoresJson(const std::vector<SkullScore>& scores, const eval::TruthHead& truth);

// The connection analysis of a reconstruction folder (strands.json's "lifted" pieces and
// connections.json) against the true strands, per view and over all views.
struct ConnectionScores {
  std::vector<std::pair<int, eval::ConnectionAccuracySummary>> views;  // station, its figures
  size_t made = 0, right = 0, should = 0, missed = 0;
  double right_share = 0, missed_share = 0;
  std::string BriefReport() const;
};
Result<ConnectionScores> ScoreConnections(const std::filesystem::path& recon_dir, const std::vector<Strand>& truth,
                                          const RigidTransform& truth_from_estimate);
nlohmann::json ConnectionScoresJson(const ConnectionScores& scores);

// Two mask images (PNG/PBM/JPEG, non-zero = hair) of one size. Error: unreadable, or of different sizes (both named).
Result<eval::MaskScore> ScoreMaskFiles(const std::filesystem::path& mask, const std::filesystem::path& truth, int* width = nullptr,
                                       int* height = nullptr);
nlohmann::json MaskScoreJson(const eval::MaskScore& s);

}  // namespace hair::pipeline
