#include "nearest_selection.h"

namespace adpro::internal {

void KeepNearest(std::vector<Neighbor>* list, std::size_t k) {
  const std::size_t n = list->size();
  if (n <= k) return;
  if (k == 0) {
    list->clear();
    return;
  }
  thread_local std::vector<float> distances;
  if (distances.size() < n) distances.resize(n);
  for (std::size_t i = 0; i < n; ++i) distances[i] = (*list)[i].squared_distance;
  NearestCutFilter filter(FindNearestCut(distances.data(), n, k));
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    (*list)[kept] = (*list)[i];
    kept += filter.Keeps(distances[i]) ? 1 : 0;
  }
  list->resize(k);
}

}  // namespace adpro::internal
