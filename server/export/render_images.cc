#include "server/export/render_images.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/io/file_util.h"

namespace hair {
namespace fs = std::filesystem;

namespace {

Status WritePngAtomic(const fs::path& path, const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) return IoError("cannot encode " + path.string() + " as PNG");
  return WriteFileAtomic(path, bytes);
}

}  // namespace

Result<GrayMask> ReadAlphaMask(const fs::path& png, int threshold) {
  const cv::Mat im = cv::imread(png.string(), cv::IMREAD_UNCHANGED);
  if (im.empty()) return IoError("cannot read " + png.string());
  if (im.channels() != 4)
    return InvalidArgument(png.string() + ": expected an RGBA render (transparent film), got " + std::to_string(im.channels()) + " channels");
  cv::Mat alpha;
  cv::extractChannel(im, alpha, 3);
  if (alpha.depth() != CV_8U) alpha.convertTo(alpha, CV_8U, 1.0 / 257.0);
  GrayMask m;
  m.width = alpha.cols;
  m.height = alpha.rows;
  m.data.resize(size_t(m.width) * m.height);
  for (int y = 0; y < m.height; ++y)
    for (int x = 0; x < m.width; ++x) m.data[size_t(y) * m.width + x] = alpha.at<uint8_t>(y, x) >= threshold ? 255 : 0;
  return m;
}

Result<GrayMask> ReadMaskResized(const fs::path& png, int width, int height) {
  const cv::Mat im = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
  if (im.empty()) return IoError("cannot read the mask " + png.string());
  cv::Mat bin = im > 0, small;
  cv::resize(bin, small, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  GrayMask m;
  m.width = width;
  m.height = height;
  m.data.resize(size_t(width) * height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) m.data[size_t(y) * width + x] = small.at<uint8_t>(y, x) >= 128 ? 255 : 0;
  return m;
}

Status DistortRenderFile(const fs::path& png, const Intrinsics& k) {
  if (!k.HasDistortion()) return Status::Ok();
  const cv::Mat in = cv::imread(png.string(), cv::IMREAD_UNCHANGED);
  if (in.empty()) return IoError("cannot read " + png.string());
  if (in.cols != k.width || in.rows != k.height)
    return InvalidArgument(png.string() + " is " + std::to_string(in.cols) + "x" + std::to_string(in.rows) + " but the camera is " +
                           std::to_string(k.width) + "x" + std::to_string(k.height));
  const cv::Matx33d K(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  const cv::Vec<double, 5> d(k.distortion[0], k.distortion[1], k.distortion[2], k.distortion[3], k.distortion[4]);
  std::vector<cv::Point2f> px, ideal;
  px.reserve(size_t(in.cols) * in.rows);
  for (int y = 0; y < in.rows; ++y)
    for (int x = 0; x < in.cols; ++x) px.emplace_back(float(x), float(y));
  // Each pixel of the distorted image sees the ray its undistorted position (through K again) sees.
  cv::undistortPoints(px, ideal, K, d, cv::noArray(), K);
  cv::Mat map_x(in.rows, in.cols, CV_32F), map_y(in.rows, in.cols, CV_32F);
  for (int y = 0; y < in.rows; ++y)
    for (int x = 0; x < in.cols; ++x) {
      const cv::Point2f& p = ideal[size_t(y) * in.cols + x];
      map_x.at<float>(y, x) = p.x;
      map_y.at<float>(y, x) = p.y;
    }
  cv::Mat out;
  cv::remap(in, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return WritePngAtomic(png, out);
}

Result<MaskedColorSum> SumColorInMask(const fs::path& photo, const fs::path& mask_png, int reduce) {
  int flag = cv::IMREAD_COLOR;
  if (reduce == 2) flag = cv::IMREAD_REDUCED_COLOR_2;
  if (reduce == 4) flag = cv::IMREAD_REDUCED_COLOR_4;
  if (reduce == 8) flag = cv::IMREAD_REDUCED_COLOR_8;
  if (reduce != 1 && reduce != 2 && reduce != 4 && reduce != 8) return InvalidArgument("reduce must be 1, 2, 4 or 8, got " + std::to_string(reduce));
  const cv::Mat im = cv::imread(photo.string(), flag);
  if (im.empty()) return IoError("cannot read the photo " + photo.string());
  const cv::Mat full = cv::imread(mask_png.string(), cv::IMREAD_GRAYSCALE);
  if (full.empty()) return IoError("cannot read the mask " + mask_png.string());
  if (std::abs(full.cols - im.cols * reduce) >= reduce || std::abs(full.rows - im.rows * reduce) >= reduce)
    return InvalidArgument(mask_png.string() + " is " + std::to_string(full.cols) + "x" + std::to_string(full.rows) + " but the photo " +
                           photo.string() + " is about " + std::to_string(im.cols * reduce) + "x" + std::to_string(im.rows * reduce));
  cv::Mat mask;
  cv::resize(full, mask, im.size(), 0, 0, cv::INTER_NEAREST);
  MaskedColorSum s;
  for (int y = 0; y < im.rows; ++y)
    for (int x = 0; x < im.cols; ++x)
      if (mask.at<uint8_t>(y, x)) {
        const cv::Vec3b& p = im.at<cv::Vec3b>(y, x);  // BGR
        s.rgb[0] += p[2];
        s.rgb[1] += p[1];
        s.rgb[2] += p[0];
        ++s.pixels;
      }
  return s;
}

Status WriteSideBySide(const std::vector<fs::path>& pngs, const fs::path& out, int gap_px) {
  if (pngs.empty()) return InvalidArgument("no image to put side by side for " + out.string());
  std::vector<cv::Mat> images;
  int height = 0;
  for (const fs::path& p : pngs) {
    cv::Mat im = cv::imread(p.string(), cv::IMREAD_COLOR);
    if (im.empty()) return IoError("cannot read " + p.string());
    if (images.empty()) height = im.rows;
    if (im.rows != height)
      cv::resize(im, im, cv::Size(std::max(1, int(std::lround(double(im.cols) * height / im.rows))), height), 0, 0, cv::INTER_AREA);
    images.push_back(im);
  }
  const cv::Mat gap(height, gap_px, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<cv::Mat> row;
  for (size_t i = 0; i < images.size(); ++i) {
    if (i && gap_px > 0) row.push_back(gap);
    row.push_back(images[i]);
  }
  cv::Mat all;
  cv::hconcat(row, all);
  return WritePngAtomic(out, all);
}

}  // namespace hair
