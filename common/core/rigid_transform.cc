#include "common/core/rigid_transform.h"

#include <algorithm>
#include <cmath>

#include "common/core/units.h"

namespace hair {

RigidTransform RigidTransform::FromMatrix(const Eigen::Matrix4d& m) {
  return RigidTransform(Eigen::Matrix3d(m.topLeftCorner<3, 3>()), Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

Eigen::Matrix4d RigidTransform::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = R();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

RigidTransform RigidTransform::Inverse() const {
  Eigen::Quaterniond qi = rotation.conjugate();
  return RigidTransform(qi, -(qi * translation));
}

RigidTransform RigidTransform::operator*(const RigidTransform& other) const {
  return RigidTransform(rotation * other.rotation, rotation * other.translation + translation);
}

double RigidTransform::RotationAngleDeg() const {
  double w = std::clamp(std::abs(rotation.normalized().w()), 0.0, 1.0);
  return RadToDeg(2.0 * std::acos(w));
}

PoseError ComparePoses(const RigidTransform& a, const RigidTransform& b) {
  PoseError e;
  e.rotation_deg = (a.Inverse() * b).RotationAngleDeg();
  e.translation_m = (a.translation - b.translation).norm();
  return e;
}

}  // namespace hair
