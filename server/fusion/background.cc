#include "server/fusion/background.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "common/vision/faces.h"

namespace hair::fusion {

Status FaceBoxOptions::Validate() const {
  if (!(near_m >= 0) || !(far_m > 0)) return InvalidArgument("face box: near_m must be >= 0 and far_m > 0");
  if (!(scale_factor > 1)) return InvalidArgument("face box: scale_factor must be > 1");
  if (min_neighbours < 1) return InvalidArgument("face box: min_neighbours must be >= 1");
  if (min_face_px < 8) return InvalidArgument("face box: min_face_px must be >= 8");
  if (!(core_fraction > 0 && core_fraction <= 1)) return InvalidArgument("face box: core_fraction must be in (0, 1]");
  if (!(min_face_width_m > 0) || !(max_face_width_m > min_face_width_m))
    return InvalidArgument("face box: min_face_width_m must be > 0 and below max_face_width_m");
  if (!(min_relief_m >= 0)) return InvalidArgument("face box: min_relief_m must be >= 0");
  return Status::Ok();
}

Status CaptureVolumeOptions::Validate() const {
  if (!(radius_m > 0) || !(below_m > 0) || !(above_m > 0)) return InvalidArgument("capture volume: radius_m, below_m and above_m must be > 0");
  if (!(single_station_distance_m > 0)) return InvalidArgument("capture volume: single_station_distance_m must be > 0");
  return Status::Ok();
}

Result<FaceBox> FindFaceBox(const FaceBoxOptions& o, const std::string& cascade_xml, const ColorImage& rgb, const OrganizedPoints& pts,
                            const StationCalibration& cal) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  FaceBox box;
  if (rgb.width <= 0 || rgb.height <= 0 || rgb.rgb.size() != size_t(rgb.width) * rgb.height * 3) {
    box.message = "the front view has no Kinect RGB image";
    return box;
  }
  cv::Mat colour(rgb.height, rgb.width, CV_8UC3, const_cast<uint8_t*>(rgb.rgb.data())), grey;
  cv::cvtColor(colour, grey, cv::COLOR_RGB2GRAY);
  vision::FaceDetectOptions detect;
  detect.scale_factor = o.scale_factor;
  detect.min_neighbours = o.min_neighbours;
  detect.min_face_px = o.min_face_px;
  HAIR_ASSIGN_OR_RETURN(const std::vector<vision::FaceRect> faces,
                        vision::DetectFaces(detect, cascade_xml, {grey.data, grey.total()}, grey.cols, grey.rows, "face box"));
  box.detections = int(faces.size());
  if (faces.empty()) {
    box.message = "no face found in the front view's Kinect RGB";
    return box;
  }
  // Every depth point's colour pixel, once for all the detections.
  std::vector<std::pair<Eigen::Vector2d, size_t>> registered;
  for (size_t i = 0; i < pts.points.size(); ++i) {
    if (!pts.valid[i]) continue;
    if (auto px = DepthPointToColorPixel(cal.rgb, cal.rgb_from_depth, pts.points[i].cast<double>())) registered.emplace_back(*px, i);
  }
  std::ostringstream why;
  why.precision(3);
  for (const vision::FaceRect& face : faces) {  // largest first
    const double cx = face.x + face.width / 2.0, cy = face.y + face.height / 2.0;
    const double hw = face.width * o.core_fraction / 2, hh = face.height * o.core_fraction / 2;
    std::vector<Eigen::Vector3d> core;
    for (const auto& [px, i] : registered)
      if (std::abs(px.x() - cx) <= hw && std::abs(px.y() - cy) <= hh) core.push_back(pts.points[i].cast<double>());
    why << (why.tellp() > 0 ? "; " : "") << "the detection at (" << face.x << ", " << face.y << ") " << face.width << "x" << face.height << " px ";
    if (core.size() < 20) {
      why << "has " << core.size() << " depth readings, at least 20 needed";
      continue;
    }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : core) mean += p;
    mean /= double(core.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : core) cov += (p - mean) * (p - mean).transpose();
    const double relief = std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov / double(core.size())).eigenvalues()(0)));
    const double width_m = face.width * mean.z() / cal.rgb.fx;
    if (width_m < o.min_face_width_m || width_m > o.max_face_width_m) {
      why << "is " << width_m * 100 << " cm wide at " << mean.z() << " m; a face is " << o.min_face_width_m * 100 << "-" << o.max_face_width_m * 100
          << " cm";
      continue;
    }
    if (relief < o.min_relief_m) {
      why << "is flat (" << relief * 1e3 << " mm RMS from its plane; a face has at least " << o.min_relief_m * 1e3 << " mm)";
      continue;
    }
    box.found = true;
    box.x = face.x, box.y = face.y, box.width = face.width, box.height = face.height;
    box.face_points = core.size();
    box.mean_depth_m = mean.z();
    box.width_m = width_m;
    box.relief_m = relief;
    box.near_z_m = box.mean_depth_m - o.near_m;
    box.far_z_m = box.mean_depth_m + o.far_m;
    return box;
  }
  box.message = "no face in the front view's Kinect RGB: " + why.str();
  return box;
}

size_t CropToDepthRange(OrganizedPoints& pts, double near_z_m, double far_z_m) {
  size_t dropped = 0;
  for (size_t i = 0; i < pts.points.size(); ++i) {
    if (!pts.valid[i]) continue;
    const float z = pts.points[i].z();
    if (z < near_z_m || z > far_z_m) pts.valid[i] = 0, ++dropped;
  }
  return dropped;
}

Result<CaptureVolume> CalibratedCaptureVolume(const CaptureVolumeOptions& o, const RigCalibration& rig) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  if (rig.stations.empty()) return InvalidArgument("capture volume: the rig file has no stations");
  CaptureVolume v;
  v.radius_m = o.radius_m, v.below_m = o.below_m, v.above_m = o.above_m;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero(), up = Eigen::Vector3d::Zero();
  for (const auto& s : rig.stations) {
    const Eigen::Matrix3d r = s.rig_from_station.R();
    const Eigen::Vector3d d = r.col(2), origin = s.rig_from_station.translation;
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
    a += p;
    b += p * origin;
    up -= r.col(1);  // image y points down
  }
  v.up_rig = up.normalized();
  if (rig.stations.size() == 1) {
    const auto& t = rig.stations[0].rig_from_station;
    v.centre_rig = t.translation + o.single_station_distance_m * t.R().col(2);
    return v;
  }
  // a is symmetric and positive semi-definite; it is singular only when every axis is parallel.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(a);
  const Eigen::Vector3d ev = es.eigenvalues();  // ascending
  if (ev(0) < 1e-3 * ev(2)) return FailedPrecondition("capture volume: the stations' optical axes are parallel, so they do not meet at a rig centre");
  v.centre_rig = a.ldlt().solve(b);
  return v;
}

size_t CropToVolume(OrganizedPoints& pts, const CaptureVolume& vol, const RigidTransform& rig_from_station) {
  size_t dropped = 0;
  for (size_t i = 0; i < pts.points.size(); ++i) {
    if (!pts.valid[i]) continue;
    const Eigen::Vector3d d = rig_from_station * pts.points[i].cast<double>() - vol.centre_rig;
    const double h = d.dot(vol.up_rig);
    const double radial = (d - h * vol.up_rig).norm();
    if (h < -vol.below_m || h > vol.above_m || radial > vol.radius_m) pts.valid[i] = 0, ++dropped;
  }
  return dropped;
}

}  // namespace hair::fusion
