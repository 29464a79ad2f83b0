#include "adpro/cloud/kdtree.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nanoflann.hpp>

namespace adpro {
namespace {

// nanoflann's dataset interface over an adpro cloud (the cloud must outlive the tree).
struct CloudAdaptor {
  const PointCloud* cloud;
  std::size_t kdtree_get_point_count() const { return cloud->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const { return cloud->points[i][static_cast<Eigen::Index>(dim)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

// nanoflann result set for the nearest point closer than sqrt(bound2): the bound
// prunes the search from the start (KNNResultSet takes its first visited point as the bound).
// Ties keep the first point found, as KNNResultSet does.
class NearestWithinResult {
 public:
  explicit NearestWithinResult(float bound2) : best_(bound2) {}
  std::size_t size() const { return found_ ? 1 : 0; }
  bool full() const { return true; }
  bool addPoint(float distance, std::uint32_t index) {
    if (distance < best_) {
      best_ = distance;
      index_ = index;
      found_ = true;
    }
    return true;
  }
  float worstDist() const { return best_; }
  Neighbor Result() const {
    return found_ ? Neighbor{index_, best_} : Neighbor{0, std::numeric_limits<float>::infinity()};
  }

 private:
  float best_;
  std::uint32_t index_ = 0;
  bool found_ = false;
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor,
                                                 3, std::uint32_t>;

}  // namespace

// nanoflann rather than PCL's KdTreeFLANN: FLANN opens an OpenMP region for every single
// query, which cost more than the search itself in the per-point feature passes.
struct PointKdTree::Impl {
  Impl(const PointCloud& c, int leaf_size)
      : cloud(c), adaptor{&cloud}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size)) {
    if (!cloud.empty()) tree.buildIndex();
  }
  PointCloud cloud;  // owned copy: the caller's cloud may move or die
  CloudAdaptor adaptor;
  Tree tree;
};

PointKdTree::PointKdTree(const PointCloud& cloud, int leaf_size)
    : impl_(std::make_unique<Impl>(cloud, std::max(1, leaf_size))) {}

PointKdTree::~PointKdTree() = default;

std::vector<Neighbor> PointKdTree::Nearest(const Eigen::Vector3f& query, int k) const {
  std::vector<Neighbor> out;
  Nearest(query, k, &out);
  return out;
}

void PointKdTree::Nearest(const Eigen::Vector3f& query, int k, std::vector<Neighbor>* out) const {
  out->clear();
  if (impl_->cloud.empty() || k <= 0) return;
  const std::size_t kk = std::min<std::size_t>(static_cast<std::size_t>(k), impl_->cloud.size());
  // nanoflann's own result set over arrays that only grow with the largest k asked.
  thread_local std::vector<std::uint32_t> idx;
  thread_local std::vector<float> d2;
  if (idx.size() < kk) {
    idx.resize(kk);
    d2.resize(kk);
  }
  nanoflann::KNNResultSet<float, std::uint32_t> results(kk);
  results.init(idx.data(), d2.data());
  impl_->tree.findNeighbors(results, query.data(), nanoflann::SearchParams());
  for (std::size_t i = 0; i < results.size(); ++i) out->push_back({idx[i], d2[i]});
}

Neighbor PointKdTree::Nearest1(const Eigen::Vector3f& query) const {
  std::uint32_t idx = 0;
  float d2 = std::numeric_limits<float>::infinity();
  if (impl_->cloud.empty()) return {0, d2};
  nanoflann::KNNResultSet<float, std::uint32_t> results(1);
  results.init(&idx, &d2);
  impl_->tree.findNeighbors(results, query.data(), nanoflann::SearchParams());
  return {idx, d2};
}

Neighbor PointKdTree::Nearest1Within(const Eigen::Vector3f& query, float limit2) const {
  // Strictly below the next float: every point at most sqrt(limit2) away qualifies.
  NearestWithinResult result(std::nextafter(limit2, std::numeric_limits<float>::infinity()));
  if (!impl_->cloud.empty()) impl_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  return result.Result();
}

Neighbor PointKdTree::Nearest1Within(const Eigen::Vector3f& query, float limit2, std::uint32_t hint) const {
  if (hint >= impl_->cloud.size()) return Nearest1Within(query, limit2);
  // Any bound at or above the nearest point's distance gives the same point: the search
  // visits a subset of the nodes, in the same order, and keeps the first point it finds at
  // the least distance. The hint's distance is widened by a few roundings so that the
  // tree's cell distances, summed otherwise, cannot prune the hint's own cell.
  const Eigen::Vector3f& h = impl_->cloud.points[hint];
  const float dx = query.x() - h.x(), dy = query.y() - h.y(), dz = query.z() - h.z();
  const float bound2 = (dx * dx + dy * dy + dz * dz) * 1.0001f + std::numeric_limits<float>::min();
  if (!(bound2 < limit2)) return Nearest1Within(query, limit2);
  const Neighbor nn = Nearest1Within(query, bound2);
  return nn.squared_distance <= bound2 ? nn : Nearest1Within(query, limit2);
}

}  // namespace adpro
