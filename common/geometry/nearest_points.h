// Nearest-neighbour search over 3D points (a nanoflann kd-tree): the one kd-tree that fusion and
// eval search with.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

namespace hair {

class NearestPoints {
 public:
  // Keeps a reference to `points`, which must outlive it and stay unchanged.
  explicit NearestPoints(const std::vector<Eigen::Vector3f>& points);
  ~NearestPoints();
  NearestPoints(const NearestPoints&) = delete;
  NearestPoints& operator=(const NearestPoints&) = delete;

  size_t size() const;
  // The nearest point's index and squared distance; false for an empty cloud.
  bool Nearest(const Eigen::Vector3f& query, uint32_t* index, float* dist2) const;
  // The min(k, size()) nearest points' indices, nearest first.
  void KNearest(const Eigen::Vector3f& query, size_t k, std::vector<uint32_t>* indices) const;
  // The indices of every point closer than radius_m, in no particular order.
  void WithinRadius(const Eigen::Vector3f& query, float radius_m, std::vector<uint32_t>* indices) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hair
