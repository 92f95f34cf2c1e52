#include "server/calib/pairwise.h"

#include "server/calib/board_depth.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace hair::calib {
namespace {

Status CheckPairs(const CornerPairs& p) {
  if (p.in_a.size() != p.in_b.size())
    return InvalidArgument("corner lists differ in length: " + std::to_string(p.in_a.size()) + " and " + std::to_string(p.in_b.size()));
  if (p.cols < 2 || p.in_a.size() < size_t(2 * p.cols))
    return InvalidArgument("need at least two rows of corners, got " + std::to_string(p.in_a.size()));
  return Status::Ok();
}

// The least-squares plane's centroid and unit normal, turned towards the camera (-z side).
void FitBoardPlane(const std::vector<Eigen::Vector3d>& pts, Eigen::Vector3d* centre, Eigen::Vector3d* normal) {
  if (!FitPlane(pts, centre, normal)) *normal = Eigen::Vector3d(0, 0, -1);  // CheckPairs has ruled this out
  if (normal->dot(*centre) > 0) *normal = -*normal;                         // the camera sits at the origin, in front of the printed side
}

// The board's row direction: the mean of the vectors from each row's first corner to its last.
Eigen::Vector3d RowDirection(const std::vector<Eigen::Vector3d>& pts, int cols) {
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  for (size_t r = 0; r + size_t(cols) <= pts.size(); r += size_t(cols)) d += pts[r + size_t(cols) - 1] - pts[r];
  return d.normalized();
}

}  // namespace

Result<RigidTransform> BoardPlaneExtrinsic(const CornerPairs& p) {
  HAIR_RETURN_IF_ERROR(CheckPairs(p));
  Eigen::Vector3d ca, na, cb, nb;
  FitBoardPlane(p.in_a, &ca, &na);
  FitBoardPlane(p.in_b, &cb, &nb);
  // (3.9), corrected: the axis is na x nb.
  const Eigen::Vector3d axis = na.cross(nb);
  const double angle = std::atan2(axis.norm(), na.dot(nb));
  Eigen::Matrix3d r1 = axis.norm() < 1e-12 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  // The free turn about B's normal: take A's row direction, rotated, onto B's, both projected
  // into B's board plane.
  Eigen::Vector3d xa = r1 * RowDirection(p.in_a, p.cols), xb = RowDirection(p.in_b, p.cols);
  xa = (xa - xa.dot(nb) * nb).normalized();
  xb = (xb - xb.dot(nb) * nb).normalized();
  const double twist = std::atan2(xa.cross(xb).dot(nb), xa.dot(xb));
  const Eigen::Matrix3d r = Eigen::AngleAxisd(twist, nb).toRotationMatrix() * r1;
  return RigidTransform(r, cb - r * ca);
}

Status CorrespondenceOptions::Validate() const {
  if (!(outlier_factor > 1)) return InvalidArgument("outlier_factor must be above 1");
  if (!(min_outlier_m > 0)) return InvalidArgument("min_outlier_m must be positive");
  return Status::Ok();
}

Result<CorrespondenceResult> CornerCorrespondenceExtrinsic(const CorrespondenceOptions& o, const CornerPairs& p) {
  HAIR_RETURN_IF_ERROR(CheckPairs(p));
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::vector<size_t> keep(p.in_a.size());
  for (size_t i = 0; i < keep.size(); ++i) keep[i] = i;
  CorrespondenceResult r;
  for (int round = 0; round < 10; ++round) {
    if (keep.size() < 3) return FailedPrecondition("fewer than 3 corners left after rejecting outliers");
    Eigen::Matrix3Xd a(3, long(keep.size())), b(3, long(keep.size()));
    for (size_t j = 0; j < keep.size(); ++j) {
      a.col(long(j)) = p.in_a[keep[j]];
      b.col(long(j)) = p.in_b[keep[j]];
    }
    const Eigen::Matrix4d m = Eigen::umeyama(a, b, false);
    r.b_from_a = RigidTransform(Eigen::Matrix3d(m.topLeftCorner<3, 3>()), Eigen::Vector3d(m.topRightCorner<3, 1>()));
    std::vector<double> res(keep.size());
    double sum = 0;
    for (size_t j = 0; j < keep.size(); ++j) {
      res[j] = (r.b_from_a * p.in_a[keep[j]] - p.in_b[keep[j]]).norm();
      sum += res[j] * res[j];
    }
    r.rms_m = std::sqrt(sum / double(keep.size()));
    std::vector<double> sorted = res;
    std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
    const double limit = std::max(o.min_outlier_m, o.outlier_factor * sorted[sorted.size() / 2]);
    std::vector<size_t> next;
    for (size_t j = 0; j < keep.size(); ++j)
      if (res[j] <= limit) next.push_back(keep[j]);
    if (next.size() == keep.size()) break;
    keep = next;
  }
  r.used = int(keep.size());
  r.dropped = int(p.in_a.size() - keep.size());
  return r;
}

}  // namespace hair::calib
