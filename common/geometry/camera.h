// Pinhole camera with OpenCV's 5-parameter distortion: projection and back-projection (§3.1.2).
#pragma once

#include <Eigen/Core>
#include <optional>

#include "common/core/types.h"

namespace hair {

// Applies the distortion model to a normalized image point (x/z, y/z).
Eigen::Vector2d Distort(const Intrinsics& k, const Eigen::Vector2d& normalized);
// Inverts Distort by fixed-point iteration (converges for the mild lenses of a capture rig).
Eigen::Vector2d Undistort(const Intrinsics& k, const Eigen::Vector2d& distorted_normalized, int iterations = 20);

// Camera-frame point (OpenCV axes: x right, y down, z forward) to pixel, with distortion.
// Empty when the point is behind the camera.
std::optional<Eigen::Vector2d> Project(const Intrinsics& k, const Eigen::Vector3d& p_camera);
// Pixel and depth z (metres along the optical axis) to a camera-frame point, with undistortion.
Eigen::Vector3d Deproject(const Intrinsics& k, const Eigen::Vector2d& pixel, double z_m);
// Unit ray through a pixel.
Eigen::Vector3d PixelRay(const Intrinsics& k, const Eigen::Vector2d& pixel);

}  // namespace hair
