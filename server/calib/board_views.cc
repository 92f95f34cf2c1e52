#include "server/calib/board_views.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace hair::calib {

Status BoardSpec::Validate() const {
  if (cols < 3 || rows < 3 || cols > 60 || rows > 60)
    return InvalidArgument("board must have 3..60 inner corners each way, got " + std::to_string(cols) + "x" + std::to_string(rows));
  if (cols == rows)
    return InvalidArgument("a square board (" + std::to_string(cols) + "x" + std::to_string(rows) +
                           ") is ambiguous under rotation; use unequal corner counts such as 9x6");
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

CornerOrderBasis CanonicalCornerOrder(const BoardSpec& board, const std::function<double(const Eigen::Vector2d&)>& grey,
                                      std::vector<Eigen::Vector2d>* corners) {
  const int cols = board.cols, rows = board.rows;
  std::vector<Eigen::Vector2d>& c = *corners;
  if (cols < 2 || rows < 2 || c.size() != size_t(cols) * size_t(rows)) return CornerOrderBasis::kImageConvention;
  auto at = [&](int col, int row) -> const Eigen::Vector2d& { return c[size_t(row * cols + col)]; };
  // 1. Handedness: the mean row direction turned onto the mean column direction.
  Eigen::Vector2d along = Eigen::Vector2d::Zero(), down = Eigen::Vector2d::Zero();
  for (int r = 0; r < rows; ++r) along += at(cols - 1, r) - at(0, r);
  for (int k = 0; k < cols; ++k) down += at(k, rows - 1) - at(k, 0);
  if (along.x() * down.y() - along.y() * down.x() < 0)
    for (int r = 0; r < rows / 2; ++r) std::swap_ranges(c.begin() + r * cols, c.begin() + (r + 1) * cols, c.begin() + (rows - 1 - r) * cols);
  // 2. Which end. The squares between the corners, in two colours by the parity of (col + row).
  if ((cols + rows) % 2 == 1) {
    double sum[2] = {0, 0};
    int n[2] = {0, 0};
    for (int r = 0; r + 1 < rows; ++r)
      for (int k = 0; k + 1 < cols; ++k) {
        const Eigen::Vector2d p00 = at(k, r), p10 = at(k + 1, r), p01 = at(k, r + 1), p11 = at(k + 1, r + 1);
        const Eigen::Vector2d centre = 0.25 * (p00 + p10 + p01 + p11);
        // The centre and four points half-way to the square's corners.
        double g = grey(centre);
        for (const Eigen::Vector2d& q : {p00, p10, p01, p11}) g += grey(0.5 * (centre + q));
        sum[(k + r) % 2] += g / 5;
        ++n[(k + r) % 2];
      }
    const double even = sum[0] / std::max(1, n[0]), odd = sum[1] / std::max(1, n[1]);
    // Less than a few grey levels apart: not a pattern to read (a saturated or blank image).
    if (std::abs(even - odd) >= 8) {
      // The 180-degree turn maps square (k, r) to (cols - 2 - k, rows - 2 - r), of the other
      // parity: the first square is to be dark.
      if (even > odd) std::reverse(c.begin(), c.end());
      return CornerOrderBasis::kBoardColours;
    }
  }
  // The image's convention: of the turns that keep the grid's shape (two, four for a square
  // board), the one whose first corner is nearest the image's top-left.
  const int turns = cols == rows ? 4 : 2;
  std::vector<Eigen::Vector2d> best = c, turned = c;
  for (int t = 1; t < turns; ++t) {
    if (turns == 2) {
      std::reverse(turned.begin(), turned.end());
    } else {
      const std::vector<Eigen::Vector2d> prev = turned;  // a quarter turn of the square grid
      for (int r = 0; r < rows; ++r)
        for (int k = 0; k < cols; ++k) turned[size_t(r * cols + k)] = prev[size_t((cols - 1 - k) * cols + r)];
    }
    if (turned.front().x() + turned.front().y() < best.front().x() + best.front().y()) best = turned;
  }
  c = std::move(best);
  return CornerOrderBasis::kImageConvention;
}

namespace {

std::string NotFound(const BoardSpec& board) { return "no " + std::to_string(board.cols) + "x" + std::to_string(board.rows) + " chessboard found"; }

// The board's corners in `search`, or false. A pattern test on an image of at most 640 px first:
// it costs milliseconds, while the detectors spend up to seconds on an image without a board.
bool FindCorners(const cv::Mat& search, const BoardSpec& board, DetectorOrder order, std::vector<cv::Point2f>* c) {
  const cv::Size pattern(board.cols, board.rows);
  const double gate_scale = std::min(1.0, 640.0 / std::max(search.cols, search.rows));
  cv::Mat gate = search;
  if (gate_scale < 1) cv::resize(search, gate, cv::Size(), gate_scale, gate_scale, cv::INTER_AREA);
  if (!cv::checkChessboard(gate, pattern)) return false;
  // The sector-based detector finds small and turned boards the classic one misses; the classic
  // one does better on dark, noisy IR images. Both run when the first finds nothing.
  auto classic = [&] {
    return cv::findChessboardCorners(search, pattern, *c, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
  };
  auto sector = [&] { return cv::findChessboardCornersSB(search, pattern, *c, cv::CALIB_CB_NORMALIZE_IMAGE); };
  if (order == DetectorOrder::kClassicFirst ? (classic() || sector()) : (sector() || classic())) return true;
  // The pattern test saw a board that neither detector found: in a 640x480 IR image a small,
  // oblique board of dim, blurred squares (the sessions of one pair-pose set lost 6 of 16 such
  // views). The classic detector with its quad filter, then on the image doubled, finds them.
  if (cv::findChessboardCorners(search, pattern, *c, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_FILTER_QUADS)) return true;
  if (std::max(search.cols, search.rows) > 800) return false;
  cv::Mat doubled;
  cv::resize(search, doubled, cv::Size(), 2, 2, cv::INTER_CUBIC);
  if (!cv::findChessboardCorners(doubled, pattern, *c, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) return false;
  for (auto& p : *c) p = (p + cv::Point2f(0.5f, 0.5f)) * 0.5f - cv::Point2f(0.5f, 0.5f);  // pixel centres back to `search`
  return true;
}

// Corners found at `scale` of the full image's size, refined in `img`, which is the full image's
// region at (x0, y0), and checked against the full image's edges.
BoardView Refine(BoardView v, const cv::Mat& img, int x0, int y0, std::vector<cv::Point2f> c, double scale, const BoardSpec& board) {
  for (auto& p : c) p = (p + cv::Point2f(0.5f, 0.5f)) * float(1 / scale) - cv::Point2f(0.5f + float(x0), 0.5f + float(y0));
  // The refinement window: under half a square, in full-size pixels.
  double square_px = 1e9;
  for (int r = 0; r < board.rows; ++r)
    for (int k = 0; k + 1 < board.cols; ++k)
      square_px = std::min(square_px, double(cv::norm(c[size_t(r * board.cols + k + 1)] - c[size_t(r * board.cols + k)])));
  if (square_px < 6) {
    v.problem = "squares only " + std::to_string(int(square_px)) + " px across; move the board closer";
    return v;
  }
  const int win = std::clamp(int(square_px * 0.4), 3, 15);
  cv::cornerSubPix(img, c, cv::Size(win, win), cv::Size(-1, -1), cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 60, 1e-3));
  for (auto& p : c) p += cv::Point2f(float(x0), float(y0));
  const double margin = 2.0 + win;
  for (const auto& p : c)
    if (p.x < margin || p.y < margin || p.x > v.width - 1 - margin || p.y > v.height - 1 - margin) {
      v.problem = "corners within " + std::to_string(int(margin)) + " px of the image edge";
      return v;
    }
  for (const auto& p : c) v.corners.emplace_back(p.x, p.y);
  // One order in every view, whichever detector found the corners and from whichever end it
  // listed them: the two detectors list some boards from opposite ends, so that stereo paired each
  // corner with another (issue 16: RMS 42.9 px on OpenCV's 13 left/right pairs).
  v.order_basis = CanonicalCornerOrder(
      board,
      [&](const Eigen::Vector2d& p) {
        const double x = std::clamp(p.x() - x0, 0.0, img.cols - 1.001), y = std::clamp(p.y() - y0, 0.0, img.rows - 1.001);
        const int ix = int(x), iy = int(y);
        const double fx = x - ix, fy = y - iy;
        auto g = [&](int u, int w) { return double(img.at<uint8_t>(std::min(w, img.rows - 1), std::min(u, img.cols - 1))); };
        return (1 - fy) * ((1 - fx) * g(ix, iy) + fx * g(ix + 1, iy)) + fy * ((1 - fx) * g(ix, iy + 1) + fx * g(ix + 1, iy + 1));
      },
      &v.corners);
  v.found = true;
  return v;
}

}  // namespace

BoardView DetectBoard(const std::string& name, const uint8_t* gray, int width, int height, const BoardSpec& board, DetectorOrder order) {
  BoardView v;
  v.name = name;
  v.width = width;
  v.height = height;
  cv::Mat img(height, width, CV_8U, const_cast<uint8_t*>(gray));
  // Search at about 1280 px across; refine at full size.
  const double scale = std::min(1.0, 1280.0 / std::max(width, height));
  cv::Mat search = img;
  if (scale < 1) cv::resize(img, search, cv::Size(), scale, scale, cv::INTER_AREA);
  std::vector<cv::Point2f> c;
  if (!FindCorners(search, board, order, &c)) {
    v.problem = NotFound(board);
    return v;
  }
  return Refine(std::move(v), img, 0, 0, std::move(c), scale, board);
}

BoardView DetectBoardReduced(const std::string& name, const GrayImage& reduced, int factor,
                             const std::function<Result<GrayImage>(int x0, int y0, int width, int height)>& region, const BoardSpec& board,
                             DetectorOrder order) {
  BoardView v;
  v.name = name;
  v.width = reduced.width * factor;
  v.height = reduced.height * factor;
  cv::Mat search(reduced.height, reduced.width, CV_8U, const_cast<uint8_t*>(reduced.pixels.data()));
  std::vector<cv::Point2f> c;
  if (!FindCorners(search, board, order, &c)) {
    v.problem = NotFound(board);
    return v;
  }
  // The corners' box at full size, grown by two squares for the refinement window.
  cv::Rect2f box = cv::boundingRect(c);
  float square = 0;
  for (size_t i = 0; i + 1 < c.size(); ++i) square = std::max(square, float(cv::norm(c[i + 1] - c[i])));
  const float grow = 2 * std::min(square, 0.25f * float(std::max(reduced.width, reduced.height))) + 4;
  const int x0 = int(std::floor((box.x - grow) * factor)), y0 = int(std::floor((box.y - grow) * factor));
  const int x1 = int(std::ceil((box.x + box.width + grow) * factor)), y1 = int(std::ceil((box.y + box.height + grow) * factor));
  auto f = region(std::max(0, x0), std::max(0, y0), x1 - std::max(0, x0), y1 - std::max(0, y0));
  if (!f.ok()) {
    v.problem = f.status().message();
    return v;
  }
  v.width = f->full_width;
  v.height = f->full_height;
  cv::Mat img(f->height, f->width, CV_8U, f->pixels.data());
  // A JPEG shrunk by k keeps pixel centres at (x + 0.5) / k - 0.5: the same mapping as a resize.
  return Refine(std::move(v), img, f->x0, f->y0, std::move(c), double(reduced.width) / f->full_width, board);
}

}  // namespace hair::calib
