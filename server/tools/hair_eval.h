// hair-eval's parts that its two files share: the output (one JSON object with --json, else a
// line for a person) and the commands hair_eval_photos.cc holds. A tool's private header.
#pragma once

#include <nlohmann/json.hpp>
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

// hair-eval mask: IoU, precision and recall of a mask against the true mask.
int MaskScoreCommand(const std::string& mask_path, const std::string& truth_path);

}  // namespace hair::tools::eval_cli
