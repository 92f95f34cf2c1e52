// The priors of the default hair segmentation (segmentation.h): a head box from a face detection
// or the photo's hair-like texture, and the fused cloud's head region projected into a DSLR.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "common/geometry/camera.h"
#include "common/vision/faces.h"
#include "server/hair/segmentation.h"
#include "server/hair/segmentation_internal.h"

namespace hair::strands {
namespace {

using internal::BoxText;
using internal::CheckPhoto;
using internal::Intersect;
using internal::LargestParts;
using internal::OrientedTexture;
using internal::Wrap;

PixelBox Union(const PixelBox& a, const PixelBox& b) {
  const int x0 = std::min(a.x, b.x), y0 = std::min(a.y, b.y);
  return {x0, y0, std::max(a.x + a.width, b.x + b.width) - x0, std::max(a.y + a.height, b.y + b.height) - y0};
}

// The box (photo px) of the strongly oriented (or, for kinky hair, strong) texture of the
// detection image `grey` (the photo shrunk by `scale`), which in a photo of a head is the hair's;
// its parts are joined by a closing of 3% of the size. *parts is that texture (0/255, grey's
// size) and *pixels its area; 0 and the whole photo when there is too little of it.
PixelBox TextureBox(const HeadBoxOptions& o, const cv::Mat& grey, double scale, const ColorImage& photo, cv::Mat* parts, int* pixels) {
  cv::Mat coherence, energy;
  OrientedTexture(grey, 1.0, 3.0, &coherence, &energy);
  cv::Mat oriented = ((coherence > o.fallback_min_coherence) & (energy > o.fallback_min_energy)) | (energy > 2.5 * o.fallback_min_energy);
  const int join = std::max(3, int(0.03 * std::max(grey.cols, grey.rows))) | 1;
  cv::morphologyEx(oriented, oriented, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(join, join)));
  int largest = 0;
  *parts = LargestParts(oriented, 0.2, &largest);
  const cv::Rect b = cv::boundingRect(*parts);
  *pixels = largest >= 0.02 * oriented.total() && b.area() > 0 ? cv::countNonZero(*parts) : 0;
  if (*pixels == 0) return {0, 0, photo.width, photo.height};
  return Intersect({int(b.x / scale), int(b.y / scale), int(std::ceil(b.width / scale)), int(std::ceil(b.height / scale))}, photo.width, photo.height);
}

}  // namespace

Status HeadBoxOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgument("head box: " + m); };
  if (detect_width_px < 64) return bad("detect_width_px must be >= 64");
  if (!(scale_factor > 1)) return bad("scale_factor must be > 1");
  if (min_neighbours < 1) return bad("min_neighbours must be >= 1");
  if (!(min_face_fraction > 0 && min_face_fraction < 1)) return bad("min_face_fraction must be in (0, 1)");
  if (!(grow_sides >= 0) || !(grow_up >= 0) || !(grow_down >= 0)) return bad("grow_sides, grow_up and grow_down must be >= 0");
  if (!(fallback_min_coherence >= 0 && fallback_min_coherence <= 1) || !(fallback_min_energy >= 0))
    return bad("fallback_min_coherence must be in [0, 1] and fallback_min_energy >= 0");
  if (!(min_face_texture_share >= 0 && min_face_texture_share <= 1)) return bad("min_face_texture_share must be in [0, 1]");
  return Status::Ok();
}

Result<HeadBox> FindHeadBox(const HeadBoxOptions& o, const ColorImage& photo, const std::string& cascade_xml) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  HAIR_RETURN_IF_ERROR(CheckPhoto("head box", photo));
  const double scale = std::min(1.0, double(o.detect_width_px) / photo.width);
  cv::Mat small, grey;
  cv::resize(Wrap(photo), small, cv::Size(), scale, scale, cv::INTER_AREA);
  cv::cvtColor(small, grey, cv::COLOR_RGB2GRAY);
  vision::FaceDetectOptions detect;
  detect.scale_factor = o.scale_factor;
  detect.min_neighbours = o.min_neighbours;
  detect.min_face_px = std::max(12, int(o.min_face_fraction * std::min(grey.cols, grey.rows)));
  HAIR_ASSIGN_OR_RETURN(const std::vector<vision::FaceRect> faces,
                        vision::DetectFaces(detect, cascade_xml, {grey.data, grey.total()}, grey.cols, grey.rows, "head box"));
  int texture_px = 0;
  cv::Mat parts;
  const PixelBox texture_box = TextureBox(o, grey, scale, photo, &parts, &texture_px);
  const bool has_texture = texture_px > 0;

  HeadBox out;
  out.detections = int(faces.size());
  if (!faces.empty()) {
    const vision::FaceRect& f = faces.front();  // the largest
    out.face = {int(f.x / scale), int(f.y / scale), int(f.width / scale), int(f.height / scale)};
    const PixelBox& fc = out.face;
    const int dx = int(o.grow_sides * fc.width), up = int(o.grow_up * fc.height), down = int(o.grow_down * fc.height);
    out.box = Intersect({fc.x - dx, fc.y - up, fc.width + 2 * dx, fc.height + up + down}, photo.width, photo.height);
    out.face_found = true;
    out.message = "face " + BoxText(fc) + " (largest of " + std::to_string(faces.size()) + " detections) grown to " + BoxText(out.box);
    if (has_texture) {
      // A face in a photo of hair has the hair about it: its box holds much of the texture.
      const cv::Rect in_small = cv::Rect(int(out.box.x * scale), int(out.box.y * scale), int(std::ceil(out.box.width * scale)),
                                         int(std::ceil(out.box.height * scale))) &
                                cv::Rect(0, 0, parts.cols, parts.rows);
      const double share = double(cv::countNonZero(parts(in_small))) / texture_px;
      if (share < o.min_face_texture_share) {
        out.box = Intersect(Union(out.box, texture_box), photo.width, photo.height);
        out.face_doubtful = true;
        std::ostringstream m;
        m << "face " << BoxText(fc) << " (largest of " << faces.size() << " detections) is doubtful: its grown box holds "
          << int(std::lround(100 * share)) << "% of the photo's hair-like texture; the box " << BoxText(out.box) << " holds both";
        out.message = m.str();
      }
    }
    return out;
  }
  // No face (a back view): the texture's box.
  out.box = texture_box;
  if (!has_texture) {
    out.message = "no face found (" + std::to_string(faces.size()) + " detections) and no oriented texture: the whole photo";
    return out;
  }
  out.message = "no face found (a back view?): the box " + BoxText(out.box) + " holds the photo's oriented texture";
  return out;
}

Status HeadRegionOptions::Validate() const {
  if (!(depth_below_top_m > 0)) return InvalidArgument("head region: depth_below_top_m must be > 0");
  if (!(top_percentile >= 0 && top_percentile <= 10)) return InvalidArgument("head region: top_percentile must be in [0, 10]");
  if (!(max_radius_m > 0)) return InvalidArgument("head region: max_radius_m must be > 0");
  return Status::Ok();
}

Result<std::vector<Eigen::Vector3f>> HeadRegionPoints(const HeadRegionOptions& o, const std::vector<Eigen::Vector3f>& cloud) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::vector<Eigen::Vector3f> out;
  if (cloud.empty()) return out;
  std::vector<float> heights;
  heights.reserve(cloud.size());
  for (const auto& p : cloud)
    if (p.allFinite()) heights.push_back(p.y());
  if (heights.empty()) return out;
  const size_t k = std::min(heights.size() - 1, size_t(std::floor((1.0 - o.top_percentile / 100.0) * double(heights.size() - 1))));
  std::nth_element(heights.begin(), heights.begin() + long(k), heights.end());
  const float floor_y = heights[k] - float(o.depth_below_top_m);
  std::vector<Eigen::Vector3f> kept;
  std::vector<float> xs, zs;
  for (const auto& p : cloud)
    if (p.allFinite() && p.y() >= floor_y) kept.push_back(p), xs.push_back(p.x()), zs.push_back(p.z());
  if (kept.empty()) return out;
  std::nth_element(xs.begin(), xs.begin() + long(xs.size() / 2), xs.end());
  std::nth_element(zs.begin(), zs.begin() + long(zs.size() / 2), zs.end());
  const float cx = xs[xs.size() / 2], cz = zs[zs.size() / 2], r2 = float(o.max_radius_m * o.max_radius_m);
  for (const auto& p : kept)
    if ((p.x() - cx) * (p.x() - cx) + (p.z() - cz) * (p.z() - cz) <= r2) out.push_back(p);
  return out;
}

Mask ProjectRegion(const StationCalibration& station, const std::vector<Eigen::Vector3f>& points_rig, int dilate_px) {
  const int w = station.dslr.width, h = station.dslr.height;
  if (w <= 0 || h <= 0) return Mask();
  // Drawn at a quarter of the resolution (the discs are many, and a region need not be finer).
  const int f = 4;
  cv::Mat small = cv::Mat::zeros((h + f - 1) / f, (w + f - 1) / f, CV_8UC1);
  const RigidTransform dslr_from_rig = station.dslr_from_rgb * station.rgb_from_depth * station.rig_from_station.Inverse();
  const int radius = std::max(0, int(std::lround(double(dilate_px) / f)));
  for (const auto& p : points_rig) {
    const auto px = Project(station.dslr, dslr_from_rig * p.cast<double>());
    if (!px || px->x() < -dilate_px || px->y() < -dilate_px || px->x() >= w + dilate_px || px->y() >= h + dilate_px) continue;
    const cv::Point c(int(std::lround(px->x() / f)), int(std::lround(px->y() / f)));
    if (radius == 0) {
      if (c.x >= 0 && c.y >= 0 && c.x < small.cols && c.y < small.rows) small.at<uint8_t>(c) = 255;
    } else {
      cv::circle(small, c, radius, 255, cv::FILLED);
    }
  }
  if (radius > 0)
    cv::morphologyEx(small, small, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1)));
  Mask out(w, h, 0);
  cv::Mat full(h, w, CV_8UC1, out.data.data());
  cv::Mat big;
  cv::resize(small, big, cv::Size(small.cols * f, small.rows * f), 0, 0, cv::INTER_NEAREST);
  big(cv::Rect(0, 0, w, h)).copyTo(full);
  return out;
}

}  // namespace hair::strands
