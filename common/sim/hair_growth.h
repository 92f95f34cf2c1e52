// Hair for the simulator, made as production grooms are: a few guide strands (grown procedurally
// from scalp roots, or loaded from a strand file and placed on the head) and many children
// interpolated around them. A child's root lies on the scalp near its guide's; its shape is the
// guide's, moved to its root and pulled back toward the guide along its length (the clump
// profile), so that neighbours in a clump wave and curl together and hair flows in wisps. Frizz,
// a few flyaways and per-strand length and colour variation are added per child.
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

// How children are made around their guides; shared by grown and placed hair.
struct ClumpOptions {
  // Clump radius on the scalp, metres: a child's root is a uniform scalp sample within this
  // distance of a guide's root, and it joins the clump of the nearest guide (0.5 mm..0.1 m; 0 =
  // auto: 1.5x the mean guide spacing sqrt(scalp area / guides), which covers the whole scalp).
  double clump_radius_m = 0;
  // Pull of a child toward its guide at the tip, 0..1 (0: the guide's shape moved to the child's
  // root, 1: the tip meets the guide's); the root is never pulled.
  double clump_tip = 0.8;
  // Clump profile exponent, 0.1..10: the pull at arc fraction s (0 root, 1 guide tip) is
  // clump_tip * s^clump_exponent; below 1 the clump closes soon after the root.
  double clump_exponent = 0.7;
  // Frizz: smooth random displacement of each child, metres at the tip (0..1 cm), growing as s^2.
  double frizz_m = 0.0006;
  // Fraction of children that are flyaways (0..1): not pulled into the clump, drifting away from it.
  double flyaway_fraction = 0.01;
  // How far a flyaway drifts from its clump by the tip, metres (0..0.2).
  double flyaway_m = 0.025;
  // Per-strand length variation: a child is its guide's length x (1 +- this), uniform (0..0.5).
  double length_variation = 0.1;
  // Per-strand brightness variation: sigma of the lognormal factor on `color`, half shared by the
  // clump and half the strand's own (0..1; 0.08 = about 8 %).
  double brightness_sigma = 0.08;
  // Per-strand hue variation: sigma of the lognormal red/blue tilt of the albedo (0..0.5).
  double hue_sigma = 0.03;
  Status Validate() const;
};

struct HairOptions {
  HairStyle style = HairStyle::kStraight;
  // Number of strands rendered, guides and children together, 1..200000 (a full head is ~30000).
  int num_strands = 3000;
  // Strands per clump, the guide included, 1..10000 (1: every strand is a guide); the head has
  // ceil(num_strands / strands_per_guide) guides.
  int strands_per_guide = 20;
  // Children around the guides.
  ClumpOptions clumps;
  // Mean strand length, metres; each guide varies by +-clumps.length_variation and each child
  // by as much again around its guide.
  double length_m = 0.22;
  // Distance between consecutive strand points, metres.
  double step_m = 0.0025;
  // Curly hair: the radius of the coil, metres (0..0.05), and its period along the strand, metres
  // (>= 5 mm). Every child shares its guide's phase and amplitude.
  double curl_radius_m = 0.006;
  double curl_period_m = 0.035;
  // Wavy hair: the amplitude of the wave, metres (0..0.05), and its period per metre of drop,
  // metres (>= 5 mm). Real waves are long and shallow (5..10 cm); short deep ones read as a crimp.
  double wave_amplitude_m = 0.006;
  double wave_period_m = 0.08;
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

// Guides combed back and down, drooping under gravity and kept off the head, waved or curled
// per clump; then their children. Strands [0, guides) of the model are the guides.
Result<HairModel> GrowHair(const Head& head, const HairOptions& options);

struct PlaceHairOptions {
  // Strand file units to metres (0.001 for files in millimetres, such as CT2Hair's).
  double scale_to_m = 0.001;
  // rig_from_file after scaling; when empty, roots are fitted to the scalp and the hair scaled to the head.
  std::optional<RigidTransform> rig_from_file;
  // Without rig_from_file: the file's up and face directions (any length, not parallel), turned
  // to the rig's +Y and +Z. CT2Hair files such as Bangs_100.hair are +X up, face towards -Y.
  Eigen::Vector3d file_up{0, 1, 0};
  Eigen::Vector3d file_front{0, 0, 1};
  // Radius of one fibre and of the wisp a simulated strand stands for, metres (fibre <= wisp <= 1 cm).
  double fibre_radius_m = 40e-6;
  double wisp_radius_m = 0.35e-3;
  // Linear RGB albedo of the hair, each channel 0..1.
  Eigen::Vector3d color{0.10, 0.06, 0.035};
  // The loaded strands are the guides; children interpolated around each, 0..10000 (0: only the
  // loaded strands). The model holds guides x (1 + children_per_guide) strands, at most 200000;
  // the default makes a full head of the 100 strands of a CT2Hair subset.
  int children_per_guide = 200;
  // Children around the guides.
  ClumpOptions clumps;
  uint64_t seed = 1;
  Status Validate() const;
};
// Places loaded strands on the head as guides, and
// grows children around them. Strands [0, guides) of the model are the loaded ones, in order.
Result<HairModel> PlaceHair(const Head& head, std::vector<Strand> strands, const PlaceHairOptions& options);

}  // namespace hair::sim
