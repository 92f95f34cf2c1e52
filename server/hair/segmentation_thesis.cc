#include "server/hair/segmentation_thesis.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <sstream>

#include "common/core/stopwatch.h"
#include "server/hair/segmentation_internal.h"

namespace hair::strands {
namespace {

using internal::BoxText;
using internal::CheckPhoto;
using internal::CountNonZero;
using internal::Intersect;
using internal::LargestParts;
using internal::ToPhotoMask;
using internal::ToRect;
using internal::Wrap;

// The non-zero pixels of `binary` not reachable from outside through zero pixels: padded by one
// zero pixel on every side, flood-filled from the corner.
cv::Mat FillFromOutside(const cv::Mat& binary) {
  cv::Mat padded;
  cv::copyMakeBorder(binary, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  cv::floodFill(padded, cv::Point(0, 0), 128);
  cv::Mat inside = padded != 128;
  return inside(cv::Rect(1, 1, binary.cols, binary.rows)).clone();
}

}  // namespace

Status ThesisSegmentationOptions::Validate() const {
  if (work_width_px < 32) return InvalidArgument("thesis segmentation: work_width_px must be >= 32, got " + std::to_string(work_width_px));
  if (threshold < -1 || threshold > 255) return InvalidArgument("thesis segmentation: threshold must be -1 (Otsu) or 0..255");
  if (dilation_px < 1 || dilation_px % 2 == 0) return InvalidArgument("thesis segmentation: dilation_px must be odd and >= 1");
  if (dilation_step_px < 0 || dilation_step_px % 2 != 0) return InvalidArgument("thesis segmentation: dilation_step_px must be even and >= 0");
  if (!(min_closed_fraction >= 0 && min_closed_fraction <= 1)) return InvalidArgument("thesis segmentation: min_closed_fraction must be in [0, 1]");
  if (max_repetitions < 1) return InvalidArgument("thesis segmentation: max_repetitions must be >= 1");
  return Status::Ok();
}

Result<SegmentationResult> SegmentHairThesis(const ThesisSegmentationOptions& o, const ColorImage& photo, const PixelBox& crop) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  HAIR_RETURN_IF_ERROR(CheckPhoto("thesis segmentation", photo));
  const Stopwatch clock;
  SegmentationResult r;
  r.summary.method = "thesis";
  const PixelBox box = crop.empty() ? PixelBox{0, 0, photo.width, photo.height} : Intersect(crop, photo.width, photo.height);
  if (box.empty())
    return InvalidArgument("thesis segmentation: the crop box " + BoxText(crop) + " does not overlap the " + std::to_string(photo.width) + "x" +
                           std::to_string(photo.height) + " photo");
  r.summary.box = box;
  const double scale = std::min(1.0, double(o.work_width_px) / box.width);
  r.summary.work_scale = scale;
  cv::Mat part, grey, binary;
  cv::resize(Wrap(photo)(ToRect(box)), part, cv::Size(), scale, scale, cv::INTER_AREA);
  cv::cvtColor(part, grey, cv::COLOR_RGB2GRAY);
  // §4.1.2: the binary image, hair (dark) = 255.
  if (o.threshold < 0)
    cv::threshold(grey, binary, 0, 255, cv::THRESH_BINARY_INV | cv::THRESH_OTSU);
  else
    cv::threshold(grey, binary, o.threshold - 0.5, 255, cv::THRESH_BINARY_INV);
  // The first Sobel contour. The box's edge closes hair the box cuts (the binary is padded with
  // non-hair), as the operator's rectangle does in the thesis's Figure 4.1.
  cv::Mat padded, gx, gy, edges;
  cv::copyMakeBorder(binary, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  cv::Sobel(padded, gx, CV_16S, 1, 0);
  cv::Sobel(padded, gy, CV_16S, 0, 1);
  cv::Mat magnitude = cv::abs(gx) + cv::abs(gy);
  edges = (magnitude > 0)(cv::Rect(1, 1, binary.cols, binary.rows));
  cv::Mat area;
  int largest = 0, kernel = o.dilation_px;
  const double needed = o.min_closed_fraction * binary.total();
  for (int rep = 0; rep < o.max_repetitions; ++rep, kernel += o.dilation_step_px) {
    // Dilation closes the contour; the flood fill from outside leaves the closed areas, the
    // background pixels it cannot reach; the hair area is the largest of them (§4.1.2).
    cv::Mat closed;
    cv::dilate(edges, closed, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(kernel, kernel)));
    area = LargestParts(FillFromOutside(closed) & ~closed, 1.0, &largest);
    if (largest >= needed) break;
  }
  // The area with the dilated contour around it and the short edges inside it (§4.1.3: the
  // second contour is the hair's outline): a dilation by the same kernel.
  if (largest > 0) cv::dilate(area, area, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(kernel, kernel)));
  r.mask = ToPhotoMask(area, box, photo.width, photo.height, 0.0);
  r.summary.hair_pixels = CountNonZero(r.mask);
  std::ostringstream msg;
  msg << "threshold " << (o.threshold < 0 ? "Otsu" : std::to_string(o.threshold)) << ", dilation " << kernel << " px";
  if (largest == 0 || r.summary.hair_pixels == 0) {
    r.summary.termination = Termination::kFailed;
    msg << ": no closed area in the crop box";
  } else {
    r.summary.termination = largest >= needed ? Termination::kConverged : Termination::kNoConvergence;
    if (largest < needed) msg << ": the largest closed area is below min_closed_fraction of the box";
  }
  r.summary.message = msg.str();
  r.summary.time_s = clock.ElapsedS();
  return r;
}

}  // namespace hair::strands
