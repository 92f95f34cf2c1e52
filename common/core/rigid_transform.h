// RigidTransform: a rotation and translation named target_from_source (STYLE: Names).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace hair {

struct RigidTransform {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  RigidTransform() = default;
  RigidTransform(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) : rotation(q.normalized()), translation(t) {}
  RigidTransform(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) : rotation(Eigen::Quaterniond(r).normalized()), translation(t) {}
  static RigidTransform FromMatrix(const Eigen::Matrix4d& m);

  Eigen::Matrix3d R() const { return rotation.toRotationMatrix(); }
  Eigen::Matrix4d Matrix() const;
  RigidTransform Inverse() const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  RigidTransform operator*(const RigidTransform& other) const;

  // Angle of the rotation, degrees.
  double RotationAngleDeg() const;
};

// Rotation angle of a.Inverse() * b in degrees and translation difference in metres.
struct PoseError {
  double rotation_deg = 0;
  double translation_m = 0;
};
PoseError ComparePoses(const RigidTransform& a, const RigidTransform& b);

}  // namespace hair
