// Hair for the simulator: procedural styles grown from scalp roots, or a strand file placed on the head.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/types.h"
#include "common/sim/head.h"

namespace hair::sim {

enum class HairStyle { kStraight, kWavy, kCurly };
Result<HairStyle> ParseHairStyle(const std::string& name);
const char* HairStyleName(HairStyle style);

struct HairOptions {
  HairStyle style = HairStyle::kStraight;
  // Number of strands grown on the scalp, 1..200000.
  int num_strands = 3000;
  // Mean strand length, metres; each strand varies by +-20 %.
  double length_m = 0.22;
  // Distance between consecutive strand points, metres.
  double step_m = 0.0025;
  // Curl radius for curly hair and wave amplitude for wavy hair, metres.
  double curl_radius_m = 0.006;
  // Curl or wave period along the strand, metres.
  double curl_period_m = 0.035;
  // How fast gravity bends a strand down, 1/m (0 = stiff, 40 = limp).
  double droop_per_m = 22.0;
  // Hair fibre radius, metres (human hair is 20..60 um).
  double fibre_radius_m = 40e-6;
  // Each simulated strand stands for a wisp of the ~100k fibres of a real head; this is the wisp's
  // optical radius, metres, used for the coverage of a strand in the images.
  double wisp_radius_m = 0.35e-3;
  // Linear RGB albedo of the hair, 0..1.
  Eigen::Vector3d color{0.10, 0.06, 0.035};
  uint64_t seed = 1;
  Status Validate() const;
};

struct HairModel {
  std::vector<Strand> strands;  // rig frame, metres, root first
  // Per strand, parallel to strands, or empty: its linear RGB albedo (empty: `color` for all),
  // the clump it belongs to and the guide strand it was interpolated from (-1: it is a guide).
  std::vector<Eigen::Vector3f> strand_albedo;
  std::vector<int> clump;
  std::vector<int> guide;
  double fibre_radius_m = 40e-6;
  double wisp_radius_m = 0.35e-3;
  Eigen::Vector3d color{0.10, 0.06, 0.035};
  size_t NumPoints() const;
};

Result<HairModel> GrowHair(const Head& head, const HairOptions& options);

struct PlaceHairOptions {
  // Strand file units to metres (0.001 for files in millimetres, such as CT2Hair's).
  double scale_to_m = 0.001;
  // rig_from_file after scaling; when empty, roots are fitted to the scalp and the hair scaled to the head.
  std::optional<RigidTransform> rig_from_file;
  // Radius of one fibre and of the wisp a simulated strand stands for, metres (fibre <= wisp <= 1 cm).
  double fibre_radius_m = 40e-6;
  double wisp_radius_m = 0.35e-3;
  // Linear RGB albedo of the hair, each channel 0..1.
  Eigen::Vector3d color{0.10, 0.06, 0.035};
  Status Validate() const;
};
// Places loaded strands (file frame assumed y-up, face towards +z) on the head.
Result<HairModel> PlaceHair(const Head& head, std::vector<Strand> strands, const PlaceHairOptions& options);

}  // namespace hair::sim
