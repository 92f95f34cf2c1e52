// The chessboard calibration target: geometry, pose and its analytic, box-filtered pattern.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/core/rigid_transform.h"
#include "common/core/status.h"

namespace hair::sim {

struct BoardOptions {
  // Inner corners along the board's x and y axes (OpenCV pattern size).
  int cols = 9;
  int rows = 6;
  // Square side, metres.
  double square_m = 0.04;
  // White border around the squares, metres.
  double margin_m = 0.03;
  Status Validate() const;
};

// Board frame: origin at the first inner corner, x along a row of corners, y down the columns,
// z into the board (OpenCV's object-point convention). The printed side faces -z.
struct Board {
  BoardOptions options;
  RigidTransform rig_from_board;

  // Inner corners in the board frame, row-major (x fastest), as OpenCV orders them.
  std::vector<Eigen::Vector3d> CornersInBoard() const;
  std::vector<Eigen::Vector3d> CornersInRig() const;
  // Outer rectangle in board coordinates: [xmin, xmax] x [ymin, ymax].
  Eigen::Vector4d Extent() const;
  Eigen::Vector3d CentreInRig() const;
  // Reflectance (0 black .. 1 white) at board point (x, y); 0 off the board.
  double Albedo(double x, double y) const;
};

}  // namespace hair::sim
