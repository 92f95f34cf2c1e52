// Our clouds to PCL's and back, for the fusion .cc files only: PCL headers stay out of the
// headers the rest of the tree includes.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "common/core/point_cloud.h"

namespace hair::fusion {

// Positions, and colour and normals where the cloud has them (black and zero otherwise).
inline pcl::PointCloud<pcl::PointXYZRGBNormal>::Ptr ToPcl(const PointCloud& c) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointXYZRGBNormal>>();
  out->resize(c.size());
  const bool colour = c.colors.size() == c.size(), normals = c.normals.size() == c.size();
  for (size_t i = 0; i < c.size(); ++i) {
    auto& p = (*out)[i];
    p.getVector3fMap() = c.points[i];
    if (colour) p.r = c.colors[i][0], p.g = c.colors[i][1], p.b = c.colors[i][2];
    p.getNormalVector3fMap() = normals ? c.normals[i] : Eigen::Vector3f::Zero();
  }
  return out;
}

inline PointCloud FromPcl(const pcl::PointCloud<pcl::PointXYZRGBNormal>& c, bool colour, bool normals) {
  PointCloud out;
  out.points.reserve(c.size());
  for (const auto& p : c) {
    out.points.push_back(p.getVector3fMap());
    if (colour) out.colors.push_back({p.r, p.g, p.b});
    if (normals) {
      Eigen::Vector3f n = p.getNormalVector3fMap();
      out.normals.push_back(n.norm() > 0 ? Eigen::Vector3f(n.normalized()) : n);
    }
  }
  return out;
}

}  // namespace hair::fusion
