#include "server/calib/intrinsics.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>
#include <sstream>

#include "common/core/clock.h"
#include "common/core/stopwatch.h"

namespace hair::calib {
namespace {

std::vector<cv::Point3f> Object(const BoardSpec& b) {
  std::vector<cv::Point3f> o;
  for (const auto& p : b.ObjectPoints()) o.emplace_back(float(p.x()), float(p.y()), float(p.z()));
  return o;
}

std::vector<cv::Point2f> Image(const BoardView& v) {
  std::vector<cv::Point2f> o;
  for (const auto& p : v.corners) o.emplace_back(float(p.x()), float(p.y()));
  return o;
}

cv::Mat CameraMatrix(const Intrinsics& k) { return (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1); }
cv::Mat Distortion(const Intrinsics& k) {
  return (cv::Mat_<double>(1, 5) << k.distortion[0], k.distortion[1], k.distortion[2], k.distortion[3], k.distortion[4]);
}

RigidTransform FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = r.at<double>(i, j);
  return RigidTransform(R, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

double ViewRms(const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& img, const cv::Mat& rvec, const cv::Mat& tvec, const cv::Mat& K,
               const cv::Mat& D) {
  std::vector<cv::Point2f> proj;
  cv::projectPoints(obj, rvec, tvec, K, D, proj);
  double s = 0;
  for (size_t i = 0; i < img.size(); ++i) s += std::pow(cv::norm(proj[i] - img[i]), 2);
  return std::sqrt(s / double(img.size()));
}

}  // namespace

Status IntrinsicsOptions::Validate() const {
  if (min_views < 3) return InvalidArgument("min_views must be at least 3");
  if (!(max_view_rms_px > 0)) return InvalidArgument("max_view_rms_px must be positive");
  if (!(max_rms_px > 0)) return InvalidArgument("max_rms_px must be positive");
  return Status::Ok();
}

std::string IntrinsicsSummary::BriefReport() const {
  std::ostringstream s;
  s << "intrinsics " << StageSummary::BriefReport() << "; RMS " << rms_px << " px over " << used << " of " << views << " views";
  return s.str();
}

std::string StereoSummary::BriefReport() const {
  std::ostringstream s;
  s << "stereo " << StageSummary::BriefReport() << "; baseline " << baseline_m * 1e3 << " mm, RMS " << rms_px << " px over " << pairs
    << " view pairs";
  return s.str();
}

Result<RigidTransform> BoardPose(const std::vector<Eigen::Vector2d>& corners, const Intrinsics& k, const BoardSpec& board) {
  const std::vector<cv::Point3f> obj = Object(board);
  if (obj.size() != corners.size())
    return InvalidArgument("a view holds " + std::to_string(corners.size()) + " corners, the board has " + std::to_string(obj.size()));
  std::vector<cv::Point2f> img;
  for (const auto& c : corners) img.emplace_back(float(c.x()), float(c.y()));
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(obj, img, CameraMatrix(k), Distortion(k), rvec, tvec, false, cv::SOLVEPNP_ITERATIVE)) return Internal("PnP failed");
  return FromRvecTvec(rvec, tvec);
}

Result<IntrinsicsResult> CalibrateIntrinsics(const IntrinsicsOptions& o, const std::vector<BoardView>& views, const BoardSpec& board) {
  HAIR_RETURN_IF_ERROR(board.Validate());
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch watch;
  IntrinsicsResult r;
  r.summary.views = int(views.size());
  auto finish = [&](Termination t, std::string message) {
    r.summary.termination = t;
    r.summary.message = std::move(message);
    r.summary.used = int(r.used_names.size());
    r.summary.time_s = watch.ElapsedS();
    return r;
  };
  const size_t expected = size_t(board.cols) * board.rows;
  int width = 0, height = 0;
  std::vector<size_t> usable;
  for (size_t i = 0; i < views.size(); ++i) {
    const BoardView& v = views[i];
    ViewReport rep;
    rep.name = v.name;
    rep.corners = int(v.corners.size());
    if (!v.found) {
      rep.dropped_because = v.problem.empty() ? "board not found" : v.problem;
    } else if (v.corners.size() != expected) {
      rep.dropped_because = std::to_string(v.corners.size()) + " corners, expected " + std::to_string(expected);
    } else if (width && (v.width != width || v.height != height)) {
      return InvalidArgument("inconsistent image sizes: " + v.name + " is " + std::to_string(v.width) + "x" + std::to_string(v.height) +
                             ", earlier views are " + std::to_string(width) + "x" + std::to_string(height) + "; calibrate one camera at a time");
    } else {
      width = v.width;
      height = v.height;
      usable.push_back(i);
    }
    r.views.push_back(rep);
  }
  const std::vector<cv::Point3f> obj = Object(board);
  int flags = (o.fix_aspect ? cv::CALIB_FIX_ASPECT_RATIO : 0) | (o.fit_k3 ? 0 : cv::CALIB_FIX_K3);
  cv::Mat K, D;
  std::vector<cv::Mat> rvecs, tvecs;
  double rms = 0;
  for (int round = 0; round < 2; ++round) {
    if (int(usable.size()) < o.min_views)
      return finish(
          Termination::kFailed, "only " + std::to_string(usable.size()) + " usable board views of " + std::to_string(views.size()) + ", at least " +
                                    std::to_string(o.min_views) + " needed; the views dropped and why: " + [&] {
                                      std::string s;
                                      for (const auto& v : r.views)
                                        if (!v.dropped_because.empty()) s += "\n  " + v.name + ": " + v.dropped_because;
                                      return s.empty() ? std::string(" none") : s;
                                    }());
    std::vector<std::vector<cv::Point3f>> objs(usable.size(), obj);
    std::vector<std::vector<cv::Point2f>> imgs;
    for (size_t i : usable) imgs.push_back(Image(views[i]));
    K = cv::Mat::eye(3, 3, CV_64F);
    rms = cv::calibrateCamera(objs, imgs, cv::Size(width, height), K, D, rvecs, tvecs, flags,
                              cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-9));
    std::vector<double> per(usable.size());
    for (size_t j = 0; j < usable.size(); ++j) per[j] = ViewRms(obj, imgs[j], rvecs[j], tvecs[j], K, D);
    std::vector<double> sorted = per;
    std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
    const double limit = std::max(o.max_view_rms_px, 3 * sorted[sorted.size() / 2]);
    std::vector<size_t> kept;
    for (size_t j = 0; j < usable.size(); ++j) {
      ViewReport& rep = r.views[usable[j]];
      rep.rms_px = per[j];
      if (per[j] > limit && round == 0) {
        rep.dropped_because =
            "reprojection RMS " + std::to_string(per[j]) + " px, over the limit of " + std::to_string(limit) + " px (poor corners?)";
      } else {
        kept.push_back(usable[j]);
      }
    }
    if (kept.size() == usable.size()) break;
    usable = kept;
  }
  r.summary.rms_px = rms;
  r.intrinsics.width = width;
  r.intrinsics.height = height;
  r.intrinsics.fx = K.at<double>(0, 0);
  r.intrinsics.fy = K.at<double>(1, 1);
  r.intrinsics.cx = K.at<double>(0, 2);
  r.intrinsics.cy = K.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) r.intrinsics.distortion[size_t(i)] = D.at<double>(i);
  for (size_t j = 0; j < usable.size(); ++j) {
    r.views[usable[j]].used = true;
    r.used_names.push_back(views[usable[j]].name);
    r.camera_from_board.push_back(FromRvecTvec(rvecs[j], tvecs[j]));
  }
  if (rms > o.max_rms_px)
    return finish(Termination::kNoConvergence,
                  "calibration did not converge: RMS " + std::to_string(rms) + " px over " + std::to_string(usable.size()) + " views");
  return finish(Termination::kConverged, "RMS " + std::to_string(rms) + " px over " + std::to_string(usable.size()) + " views");
}

Result<StereoResult> CalibrateStereo(const std::vector<BoardView>& left, const std::vector<BoardView>& right, const Intrinsics& lk,
                                     const Intrinsics& rk, const BoardSpec& board) {
  HAIR_RETURN_IF_ERROR(board.Validate());
  const Stopwatch watch;
  std::map<std::string, const BoardView*> by_name;
  for (const auto& v : right) by_name[v.name] = &v;
  const size_t expected = size_t(board.cols) * board.rows;
  const std::vector<cv::Point3f> obj = Object(board);
  std::vector<std::vector<cv::Point3f>> objs;
  std::vector<std::vector<cv::Point2f>> li, ri;
  StereoResult r;
  for (const auto& l : left) {
    ViewReport rep;
    rep.name = l.name;
    auto it = by_name.find(l.name);
    if (it == by_name.end())
      rep.dropped_because = "no right view of the same name";
    else if (!l.found || l.corners.size() != expected)
      rep.dropped_because = "left: " + (l.problem.empty() ? std::string("board not found") : l.problem);
    else if (!it->second->found || it->second->corners.size() != expected)
      rep.dropped_because = "right: " + (it->second->problem.empty() ? std::string("board not found") : it->second->problem);
    else if (l.width != lk.width || l.height != lk.height || it->second->width != rk.width || it->second->height != rk.height)
      return InvalidArgument("view " + l.name + ": image sizes do not match the intrinsics' (" + std::to_string(lk.width) + "x" +
                             std::to_string(lk.height) + " and " + std::to_string(rk.width) + "x" + std::to_string(rk.height) + ")");
    else {
      rep.used = true;
      rep.corners = int(expected);
      objs.push_back(obj);
      li.push_back(Image(l));
      ri.push_back(Image(*it->second));
    }
    r.views.push_back(rep);
  }
  auto finish = [&](Termination t, std::string message) {
    r.summary.termination = t;
    r.summary.message = std::move(message);
    r.summary.time_s = watch.ElapsedS();
    return r;
  };
  // The intrinsics are fixed, so one board seen by both cameras determines the extrinsic (each
  // camera's pose of it); more boards average the corner noise down.
  if (objs.size() < 1)
    return finish(Termination::kFailed, "no board view seen by both cameras, at least 1 needed (" +
                                            std::to_string(left.size()) + " left views, " + std::to_string(right.size()) + " right views)");
  cv::Mat K1 = CameraMatrix(lk), D1 = Distortion(lk), K2 = CameraMatrix(rk), D2 = Distortion(rk), R, T, E, F;
  r.summary.rms_px = cv::stereoCalibrate(objs, li, ri, K1, D1, K2, D2, cv::Size(lk.width, lk.height), R, T, E, F, cv::CALIB_FIX_INTRINSIC,
                                         cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-9));
  cv::Mat rvec;
  cv::Rodrigues(R, rvec);
  r.right_from_left = FromRvecTvec(rvec, T);
  r.summary.baseline_m = cv::norm(T);
  r.summary.pairs = int(objs.size());
  const std::string fit = "RMS " + std::to_string(r.summary.rms_px) + " px over " + std::to_string(r.summary.pairs) + " pairs";
  if (r.summary.rms_px > 2.0) return finish(Termination::kNoConvergence, "stereo calibration did not converge: " + fit);
  return finish(Termination::kConverged, fit);
}

}  // namespace hair::calib
