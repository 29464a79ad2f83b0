// internal: fixed-radius neighbour search on a uniform grid whose cells are as large as
// the radius, so every neighbour of a point lies in the 27 cells around it. For the
// one-radius-per-cloud searches of feature computation it measured a little faster than
// nanoflann's radius search (23.5 vs 28 ms for 4096 queries with ~220 hits each) and
// needs no result-set plumbing. Thread-safety: const queries may run concurrently.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/point_cloud.h"
#include "adpro/cloud/kdtree.h"

namespace adpro::internal {

class RadiusGrid {
 public:
  // `cloud` must outlive the grid; radius > 0.
  RadiusGrid(const PointCloud& cloud, double radius);

  // Points within the radius of `query` (itself included when it is a cloud point), in the
  // grid's order; when more than max_neighbors (> 0), the closest max_neighbors in that order
  // (KeepNearest).
  void Neighbors(const Eigen::Vector3f& query, int max_neighbors, std::vector<Neighbor>* out) const;

 private:
  std::int64_t Key(int x, int y, int z) const;
  Eigen::Vector3i Cell(const Eigen::Vector3f& p) const;

  const PointCloud& cloud_;
  float radius2_;
  float inverse_cell_;
  Eigen::Vector3f origin_;
  std::vector<std::uint32_t> order_;  // point indices sorted by cell key
  // The points in that order, one array per coordinate: a cell's candidates are contiguous
  // in memory (the subsampled clouds come in random order) and their distances vectorize.
  std::vector<float> xs_, ys_, zs_;
  // The occupied cells' keys, ascending, and where each cell's points start in order_
  // (cell_start_[c] .. cell_start_[c + 1]). z is the key's lowest field, so the three cells
  // (x, y, z - 1 .. z + 1) of a column are one contiguous run of points.
  std::vector<std::int64_t> cell_keys_;
  std::vector<std::uint32_t> cell_start_;
};

// Tests only: true makes Neighbors run its portable kernel on AVX-512 CPUs too (both give the
// same bits); false restores the default choice.
void DisableRadiusGridAvx512(bool disabled);

}  // namespace adpro::internal
