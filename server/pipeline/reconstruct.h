// The batch controller (issue 14, DESIGN §5-6): one hair session and its rig calibration in, a
// reconstruction folder out. Runs the stages fuse, strands, export, render, accuracy and report in
// order, caches each stage's outputs under a key of its inputs and options, and writes nothing
// half-done: the input is checked before the first stage, and a stage's files reach the folder
// only when the stage succeeded.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/fusion/fuse.h"
#include "server/pipeline/fuse_session.h"
#include "server/pipeline/reconstruct_events.h"
#include "server/pipeline/strand_session.h"

namespace hair::pipeline {

// The stage name the checks before the first stage report their errors under.
inline constexpr const char* kValidateStage = "validate";

struct ReconstructOptions {
  // The hair session folder (manifest.json, station-<n>/).
  std::filesystem::path session;
  // The rig calibration YAML (hair-calibrate's rig).
  std::filesystem::path calibration;
  // The reconstruction folder; every output goes into it, flat (DESIGN §5). Created after the checks.
  std::filesystem::path out_dir;
  // The operator's strand annotation file (v1); empty: automatic 2D strands.
  std::filesystem::path annotations;
  // "preview" (a few children, a small fast render) or "full" (350 children per guide).
  std::string quality = "preview";
  // Hair dynamics, gravity and a head turn, rendered as a short animation (§5.2.3).
  bool simulate = false;
  // The render stage runs Blender; false skips it (no Blender, fast tests), and the report says so.
  bool render = true;
  // The Blender binary the render stage runs.
  std::string blender_executable = "blender";
  // Width of each station's render, px (0: the quality's default; else 16..8192).
  int render_width_px = 0;
  // Cycles samples per pixel (0: the quality's default; else 1..4096).
  int samples = 0;
  // The simulator's truth/<session> folder; empty: no accuracy stage.
  std::filesystem::path truth_dir;
  // Rerun every stage, whatever the cache holds.
  bool force = false;
  // A station the manifest marks missing, or one the rig has and the session lacks, is left out
  // instead of being an error.
  bool allow_missing_stations = false;
  // Debian opencv-data's face cascade, for fusion's face box.
  std::filesystem::path face_cascade = kDefaultFaceCascade;
  // The fusion stage's options (face_cascade_xml is read from face_cascade).
  fusion::FusionOptions fusion;
  // The strand stage's options (annotations and progress are the controller's).
  StrandSessionOptions strands;
  Status Validate() const;
};

// One stage of a run, as summary.json lists it.
struct ReconstructStageReport {
  std::string name;
  int index = 0;          // 1-based among this run's stages
  bool reused = false;    // taken from the cache, not run
  bool ran = false;       // false for the stages after a failure
  std::string key;        // the stage's cache key (sha256 hex)
  double time_s = 0;      // this run's time; a reused stage's check of its outputs
  double run_time_s = 0;  // the time the stage took when it ran (this run or the cached one)
  Termination termination = Termination::kNotRun;
  std::string message;
  std::string why_rerun;             // why the cache could not be used ("no cache entry", "key changed", ...)
  nlohmann::json summary;            // the stage's own summary JSON
  std::vector<std::string> outputs;  // files it wrote, relative to the folder
};

struct ReconstructSummary : StageSummary {
  std::vector<ReconstructStageReport> stages;
  std::vector<std::string> reused;  // names of the reused stages, in order
  std::string failed_stage;         // the stage that failed or was cancelled; empty when the run finished
  std::string BriefReport() const;
};

struct ReconstructResult {
  std::filesystem::path out_dir;
  std::filesystem::path summary_path;  // out_dir/summary.json
  ReconstructSummary summary;
};

// How a run tells its caller where it is. Each may be empty. on_progress returns false to cancel
// the running stage; it is also asked (fraction 0) before each stage starts.
struct ReconstructObserver {
  std::function<void(const ReconstructEvent&)> on_stage;     // kind kStage
  std::function<bool(const ReconstructEvent&)> on_progress;  // kind kProgress
};

// The stages this run has, in order: fuse, strands, export, render (unless !render), accuracy
// (with a truth_dir), report.
std::vector<std::string> ReconstructStageNames(const ReconstructOptions& options);

// Runs the reconstruction. An error's message starts "stage <name>: " (see ErrorStage); a
// cancelled run is a kCancelled status. Past the checks, summary.json is written also on failure.
Result<ReconstructResult> Reconstruct(const ReconstructOptions& options, const ReconstructObserver& observer = {});

// The stage named at the start of an error from Reconstruct ("stage fuse: ..." -> "fuse"), or
// "validate" when none is.
std::string ErrorStage(const Status& status);

// summary.json as Reconstruct writes it.
nlohmann::json ReconstructSummaryJson(const ReconstructOptions& options, const ReconstructSummary& summary);

}  // namespace hair::pipeline
