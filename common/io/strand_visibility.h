// The simulator's truth/<session>/visibility.json: per station, per true strand, per point,
// whether the point is visible (seen by that station's camera, nothing more than 3 mm in front).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair {

// Station id -> per true strand (in strands.hair order) -> per point, 1 visible, 0 hidden.
using StrandVisibility = std::map<int, std::vector<std::vector<uint8_t>>>;

// The JSON form: {"station-N": {"strands": ["0110...", ...], ...}, ...}; other keys are ignored.
Result<StrandVisibility> ParseStrandVisibility(const std::string& json_text, const std::string& where);
Result<StrandVisibility> ReadStrandVisibility(const std::filesystem::path& path);

}  // namespace hair
