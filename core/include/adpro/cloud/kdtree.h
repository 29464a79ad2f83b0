// A thin kd-tree over an adpro::PointCloud (nanoflann underneath), so that the
// algorithm files speak in adpro types only.
// Thread-safety: const queries may run concurrently once constructed.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/point_cloud.h"

namespace adpro {

struct Neighbor {
  std::uint32_t index = 0;
  float squared_distance = 0.f;
};

class PointKdTree {
 public:
  // `leaf_size`: the most points a leaf holds. Larger leaves build faster and search a
  // little slower; the answers are the same.
  static constexpr int kDefaultLeafSize = 10;
  explicit PointKdTree(const PointCloud& cloud, int leaf_size = kDefaultLeafSize);
  ~PointKdTree();
  PointKdTree(const PointKdTree&) = delete;
  PointKdTree& operator=(const PointKdTree&) = delete;

  // The k nearest points, closest first.
  std::vector<Neighbor> Nearest(const Eigen::Vector3f& query, int k) const;
  // The same into `out`, whose storage is reused: no allocation once it has held k, for
  // loops of many queries.
  void Nearest(const Eigen::Vector3f& query, int k, std::vector<Neighbor>* out) const;
  // The nearest point (squared distance infinity for an empty tree); no allocation.
  Neighbor Nearest1(const Eigen::Vector3f& query) const;
  // The nearest point at most sqrt(limit2) away, or squared distance infinity when there is
  // none: the same point as Nearest1 where that one is within the limit, found faster
  // because the limit prunes the search from the start.
  Neighbor Nearest1Within(const Eigen::Vector3f& query, float limit2) const;
  // The same point, found faster when the tree's point `hint` is near the query (the last
  // answer of a query that moved a little): its distance bounds the search.
  Neighbor Nearest1Within(const Eigen::Vector3f& query, float limit2, std::uint32_t hint) const;
 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace adpro
