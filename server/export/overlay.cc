#include "server/export/overlay.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace hair {
namespace {

Status CheckPhoto(const char* who, const ColorImage& photo) {
  if (photo.width > 0 && photo.height > 0 && photo.rgb.size() == size_t(photo.width) * photo.height * 3) return Status::Ok();
  return InvalidArgument(std::string(who) + ": the photo is empty or its pixels do not match its " + std::to_string(photo.width) + "x" +
                         std::to_string(photo.height) + " size");
}

double ScaleFor(const ColorImage& photo, int max_width_px) {
  return max_width_px > 0 && photo.width > max_width_px ? double(max_width_px) / photo.width : 1.0;
}

cv::Mat Shrunk(const ColorImage& photo, double scale) {
  cv::Mat in(photo.height, photo.width, CV_8UC3, const_cast<uint8_t*>(photo.rgb.data())), out;
  if (scale < 1)
    cv::resize(in, out, cv::Size(), scale, scale, cv::INTER_AREA);
  else
    out = in.clone();
  return out;
}

ColorImage ToImage(const cv::Mat& m) {
  ColorImage out(m.cols, m.rows);
  cv::Mat view(m.rows, m.cols, CV_8UC3, out.rgb.data());
  m.copyTo(view);
  return out;
}

// A distinct colour per index: hues a golden angle apart, full saturation (RGB).
cv::Scalar StrandColour(size_t i) {
  const double hue = std::fmod(double(i) * 137.508, 360.0);
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue / 2, 230, 255)), rgb;
  cv::cvtColor(hsv, rgb, cv::COLOR_HSV2RGB);
  const cv::Vec3b c = rgb.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

}  // namespace

Result<ColorImage> DrawMaskOverlay(const ColorImage& photo, const strands::Mask& mask, int max_width_px) {
  HAIR_RETURN_IF_ERROR(CheckPhoto("mask overlay", photo));
  if (mask.width != photo.width || mask.height != photo.height || mask.data.size() != size_t(mask.width) * mask.height)
    return InvalidArgument("mask overlay: the mask is " + std::to_string(mask.width) + "x" + std::to_string(mask.height) + ", the photo " +
                           std::to_string(photo.width) + "x" + std::to_string(photo.height) + "; expected one size");
  const double scale = ScaleFor(photo, max_width_px);
  cv::Mat img = Shrunk(photo, scale);
  cv::Mat full(mask.height, mask.width, CV_8UC1, const_cast<uint8_t*>(mask.data.data())), m;
  if (scale < 1) {
    cv::resize(full, m, img.size(), 0, 0, cv::INTER_AREA);
    m = m > 127;
  } else {
    m = full != 0;
  }
  cv::Mat tint(img.size(), CV_8UC3, cv::Scalar(255, 0, 255)), blend;
  cv::addWeighted(img, 0.55, tint, 0.45, 0, blend);
  blend.copyTo(img, m);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(m, contours, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
  const int thick = std::max(1, int(std::lround(img.cols / 800.0)));
  cv::drawContours(img, contours, -1, cv::Scalar(255, 230, 0), thick, cv::LINE_AA);
  return ToImage(img);
}

Result<ColorImage> DrawStrandsOverlay(const ColorImage& photo, const std::vector<strands::Strand2d>& strands, int max_width_px) {
  HAIR_RETURN_IF_ERROR(CheckPhoto("strands overlay", photo));
  const double scale = ScaleFor(photo, max_width_px);
  cv::Mat img = Shrunk(photo, scale);
  img.convertTo(img, -1, 0.7, 0);
  const int thick = std::max(1, int(std::lround(img.cols / 1000.0)));
  constexpr int kShift = 4;  // sub-pixel drawing, 1/16 px
  auto at = [&](const Eigen::Vector2d& p) { return cv::Point(int(std::lround(p.x() * scale * 16)), int(std::lround(p.y() * scale * 16))); };
  for (size_t i = 0; i < strands.size(); ++i) {
    const auto& pts = strands[i].points;
    if (pts.empty()) continue;
    std::vector<cv::Point> line;
    line.reserve(pts.size());
    for (const auto& p : pts) line.push_back(at(p));
    const cv::Scalar colour = StrandColour(i);
    cv::polylines(img, line, false, colour, thick, cv::LINE_AA, kShift);
    cv::circle(img, line.front(), (2 * thick + 2) << kShift, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA, kShift);
    cv::circle(img, line.front(), (2 * thick) << kShift, colour, cv::FILLED, cv::LINE_AA, kShift);
  }
  return ToImage(img);
}

}  // namespace hair
