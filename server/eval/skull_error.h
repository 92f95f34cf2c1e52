// Skull error (DESIGN §7): a fitted skull's centre and radius against the simulated head's.
//
// The truth's head is the ellipsoid the simulator fits to its head mesh's cranium (common/sim/head.h:
// Head::centre_m, Head::semi_axes_m): the part above the ears, the surface hair roots are snapped
// to. Its centre is the rig origin for the ICT mesh head and for the ellipsoid head alike;
// hair-sim writes it to truth/<session>/scene.json as "head_centre_m" and "head_semi_axes_m".
// A sphere is compared with it through the sphere of the ellipsoid's mean semi-axis (the radius
// the simulator's own hair placement uses for it).
#pragma once

#include <Eigen/Core>

namespace hair::eval {

struct TruthHead {
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();                  // rig frame
  Eigen::Vector3d semi_axes_m = Eigen::Vector3d(0.078, 0.105, 0.098);  // along the rig's X, Y, Z
  double radius_m() const { return semi_axes_m.mean(); }
};

struct SkullError {
  Eigen::Vector3d centre_offset_m = Eigen::Vector3d::Zero();  // fitted minus true centre
  double centre_error_m = 0;                                  // its length
  double radius_error_m = 0;                                  // fitted minus true radius (signed)
  Eigen::Vector3d axes_error_m = Eigen::Vector3d::Zero();     // an ellipsoid's semi-axes minus the truth's
};

// A sphere against the truth's head.
SkullError CompareSkullSphere(const Eigen::Vector3d& centre_m, double radius_m, const TruthHead& truth);
// An axis-aligned ellipsoid against it (radius_error_m compares the mean semi-axes).
SkullError CompareSkullEllipsoid(const Eigen::Vector3d& centre_m, const Eigen::Vector3d& semi_axes_m, const TruthHead& truth);

}  // namespace hair::eval
