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
    << " view pairs (each camera alone " << own_rms_px << " px), " << dropped_pairs << " pairs dropped";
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

Status StereoOptions::Validate() const {
  if (!(max_pair_rotation_deg > 0)) return InvalidArgument("max_pair_rotation_deg must be positive");
  if (!(max_pair_translation_m >= 0) || !(max_pair_translation_fraction >= 0))
    return InvalidArgument("max_pair_translation_m and max_pair_translation_fraction must not be negative");
  if (!(min_pair_rms_px > 0)) return InvalidArgument("min_pair_rms_px must be positive");
  if (!(pair_rms_factor > 1)) return InvalidArgument("pair_rms_factor must be above 1");
  if (!(max_rms_px > 0)) return InvalidArgument("max_rms_px must be positive");
  if (!(disagreement_factor > 1)) return InvalidArgument("disagreement_factor must be above 1");
  return Status::Ok();
}

namespace {

// One board seen by both cameras.
struct StereoPair {
  size_t view = 0;  // index into StereoResult::views
  std::vector<cv::Point2f> left, right;
  RigidTransform right_from_left;  // from the two cameras' own poses of the board
  double own_rms_px = 0;
};

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

// The mean of poses: quaternions in one hemisphere, averaged and normalised.
RigidTransform MeanPose(const std::vector<RigidTransform>& poses) {
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (const auto& p : poses) {
    Eigen::Vector4d c = p.rotation.coeffs();
    if (c.dot(poses[0].rotation.coeffs()) < 0) c = -c;
    q += c, t += p.translation;
  }
  return RigidTransform(Eigen::Quaterniond(q.normalized()), t / double(poses.size()));
}

}  // namespace

Result<StereoResult> CalibrateStereo(const StereoOptions& o, const std::vector<BoardView>& left, const std::vector<BoardView>& right,
                                     const Intrinsics& lk, const Intrinsics& rk, const BoardSpec& board) {
  HAIR_RETURN_IF_ERROR(board.Validate());
  HAIR_RETURN_IF_ERROR(o.Validate());
  const Stopwatch watch;
  std::map<std::string, const BoardView*> by_name;
  for (const auto& v : right) by_name[v.name] = &v;
  const size_t expected = size_t(board.cols) * board.rows;
  const std::vector<cv::Point3f> obj = Object(board);
  const cv::Mat K1 = CameraMatrix(lk), D1 = Distortion(lk), K2 = CameraMatrix(rk), D2 = Distortion(rk);
  StereoResult r;
  std::vector<StereoPair> pairs;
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
      // Each camera's own pose of the board, and how well each fits its corners alone.
      StereoPair p;
      p.view = r.views.size();
      p.left = Image(l);
      p.right = Image(*it->second);
      cv::Mat rl, tl, rr, tr;
      const bool posed = cv::solvePnP(obj, p.left, K1, D1, rl, tl, false, cv::SOLVEPNP_ITERATIVE) &&
                         cv::solvePnP(obj, p.right, K2, D2, rr, tr, false, cv::SOLVEPNP_ITERATIVE);
      rep.corners = int(expected);
      if (!posed) {
        rep.dropped_because = "PnP found no pose of the board in one of the views";
      } else {
        const double el = ViewRms(obj, p.left, rl, tl, K1, D1), er = ViewRms(obj, p.right, rr, tr, K2, D2);
        p.own_rms_px = std::sqrt(0.5 * (el * el + er * er));
        rep.own_rms_px = p.own_rms_px;
        p.right_from_left = FromRvecTvec(rr, tr) * FromRvecTvec(rl, tl).Inverse();
        pairs.push_back(std::move(p));
      }
    }
    r.views.push_back(rep);
  }
  auto finish = [&](Termination t, std::string message) {
    r.summary.termination = t;
    r.summary.message = std::move(message);
    r.summary.dropped_pairs = int(r.dropped.size());
    r.summary.time_s = watch.ElapsedS();
    return r;
  };
  auto drop = [&](const StereoPair& p, std::string why) {
    ViewReport& rep = r.views[p.view];
    rep.used = false;
    rep.dropped_because = std::move(why);
    r.dropped.push_back(rep);
  };
  // The intrinsics are fixed, so one board seen by both cameras determines the extrinsic (each
  // camera's pose of it); more boards average the corner noise down.
  if (pairs.empty())
    return finish(Termination::kFailed, "no board view seen by both cameras, at least 1 needed (" + std::to_string(left.size()) + " left views, " +
                                            std::to_string(right.size()) + " right views)");

  // 1. The consensus of the pairs' relative poses: the pair most others agree with. Corners that
  // disagree between the views (listed in another order, or another board) turn the pose by far
  // more than noise does. Only a majority drops pairs; without one the joint solve decides.
  auto agree = [&](const RigidTransform& a, const RigidTransform& b, double* rotation_deg, double* translation_m) {
    *rotation_deg = (a.Inverse() * b).RotationAngleDeg();
    *translation_m = (a.translation - b.translation).norm();
    const double baseline = 0.5 * (a.translation.norm() + b.translation.norm());
    return *rotation_deg <= o.max_pair_rotation_deg && *translation_m <= o.max_pair_translation_m + o.max_pair_translation_fraction * baseline;
  };
  size_t best = 0, best_support = 0;
  double best_spread = 1e300;
  for (size_t i = 0; i < pairs.size(); ++i) {
    size_t support = 0;
    double spread = 0, rot = 0, trans = 0;
    for (size_t j = 0; j < pairs.size(); ++j)
      if (agree(pairs[i].right_from_left, pairs[j].right_from_left, &rot, &trans)) ++support, spread += rot;
    if (support > best_support || (support == best_support && spread < best_spread)) best = i, best_support = support, best_spread = spread;
  }
  RigidTransform guess = pairs[best].right_from_left;
  if (2 * best_support > pairs.size()) {
    std::vector<StereoPair> kept;
    std::vector<RigidTransform> poses;
    for (auto& p : pairs) {
      double rot = 0, trans = 0;
      if (agree(pairs[best].right_from_left, p.right_from_left, &rot, &trans)) {
        poses.push_back(p.right_from_left);
        kept.push_back(std::move(p));
      } else {
        drop(p, "its corners disagree: the relative pose the two views give is " + Fixed(rot, 1) + " deg and " + Fixed(trans * 1e3, 0) +
                    " mm from the one " + std::to_string(best_support) + " of " + std::to_string(pairs.size()) + " pairs agree on");
      }
    }
    pairs = std::move(kept);
    guess = MeanPose(poses);
  }

  // 2. The joint solve from that pose; a pair whose RMS is far above the others' is dropped and
  // the extrinsic solved again.
  cv::Mat R(3, 3, CV_64F), T(3, 1, CV_64F), E, F, per_view;
  std::vector<double> pair_rms;
  double rms = 0;
  for (int round = 0; round < 5; ++round) {
    std::vector<std::vector<cv::Point3f>> objs(pairs.size(), obj);
    std::vector<std::vector<cv::Point2f>> li, ri;
    for (const auto& p : pairs) li.push_back(p.left), ri.push_back(p.right);
    const Eigen::Matrix3d g = guess.rotation.toRotationMatrix();
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) R.at<double>(a, b) = g(a, b);
      T.at<double>(a) = guess.translation[a];
    }
    cv::Mat k1 = K1.clone(), d1 = D1.clone(), k2 = K2.clone(), d2 = D2.clone();
    rms = cv::stereoCalibrate(objs, li, ri, k1, d1, k2, d2, cv::Size(lk.width, lk.height), R, T, E, F, per_view,
                              cv::CALIB_FIX_INTRINSIC | cv::CALIB_USE_EXTRINSIC_GUESS,
                              cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-9));
    per_view.convertTo(per_view, CV_64F);
    pair_rms.assign(pairs.size(), 0);
    for (size_t j = 0; j < pairs.size(); ++j) {
      const double el = per_view.at<double>(int(j), 0), er = per_view.at<double>(int(j), 1);
      pair_rms[j] = std::sqrt(0.5 * (el * el + er * er));
    }
    if (round == 4) break;
    std::vector<double> sorted = pair_rms;
    std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
    const double limit = std::max(o.min_pair_rms_px, o.pair_rms_factor * sorted[sorted.size() / 2]);
    std::vector<StereoPair> kept;
    for (size_t j = 0; j < pairs.size(); ++j) {
      if (pair_rms[j] > limit) {
        r.views[pairs[j].view].rms_px = pair_rms[j];
        drop(pairs[j], "its corners disagree: reprojection RMS " + Fixed(pair_rms[j], 2) + " px in the joint solve, over the limit of " +
                           Fixed(limit, 2) + " px, while each camera alone fits its board to " + Fixed(pairs[j].own_rms_px, 2) + " px");
      } else {
        kept.push_back(pairs[j]);
      }
    }
    if (kept.size() == pairs.size()) break;
    pairs = std::move(kept);
    cv::Mat rvec;
    cv::Rodrigues(R, rvec);
    guess = FromRvecTvec(rvec, T);
  }
  cv::Mat rvec;
  cv::Rodrigues(R, rvec);
  r.right_from_left = FromRvecTvec(rvec, T);
  r.summary.rms_px = rms;
  r.summary.baseline_m = cv::norm(T);
  r.summary.pairs = int(pairs.size());
  double own = 0;
  for (size_t j = 0; j < pairs.size(); ++j) {
    ViewReport& rep = r.views[pairs[j].view];
    rep.used = true;
    rep.rms_px = pair_rms[j];
    own += pairs[j].own_rms_px * pairs[j].own_rms_px;
  }
  r.summary.own_rms_px = std::sqrt(own / double(pairs.size()));
  std::string fit =
      "RMS " + Fixed(rms, 4) + " px over " + std::to_string(pairs.size()) + " pairs (each camera alone: " + Fixed(r.summary.own_rms_px, 4) + " px)";
  if (!r.dropped.empty()) fit += "; " + std::to_string(r.dropped.size()) + " pairs dropped because their corners disagree";
  // The pairs that fit worst, named, for a result whose RMS is far above its views' own.
  auto worst = [&] {
    std::vector<size_t> order(pairs.size());
    for (size_t j = 0; j < order.size(); ++j) order[j] = j;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return pair_rms[a] > pair_rms[b]; });
    std::string s;
    for (size_t k = 0; k < order.size() && k < 5; ++k)
      s += (k ? "; " : "") + r.views[pairs[order[k]].view].name + " (" + Fixed(pair_rms[order[k]], 2) + " px, alone " +
           Fixed(pairs[order[k]].own_rms_px, 2) + " px)";
    return s;
  };
  const bool disagree = rms > o.min_pair_rms_px && rms > o.disagreement_factor * r.summary.own_rms_px;
  if (rms > o.max_rms_px) {
    if (disagree)
      return finish(Termination::kNoConvergence,
                    "the two cameras' corners disagree: stereo " + fit +
                        ", so the views fit each camera on its own but not one extrinsic (corners paired in another order, or "
                        "images paired wrongly?); the pairs that fit worst: " +
                        worst());
    return finish(Termination::kNoConvergence,
                  "stereo RMS over the limit of " + Fixed(o.max_rms_px, 2) + " px: " + fit + "; the corners fit poorly even in each camera alone");
  }
  if (disagree) fit += "; the correspondences disagree somewhat, the pairs that fit worst: " + worst();
  return finish(Termination::kConverged, fit);
}

}  // namespace hair::calib
