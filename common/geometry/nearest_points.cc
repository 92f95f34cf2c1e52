#include "common/geometry/nearest_points.h"

#include <nanoflann.hpp>
#include <utility>

namespace hair {
namespace {

struct PointsAdaptor {
  const std::vector<Eigen::Vector3f>* points;
  size_t kdtree_get_point_count() const { return points->size(); }
  float kdtree_get_pt(size_t i, size_t d) const { return (*points)[i][Eigen::Index(d)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>, PointsAdaptor, 3, uint32_t>;

}  // namespace

struct NearestPoints::Impl {
  explicit Impl(const std::vector<Eigen::Vector3f>& points) : adaptor{&points}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {}
  PointsAdaptor adaptor;
  KdTree tree;
};

NearestPoints::NearestPoints(const std::vector<Eigen::Vector3f>& points) : impl_(std::make_unique<Impl>(points)) {}
NearestPoints::~NearestPoints() = default;

size_t NearestPoints::size() const { return impl_->adaptor.points->size(); }

bool NearestPoints::Nearest(const Eigen::Vector3f& q, uint32_t* index, float* dist2) const {
  if (size() == 0) return false;
  nanoflann::KNNResultSet<float, uint32_t> rs(1);
  rs.init(index, dist2);
  impl_->tree.findNeighbors(rs, q.data(), nanoflann::SearchParams());
  return rs.size() == 1;
}

void NearestPoints::KNearest(const Eigen::Vector3f& q, size_t k, std::vector<uint32_t>* indices) const {
  indices->clear();
  if (size() == 0 || k == 0) return;
  indices->resize(std::min(k, size()));
  std::vector<float> dist2(indices->size());
  indices->resize(impl_->tree.knnSearch(q.data(), indices->size(), indices->data(), dist2.data()));
}

void NearestPoints::WithinRadius(const Eigen::Vector3f& q, float radius_m, std::vector<uint32_t>* indices) const {
  indices->clear();
  if (size() == 0) return;
  std::vector<std::pair<uint32_t, float>> found;
  nanoflann::SearchParams params;
  params.sorted = false;
  impl_->tree.radiusSearch(q.data(), radius_m * radius_m, found, params);
  indices->reserve(found.size());
  for (const auto& f : found) indices->push_back(f.first);
}

}  // namespace hair
