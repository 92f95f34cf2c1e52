// hair-eval's parts that its files share: the output (one JSON object with --json, else a
// line for a person) and the commands hair_eval_rig.cc and hair_eval_photos.cc hold. A tool's
// private header.
#pragma once

#include <nlohmann/json.hpp>
#include <cstdint>
#include <string>

#include "common/core/status.h"

namespace hair::tools::eval_cli {

// --json: print one JSON object (set by the command line).
extern bool g_json;

// The failure (exit status 2) and the result, each as --json asks.
int Fail(const Status& s);
void Print(const nlohmann::json& j, const std::string& brief);

// hair-eval realism: issue 12's statistics per station of a session on its true DSLR hair masks
// (session_dir, truth_dir), or of one photo and its mask (image, mask); the style's targets when
// the style is known (or read from the truth); with `check` a missed target exits 1.
int Realism(const std::string& session_dir, const std::string& truth_dir, const std::string& image, const std::string& mask, std::string style,
            bool check);

// hair-eval calibration: each station's pose against the truth, the frames joined at `reference`;
// with fusion_json (hair-fuse's fusion.json for this estimate), also the error with the move along
// each station's weakest direction taken out.
int Calibration(const std::string& est_path, const std::string& truth_path, int reference, const std::string& fusion_json);

// hair-eval perturb-rig: a copy of `in` with every station but the reference turned by
// rotation_deg about a random axis through its origin and moved translation_mm (seeded).
int PerturbRig(const std::string& in, const std::string& out, int reference, double rotation_deg, double translation_mm, uint64_t seed);

// hair-eval mask: IoU, precision and recall of a mask against the true mask.
int MaskScoreCommand(const std::string& mask_path, const std::string& truth_path);

}  // namespace hair::tools::eval_cli
