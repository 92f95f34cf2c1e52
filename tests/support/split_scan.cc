#include "tests/support/split_scan.h"

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

namespace hair::testing {

Result<PointCloud> LoadKinectDepthFrame(const std::string& tiff_path) {
  const cv::Mat d = cv::imread(tiff_path, cv::IMREAD_UNCHANGED);
  if (d.empty()) return InvalidArgument("cannot read the depth image " + tiff_path);
  if (d.type() != CV_16UC1) return InvalidArgument(tiff_path + ": expected a uint16 depth image in millimetres");
  constexpr double kF = 525, kCx = 320, kCy = 240;
  PointCloud c;
  for (int v = 0; v < d.rows; ++v)
    for (int u = 0; u < d.cols; ++u) {
      const uint16_t mm = d.at<uint16_t>(v, u);
      if (mm == 0) continue;
      const double z = mm * 1e-3;
      c.points.emplace_back(float((u - kCx) * z / kF), float((v - kCy) * z / kF), float(z));
    }
  return c;
}

SplitScan SplitAndMove(const PointCloud& cloud, double rotation_deg, double translation_m, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution coin(0.5);
  std::normal_distribution<double> g(0, 1);
  SplitScan s;
  for (const auto& p : cloud.points) (coin(rng) ? s.source : s.target).points.push_back(p);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.points) centre += p.cast<double>();
  centre /= double(std::max<size_t>(1, cloud.size()));
  const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  const Eigen::Matrix3d r = Eigen::AngleAxisd(rotation_deg * M_PI / 180, axis).toRotationMatrix();
  const RigidTransform moved(r, centre - r * centre + dir * translation_m);  // moved_from_original
  for (auto& p : s.source.points) p = (moved * p.cast<double>()).cast<float>();
  s.truth = moved.Inverse();
  return s;
}

RigidTransform BunnyTruth() {
  Eigen::Matrix4d m;
  m << 0.825336, 0, -0.564642, 0.037267, 0, 1, 0, 0, 0.564642, 0, 0.825336, 0.038325, 0, 0, 0, 1;
  return RigidTransform::FromMatrix(m);
}

}  // namespace hair::testing
