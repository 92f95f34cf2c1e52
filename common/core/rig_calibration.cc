#include "common/core/rig_calibration.h"

namespace hair {

const StationCalibration* RigCalibration::Station(int id) const {
  for (const auto& s : stations)
    if (s.station_id == id) return &s;
  return nullptr;
}

}  // namespace hair
