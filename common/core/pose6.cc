#include "common/core/pose6.h"

namespace hair {

Pose6 ToPose6(const RigidTransform& t) {
  const Eigen::AngleAxisd aa(t.rotation);
  const Eigen::Vector3d w = aa.angle() * aa.axis();
  return {w.x(), w.y(), w.z(), t.translation.x(), t.translation.y(), t.translation.z()};
}

RigidTransform FromPose6(const Pose6& p) {
  const Eigen::Vector3d w(p[0], p[1], p[2]);
  const double angle = w.norm();
  const Eigen::Quaterniond q = angle < 1e-15 ? Eigen::Quaterniond::Identity() : Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle));
  return RigidTransform(q, Eigen::Vector3d(p[3], p[4], p[5]));
}

}  // namespace hair
