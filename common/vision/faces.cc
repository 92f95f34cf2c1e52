#include "common/vision/faces.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include <algorithm>

namespace hair::vision {

Status FaceDetectOptions::Validate() const {
  if (!(scale_factor > 1)) return InvalidArgument("face detection: scale_factor must be > 1, got " + std::to_string(scale_factor));
  if (min_neighbours < 1) return InvalidArgument("face detection: min_neighbours must be >= 1, got " + std::to_string(min_neighbours));
  if (min_face_px < 1) return InvalidArgument("face detection: min_face_px must be >= 1, got " + std::to_string(min_face_px));
  return Status::Ok();
}

Result<std::vector<FaceRect>> DetectFaces(const FaceDetectOptions& o, const std::string& cascade_xml, std::span<const uint8_t> grey, int width,
                                          int height, const std::string& who) {
  if (Status s = o.Validate(); !s.ok()) return InvalidArgument(who + ": " + s.message());
  if (width <= 0 || height <= 0 || grey.size() != size_t(width) * size_t(height))
    return InvalidArgument(who + ": a " + std::to_string(width) + "x" + std::to_string(height) + " grey image needs " +
                           std::to_string(size_t(std::max(width, 0)) * size_t(std::max(height, 0))) + " pixels, got " + std::to_string(grey.size()));
  std::vector<cv::Rect> found;
  try {
    cv::FileStorage fs(cascade_xml, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    cv::CascadeClassifier cascade;
    if (!fs.isOpened() || !cascade.read(fs.getFirstTopLevelNode()) || cascade.empty())
      return InvalidArgument(who + ": the cascade is not an OpenCV cascade classifier (expected e.g. haarcascade_frontalface_default.xml)");
    const cv::Mat image(height, width, CV_8UC1, const_cast<uint8_t*>(grey.data()));
    cv::Mat eq;
    cv::equalizeHist(image, eq);
    cascade.detectMultiScale(eq, found, o.scale_factor, o.min_neighbours, 0, cv::Size(o.min_face_px, o.min_face_px));
  } catch (const cv::Exception& e) {
    return InvalidArgument(who + ": the cascade does not parse as an OpenCV cascade classifier: " + e.what());
  }
  std::vector<FaceRect> faces;
  for (const cv::Rect& r : found) faces.push_back({r.x, r.y, r.width, r.height});
  std::stable_sort(faces.begin(), faces.end(), [](const FaceRect& a, const FaceRect& b) { return a.area() > b.area(); });
  return faces;
}

}  // namespace hair::vision
