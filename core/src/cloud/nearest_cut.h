// internal: where the k nearest of n squared distances are cut, ties at the k-th distance
// going to the earlier entries: the registration's neighbour lists (KeepNearest) and the
// predictor's point groups both keep their k nearest this way. Found by bisecting the k-th
// distance on its bits (non-negative floats order as their bit patterns) with vectorized
// counts, which on lists of ~100-1000 distances costs a fraction of std::nth_element, whose
// comparisons mispredict half the time.
#pragma once

#include <cstddef>

namespace adpro::internal {

// Where the k nearest of n > k >= 1 squared distances (>= 0, none NaN; +inf allowed) are
// cut: entries below `kth` are kept, and of those equal to it the first `ties`.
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
