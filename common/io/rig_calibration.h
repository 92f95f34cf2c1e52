// Rig calibration file (DESIGN §5): the rig (common/core/rig_calibration.h) as one OpenCV
// FileStorage YAML for the whole sensor network.
#pragma once

#include <filesystem>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"

namespace hair {

Status WriteRigCalibration(const std::filesystem::path& path, const RigCalibration& rig);
Result<RigCalibration> ReadRigCalibration(const std::filesystem::path& path);

}  // namespace hair
