#include "common/sim/board.h"

#include <cmath>

namespace hair::sim {

Status BoardOptions::Validate() const {
  if (cols < 3 || rows < 3 || cols > 30 || rows > 30) return InvalidArgument("board: cols and rows must be 3..30 inner corners");
  if (cols % 2 == rows % 2)
    return InvalidArgument("board: one of cols and rows must be odd and the other even, so the pattern has no 180-degree symmetry");
  if (square_m < 0.005 || square_m > 0.2) return InvalidArgument("board: square_m must be 5 mm..200 mm");
  if (margin_m < 0 || margin_m > 0.2) return InvalidArgument("board: margin_m must be 0..0.2 m");
  return Status::Ok();
}

std::vector<Eigen::Vector3d> Board::CornersInBoard() const {
  std::vector<Eigen::Vector3d> c;
  for (int j = 0; j < options.rows; ++j)
    for (int i = 0; i < options.cols; ++i) c.emplace_back(i * options.square_m, j * options.square_m, 0.0);
  return c;
}

std::vector<Eigen::Vector3d> Board::CornersInRig() const {
  std::vector<Eigen::Vector3d> c = CornersInBoard();
  for (auto& p : c) p = rig_from_board * p;
  return c;
}

Eigen::Vector4d Board::Extent() const {
  double s = options.square_m, m = options.margin_m;
  return {-s - m, options.cols * s + m, -s - m, options.rows * s + m};
}

Eigen::Vector3d Board::CentreInRig() const {
  Eigen::Vector4d e = Extent();
  return rig_from_board * Eigen::Vector3d(0.5 * (e[0] + e[1]), 0.5 * (e[2] + e[3]), 0.0);
}

double Board::Albedo(double x, double y) const {
  Eigen::Vector4d e = Extent();
  if (x < e[0] || x > e[1] || y < e[2] || y > e[3]) return 0.0;
  double s = options.square_m;
  // Squares run from -s to cols*s; outside them is the white margin.
  if (x < -s || x > options.cols * s || y < -s || y > options.rows * s) return 1.0;
  int a = int(std::floor(x / s)), b = int(std::floor(y / s));
  return ((a + b) & 1) ? 1.0 : 0.0;
}

}  // namespace hair::sim
