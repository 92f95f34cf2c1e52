// Connection analysis between strand segments (thesis §4.3.2-4.3.3): piece/reference
// classification (4.5), the two-way selection with the connection weight (4.12), and the points
// interpolated across the gap, D, E and C (4.13)-(4.17). Inputs are 3D strands, root to tip, in
// the rig frame (+Y up), metres: the lifted strands of one view or of all views.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/hair/types.h"

namespace hair::strands {

enum class PieceClassification {
  kAuto,    // kSkull when a skull is given, else kHeight
  kSkull,   // a reference's root lies on the scalp (within scalp_distance_m of the skull sphere)
  kHeight,  // (4.5): a reference's root is higher than the mean root height minus height_delta_m
  kNone,    // no classes: any strand's root may join any other strand's tip (never in a loop)
};
const char* PieceClassificationName(PieceClassification c);

struct ConnectionOptions {
  // How references (strands grown from the scalp) are told from pieces (segments below an
  // occlusion). kNone by default: on cut truth strands (strand_curves_bench) it made more right
  // connections and missed fewer than (4.5) or the skull, which take pieces of hair lying on the
  // head, or hanging high, for references that can never be joined.
  PieceClassification classification = PieceClassification::kNone;
  // (4.5)'s floating parameter delta, metres (>= 0).
  double height_delta_m = 0.03;
  // kSkull: a root this close to the skull sphere's surface (either side) is on the scalp, metres (> 0).
  double scalp_distance_m = 0.015;
  // (4.12)'s coefficients on the slope, distance and curvature terms (>= 0, not all 0); units
  // rad, m and 1/m, so that each term is dimensionless. The distance term leads: on noisy ends
  // (1 mm) slope and curvature say less than where the ends are (strand_curves_bench).
  double alpha_rad = 0.01;
  double beta_m = 0.02;
  double gamma_per_m = 1.0;
  // Added to (4.12)'s three denominators so that equal slopes, touching ends or equal curvatures
  // give a finite weight (the thesis divides by them bare): rad, m, 1/m (> 0).
  double slope_floor_rad = 0.02;
  double distance_floor_m = 0.001;
  double curvature_floor_per_m = 2.0;
  // true: the thesis's plane measures in (4.12), the slope angle and curvature (4.6) of the X-Y
  // projection; false: the 3D angle between the ends' directions and the 3D curvature (4.7).
  bool plane_weight = false;
  // Distance gate: a tip and a root farther apart than this are never joined, metres (> 0). 10 mm:
  // on the simulated sessions' automatic strands, under 3 % (curly) to 21 % (wavy) of the joins
  // made at 35 mm and 50 deg were right, and each wrong join lays a bridge of fill points where no
  // hair is; a long gap's join is a guess the ends' directions cannot support.
  double max_gap_m = 0.010;
  // Angle gate: the tip's direction and the root's (continued) direction differ by at most this,
  // degrees (0, 180]. Wavy hair turns 25-40 deg across a 15 mm gap and 1 mm of noise adds ~20
  // deg to each end: 50 deg missed fewest right joins for the fewest wrong on cut truth strands
  // (strand_curves_bench), but on traced strands the wrong joins dominate (see max_gap_m): 30 deg.
  double max_angle_deg = 30;
  // Angle gate on the gap: the chord from tip to root differs from either end's direction by at
  // most this, degrees (0, 180]; checked only for gaps of at least min_chord_m (metres, >= 0),
  // whose direction the noise on the points does not swamp.
  double max_offset_deg = 50;
  double min_chord_m = 0.004;
  // End directions and curvatures are measured over this much of each end, metres (> 0): 10 mm
  // beat 4, 6 and 15 mm on 1 mm noise (strand_curves_bench).
  double end_window_m = 0.010;
  // After D, C, E, the gap is filled with points this far apart from a spline through the joined
  // ends and D, C, E, metres (0 = D, C, E only, as the thesis; >= 0).
  double fill_step_m = 0.002;
  // Selection rounds at most (>= 1); each confirms at least one connection while any is possible.
  int max_rounds = 1000;
  Status Validate() const;
};

// Strand `from`'s tip joined to strand `to`'s root (indices into the input).
struct Connection {
  int from = -1;
  int to = -1;
  double weight = 0;     // (4.12)
  double gap_m = 0;      // tip to root (4.11)
  double angle_deg = 0;  // between the two ends' directions
  int round = 0;         // selection round that confirmed it, from 1
};

// Table 5 (strands before and after connection analysis) and what the gates turned down.
struct ConnectionSummary : StageSummary {
  size_t strands_before = 0, strands_after = 0;
  size_t references = 0, pieces = 0;
  size_t degenerate = 0;  // fewer than 2 distinct points: passed through, never joined
  size_t connections = 0;
  size_t candidate_pairs = 0;       // tip-root pairs that passed both gates
  size_t rejected_by_distance = 0;  // pieces with no tip within max_gap_m
  size_t rejected_by_angle = 0;     // pieces whose tips in reach all failed an angle gate
  size_t pieces_unconnected = 0;    // pieces (kNone: strands) in no connection at the end
  int rounds = 0;
  std::string BriefReport() const;
};

struct ConnectionResult {
  std::vector<Strand> strands;
  // Per output strand, the input strands that make it, root to tip.
  std::vector<std::vector<int>> sources;
  std::vector<Connection> connections;
  // Per input strand: classified as a reference.
  std::vector<bool> reference;
  ConnectionSummary summary;
};

// The selection (§4.3.3 steps 1-4): every free piece picks the available chain tail it has the
// highest weight with; a tail picked by several keeps the highest; those links are confirmed. We
// depart from the thesis in three places: only pairs inside both gates are candidates, so a piece
// may stay unconnected; a piece once joined continues its reference, so its own tip can take a
// further piece in a later round (a strand split twice comes back whole); and by default there are
// no classes (kNone): every tip is a tail and every root a piece's head, and a link that would
// close a loop is never made. Rounds repeat until no piece can pick.
// Errors: invalid options, a non-finite point, or kSkull without a skull.
Result<ConnectionResult> ConnectPieces(const ConnectionOptions& options, const std::vector<Strand>& pieces, const std::optional<Sphere>& skull);

}  // namespace hair::strands
