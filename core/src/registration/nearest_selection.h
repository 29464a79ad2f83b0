// internal: keeping the k nearest of a neighbour list, in the list's own order. The order
// matters downstream (the normals', smoothing's and FPFH's sums run in it), so it is defined
// here rather than left to a selection algorithm: the k nearest, ties at the k-th distance
// going to the earlier entries, in the order they came. Found by bisecting the k-th
// distance on its bits (non-negative floats order as their bit patterns) with vectorized
// counts, which on lists of ~100-300 neighbours costs a fraction of std::nth_element.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "adpro/cloud/kdtree.h"

namespace adpro::internal {

// Keeps the `k` nearest entries of `list` (squared distances >= 0, none NaN), in their order.
void KeepNearest(std::vector<Neighbor>* list, std::size_t k);

// Where KeepNearest cuts n > k >= 1 squared distances: entries below `kth` are kept, and of
// those equal to it the first `ties`.
struct NearestCut {
  float kth = 0.f;
  std::size_t ties = 0;
};
NearestCut FindNearestCut(const float* squared_distances, std::size_t n, std::size_t k);

// Applies a cut to the entries in their order: Keeps(d) says whether the next entry, at
// squared distance d, is one of the k kept (the first `ties` at the k-th distance are).
class NearestCutFilter {
 public:
  explicit NearestCutFilter(const NearestCut& cut) : kth_(cut.kth), ties_(cut.ties) {}
  bool Keeps(float squared_distance) {
    const bool tie = squared_distance == kth_ && ties_ > 0;
    ties_ -= tie ? 1 : 0;
    return squared_distance < kth_ || tie;
  }

 private:
  float kth_;
  std::size_t ties_;
};

}  // namespace adpro::internal
