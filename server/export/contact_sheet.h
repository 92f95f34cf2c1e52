// Contact sheet: one PNG with each station's depth, Kinect RGB and DSLR views side by side.
#pragma once

#include <filesystem>

#include "common/core/status.h"

namespace hair {

struct ContactSheetOptions {
  // Height of each tile, pixels; widths follow each image's aspect ratio.
  int tile_height_px = 360;
  // Depth colour scale, metres: near and far ends of the colour map.
  double depth_near_m = 0.9;
  double depth_far_m = 1.5;
  // Tiles 16..4096 px high; 0 < depth_near_m < depth_far_m.
  Status Validate() const;
};

struct ContactSheetSummary {
  int stations = 0;
  int width_px = 0, height_px = 0;
};

// Reads a session folder and writes the sheet to out_png.
Result<ContactSheetSummary> WriteContactSheet(const std::filesystem::path& session_dir, const std::filesystem::path& out_png,
                                              const ContactSheetOptions& options);

}  // namespace hair
