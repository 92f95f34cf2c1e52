#include "server/calib/board_views.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace hair::calib {

Status BoardSpec::Validate() const {
  if (cols < 3 || rows < 3 || cols > 60 || rows > 60) return InvalidArgument("board must have 3..60 inner corners each way, got " + std::to_string(cols) + "x" + std::to_string(rows));
  if (cols == rows) return InvalidArgument("a square board (" + std::to_string(cols) + "x" + std::to_string(rows) + ") is ambiguous under rotation; use unequal corner counts such as 9x6");
  if (!(square_m > 0.001 && square_m < 1)) return InvalidArgument("square side must be 1 mm..1 m, got " + std::to_string(square_m) + " m");
  return Status::Ok();
}

std::vector<Eigen::Vector3d> BoardSpec::ObjectPoints() const {
  std::vector<Eigen::Vector3d> p;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) p.emplace_back(c * square_m, r * square_m, 0);
  return p;
}

Result<BoardSpec> BoardSpec::Parse(const std::string& s, double square_m) {
  BoardSpec b;
  char x = 0;
  if (std::sscanf(s.c_str(), "%d%c%d", &b.cols, &x, &b.rows) != 3 || (x != 'x' && x != 'X'))
    return InvalidArgument("board '" + s + "': expected COLSxROWS inner corners, e.g. 9x6");
  b.square_m = square_m;
  HAIR_RETURN_IF_ERROR(b.Validate());
  return b;
}

BoardView DetectBoard(const std::string& name, const uint8_t* gray, int width, int height, const BoardSpec& board) {
  BoardView v;
  v.name = name;
  v.width = width;
  v.height = height;
  cv::Mat img(height, width, CV_8U, const_cast<uint8_t*>(gray));
  const cv::Size pattern(board.cols, board.rows);
  // Search at about 1280 px across; refine at full size.
  const double scale = std::min(1.0, 1280.0 / std::max(width, height));
  cv::Mat search = img;
  if (scale < 1) cv::resize(img, search, cv::Size(), scale, scale, cv::INTER_AREA);
  std::vector<cv::Point2f> c;
  // The sector-based detector first: it finds small and turned boards the classic one misses;
  // then the classic one, which does better on dark, noisy IR images. FAST_CHECK turns images
  // without a board away in milliseconds instead of seconds.
  if (!cv::findChessboardCornersSB(search, pattern, c, cv::CALIB_CB_NORMALIZE_IMAGE) &&
      !cv::findChessboardCorners(search, pattern, c, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK)) {
    v.problem = "no " + std::to_string(board.cols) + "x" + std::to_string(board.rows) + " chessboard found";
    return v;
  }
  for (auto& p : c) p = (p + cv::Point2f(0.5f, 0.5f)) * float(1 / scale) - cv::Point2f(0.5f, 0.5f);
  // The refinement window: under half a square, in full-size pixels.
  double square_px = 1e9;
  for (int r = 0; r < board.rows; ++r)
    for (int k = 0; k + 1 < board.cols; ++k) square_px = std::min(square_px, double(cv::norm(c[size_t(r * board.cols + k + 1)] - c[size_t(r * board.cols + k)])));
  if (square_px < 6) {
    v.problem = "squares only " + std::to_string(int(square_px)) + " px across; move the board closer";
    return v;
  }
  const int win = std::clamp(int(square_px * 0.4), 3, 15);
  cv::cornerSubPix(img, c, cv::Size(win, win), cv::Size(-1, -1), cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 60, 1e-3));
  const double margin = 2.0 + win;
  for (const auto& p : c)
    if (p.x < margin || p.y < margin || p.x > width - 1 - margin || p.y > height - 1 - margin) {
      v.problem = "corners within " + std::to_string(int(margin)) + " px of the image edge";
      return v;
    }
  // A consistent order: the first corner nearer the image's top-left than the last, so that a
  // board reported from the far end is not taken as turned by 180 degrees between cameras.
  if (c.front().x + c.front().y > c.back().x + c.back().y) std::reverse(c.begin(), c.end());
  for (const auto& p : c) v.corners.emplace_back(p.x, p.y);
  v.found = true;
  return v;
}

}  // namespace hair::calib
