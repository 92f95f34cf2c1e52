// hair-reconstruct's stage table (server/pipeline/reconstruct.h runs it): the checks before the
// first stage, and per stage its name, what its cache key covers and how it runs into a staging
// folder. Internal to the controller; the unit tests reach it to check the keys.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/io/session_store.h"
#include "server/pipeline/reconstruct.h"
#include "server/pipeline/stage_progress.h"

namespace hair::pipeline {

// What the checks found, for the stages and their keys.
struct ReconstructInputs {
  SessionManifest manifest;
  RigCalibration rig;
  std::string manifest_sha256;     // manifest.json's bytes; after VerifySession it stands for every file it lists
  std::string calibration_sha256;  // the calibration file's bytes
  std::string annotations_sha256;  // empty without annotations
  std::string face_cascade_xml, face_cascade_sha256;
  std::string blender_script_sha256;  // the shipped Blender script, with the render stage
  std::string truth_rig_sha256;       // truth_dir/../rig.yaml, the truth's rig, when it exists
  nlohmann::json truth_files;         // {relative path: sha256} of truth_dir; null without it
  std::vector<int> stations;          // the stations the run uses: present in the session and in the rig
  std::vector<std::string> left_out;  // "station 4: <why>" under allow_missing_stations
};

// How a stage ended, for summary.json and the cache.
struct StageOutcome {
  nlohmann::json summary;  // the stage's own summary JSON
  Termination termination = Termination::kConverged;
  std::string message;
};

struct StageSpec {
  std::string name;
  double weight = 1;           // its share of the overall progress, by how long it usually takes
  bool reads_folder = false;   // it reads and writes the folder: the staging folder starts as a copy of it
  bool reads_summary = false;  // the staging folder also gets summary.json of the stages so far (not an output)
  nlohmann::json options;      // the stage's options that its key covers
  // The sha256 of the inputs no upstream key covers.
  std::function<Result<nlohmann::json>(const ReconstructInputs&)> inputs;
  // Runs the stage, writing only into `staging`.
  std::function<Result<StageOutcome>(const ReconstructInputs&, const std::filesystem::path& staging, const StageProgress&)> run;
};

// Every check before the first stage; an error says what was wrong and what was expected.
Result<ReconstructInputs> ValidateReconstructInputs(const ReconstructOptions& options);

// The stages of this run, in order. The functions refer to `options`, which must outlive them.
std::vector<StageSpec> ReconstructStages(const ReconstructOptions& options);

// Every stage any run may have, in order.
const std::vector<std::string>& AllReconstructStageNames();

// The controller's options as summary.json records them.
nlohmann::json ControllerOptionsJson(const ReconstructOptions& options);

// "converged", ... back to the enum (kNotRun for anything else).
Termination ParseTermination(const std::string& name);

}  // namespace hair::pipeline
