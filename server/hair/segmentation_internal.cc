#include "server/hair/segmentation_internal.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

namespace hair::strands::internal {

std::string BoxText(const PixelBox& b) {
  std::ostringstream s;
  s << "(" << b.x << ", " << b.y << ") " << b.width << "x" << b.height;
  return s.str();
}

namespace {
bool PhotoOk(const ColorImage& photo) { return photo.width > 0 && photo.height > 0 && photo.rgb.size() == size_t(photo.width) * photo.height * 3; }

}  // namespace

Status CheckPhoto(const char* who, const ColorImage& photo) {
  if (PhotoOk(photo)) return Status::Ok();
  return InvalidArgument(std::string(who) + ": the photo is empty or its pixels do not match its " + std::to_string(photo.width) + "x" +
                         std::to_string(photo.height) + " size (expected width * height * 3 bytes of RGB)");
}

cv::Mat Wrap(const ColorImage& photo) { return cv::Mat(photo.height, photo.width, CV_8UC3, const_cast<uint8_t*>(photo.rgb.data())); }

PixelBox Intersect(const PixelBox& b, int w, int h) {
  const int x0 = std::max(b.x, 0), y0 = std::max(b.y, 0);
  const int x1 = std::min(b.x + b.width, w), y1 = std::min(b.y + b.height, h);
  return {x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0)};
}

// The working-resolution mask `small` (0/255) of the part `part` of a photo, back at the photo's
// size: blurred by sigma, resized linearly and thresholded at one half.
Mask ToPhotoMask(const cv::Mat& small, const PixelBox& part, int width, int height, double sigma_px) {
  Mask out(width, height, 0);
  cv::Mat soft;
  small.convertTo(soft, CV_32F, 1.0 / 255);
  if (sigma_px > 0) cv::GaussianBlur(soft, soft, cv::Size(), sigma_px);
  cv::Mat big;
  cv::resize(soft, big, cv::Size(part.width, part.height), 0, 0, cv::INTER_LINEAR);
  cv::Mat full(height, width, CV_8UC1, out.data.data());
  cv::Mat roi = full(ToRect(part));
  cv::compare(big, 0.5, roi, cv::CMP_GT);
  return out;
}

size_t CountNonZero(const Mask& m) {
  return size_t(std::count_if(m.data.begin(), m.data.end(), [](uint8_t v) { return v != 0; }));
}

cv::Mat LargestParts(const cv::Mat& binary, double min_share, int* largest_area) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8, CV_32S);
  int largest = 0;
  for (int i = 1; i < n; ++i) largest = std::max(largest, stats.at<int>(i, cv::CC_STAT_AREA));
  if (largest_area) *largest_area = largest;
  cv::Mat keep = cv::Mat::zeros(binary.size(), CV_8UC1);
  if (largest == 0) return keep;
  std::vector<uint8_t> take(size_t(n), 0);
  for (int i = 1; i < n; ++i) take[size_t(i)] = stats.at<int>(i, cv::CC_STAT_AREA) >= std::max(1.0, min_share * largest) ? 255 : 0;
  for (int y = 0; y < binary.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uint8_t* k = keep.ptr<uint8_t>(y);
    for (int x = 0; x < binary.cols; ++x) k[x] = take[size_t(l[x])];
  }
  return keep;
}

void OrientedTexture(const cv::Mat& grey8, double gradient_sigma, double tensor_sigma, cv::Mat* coherence, cv::Mat* energy) {
  cv::Mat g, gx, gy;
  grey8.convertTo(g, CV_32F);
  cv::GaussianBlur(g, g, cv::Size(), gradient_sigma);
  cv::Sobel(g, gx, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(g, gy, CV_32F, 0, 1, 3, 1.0 / 8);
  cv::Mat jxx = gx.mul(gx), jxy = gx.mul(gy), jyy = gy.mul(gy);
  // A box of the same standard deviation as the Gaussian (side sqrt(12) sigma): O(1) per pixel.
  const int side = 2 * int(std::lround(tensor_sigma * std::sqrt(3.0))) + 1;
  cv::blur(jxx, jxx, cv::Size(side, side));
  cv::blur(jxy, jxy, cv::Size(side, side));
  cv::blur(jyy, jyy, cv::Size(side, side));
  coherence->create(g.size(), CV_32F);
  energy->create(g.size(), CV_32F);
  for (int y = 0; y < g.rows; ++y) {
    const float *a = jxx.ptr<float>(y), *b = jxy.ptr<float>(y), *c = jyy.ptr<float>(y);
    float *co = coherence->ptr<float>(y), *en = energy->ptr<float>(y);
    for (int x = 0; x < g.cols; ++x) {
      const float trace = a[x] + c[x];
      const float diff = std::sqrt((a[x] - c[x]) * (a[x] - c[x]) + 4 * b[x] * b[x]);
      co[x] = trace > 1e-6f ? diff / trace : 0.f;
      en[x] = std::sqrt(std::max(trace, 0.f));
    }
  }
}

}  // namespace hair::strands::internal
