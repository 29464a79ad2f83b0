// internal: keeping the k nearest of a neighbour list, in the list's own order. The order
// matters downstream (the normals', smoothing's and FPFH's sums run in it), so it is defined
// here rather than left to a selection algorithm: the k nearest, ties at the k-th distance
// going to the earlier entries, in the order they came (cloud/nearest_cut.h's cut).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "adpro/cloud/kdtree.h"
#include "cloud/nearest_cut.h"

namespace adpro::internal {

// Keeps the `k` nearest entries of `list` (squared distances >= 0, none NaN), in their order.
void KeepNearest(std::vector<Neighbor>* list, std::size_t k);

}  // namespace adpro::internal
