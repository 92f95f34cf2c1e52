// The fusion stage's I/O: a stored session's stations as fusion inputs, and the reconstruction
// folder's fused.ply, per-station clouds and fusion.json (DESIGN §5).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/io/rig_calibration.h"
#include "server/fusion/fuse.h"

namespace hair::pipeline {

// Debian opencv-data's frontal face cascade.
inline constexpr const char* kDefaultFaceCascade = "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";

struct FusionInputs {
  std::vector<fusion::StationInput> stations;
  std::vector<std::string> skipped;  // "station 3: <reason>" for stations the manifest marks missing
  std::string session_name;
};

// Loads every present station of a hair session (depth, Kinect RGB, and a reader for the region
// of dslr.jpg that fusion asks for). A calibration session, a session without any station, or
// an unreadable file is an error that names it.
Result<FusionInputs> LoadFusionInputs(const std::filesystem::path& session_dir, int threads = 2);

// Reads a face cascade file for FusionOptions::face_cascade_xml.
Result<std::string> ReadFaceCascade(const std::filesystem::path& path);

// fusion.json: options that matter, every step's counts, the pairs, the decision and times.
std::string FusionSummaryJson(const fusion::FusionResult& result, const FusionInputs& inputs);

// Writes <out>/fused.ply (binary), <out>/station-<n>.ply (rig frame, DSLR colour where seen),
// <out>/fusion.json and <out>/rig-fused.yaml (the rig with the poses fusion used). Each file is
// written atomically; the folder is created if needed.
Status WriteFusionOutputs(const std::filesystem::path& out_dir, const fusion::FusionResult& result, const FusionInputs& inputs);

}  // namespace hair::pipeline
