// Chessboard views for calibration (thesis §3.1, §3.3): the board's geometry, its detection in
// an image with sub-pixel corners, and the checks that decide whether a view can be used.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair::calib {

struct BoardSpec {
  // Inner corners along the board's rows (x) and columns (y): OpenCV's pattern size.
  int cols = 9, rows = 6;
  double square_m = 0.04;
  Status Validate() const;
  // Corners in the board frame, row by row (x fastest), z = 0, metres.
  std::vector<Eigen::Vector3d> ObjectPoints() const;
  // Parses "COLSxROWS".
  static Result<BoardSpec> Parse(const std::string& cols_x_rows, double square_m);
};

// How CanonicalCornerOrder fixed the order of a board's corners.
enum class CornerOrderBasis {
  kBoardColours,     // the board's own pattern: one side odd, the other even (9x6)
  kImageConvention,  // image space: a board with both sides even or both odd, or too little contrast
};

// One image and what was found in it.
struct BoardView {
  std::string name;  // file or session/station/camera, for reports
  int width = 0, height = 0;
  bool found = false;
  // Sub-pixel corners in ObjectPoints() order, canonical (CanonicalCornerOrder): the same
  // corner first in every view, whichever detector found them.
  std::vector<Eigen::Vector2d> corners;
  // Why the board was not found or the view is unusable; empty when it is fine.
  std::string problem;
  // How the corner order was fixed (found views).
  CornerOrderBasis order_basis = CornerOrderBasis::kImageConvention;
};

// Puts a board's corners into the canonical order, the same in every view whatever detector
// found them and from whichever end it listed the grid. `corners` are cols x rows, row by row
// (a detector's listing: cols per row, from any of the grid's four corners, in either
// handedness); `grey(p)` is the image's brightness at pixel p. The order:
// 1. handedness: the board's x (along a row) turned onto its y (down a column) is clockwise in
//    the image (y down), as a camera in front of the printed side sees OpenCV's board frame
//    (z into the board); a mirrored listing has its rows reversed;
// 2. which end: with one side odd and the other even, the grid's 180-degree turn swaps the
//    colours of the squares, so the board fixes it: the square between the first two corners
//    of the first two rows is the dark one (common/sim's board frame). With both sides even or both odd the pattern is the
//    same both ways round and the image decides: the first corner nearer the image's top-left
//    (smaller x + y) than the last. Two views of such a board that turn it by more than about
//    90 degrees between them can disagree; the stereo stage then drops the pair and names it.
//    A square board, which a detector may also list transposed, is put right-handed and then
//    turned by quarter turns the same way (first corner nearest the top-left); BoardSpec::Validate
//    refuses such boards for calibration, as views turned by more than 45 degrees disagree.
// A list that is not cols x rows long is left as it is.
CornerOrderBasis CanonicalCornerOrder(const BoardSpec& board, const std::function<double(const Eigen::Vector2d&)>& grey,
                                      std::vector<Eigen::Vector2d>* corners);

// Finds the board in an 8-bit grey image. Large images are searched at a reduced size and the
// corners refined at full size. A quick test for a chessboard-like pattern (OpenCV's
// checkChessboard) turns images without a board away before the full search. A board whose corners are too close to the image edge, or whose
// grid is smaller than a few pixels per square, is reported with the reason.
// Which of OpenCV's detectors runs first; the other runs when it finds nothing. They find the
// same corners to a few hundredths of a pixel after refinement; what differs is the time: the
// classic one is 2-3x faster on IR and DSLR images, the sector-based one on Kinect RGB images
// with a busy background.
enum class DetectorOrder { kClassicFirst, kSectorFirst };

BoardView DetectBoard(const std::string& name, const uint8_t* gray, int width, int height, const BoardSpec& board,
                      DetectorOrder order = DetectorOrder::kClassicFirst);

// An image that is expensive to decode at full size (a DSLR JPEG): the board is searched in
// `reduced`, the image shrunk by `factor` (a JPEG decodes that way for a fraction of the cost),
// and `region` is asked, only when the board is there, for the full-size pixels of a rectangle
// around it (x0, y0, width, height), for the sub-pixel corners.
struct GrayImage {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;
  // A region of a larger image: where it sits, and the whole image's size.
  int x0 = 0, y0 = 0, full_width = 0, full_height = 0;
};
BoardView DetectBoardReduced(const std::string& name, const GrayImage& reduced, int factor,
                             const std::function<Result<GrayImage>(int x0, int y0, int width, int height)>& region, const BoardSpec& board,
                             DetectorOrder order = DetectorOrder::kClassicFirst);

}  // namespace hair::calib
