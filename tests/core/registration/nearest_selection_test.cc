#include "nearest_selection.h"

#include <algorithm>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace adpro::internal {
namespace {

// The definition KeepNearest must meet: a stable sort by distance, cut at k, put back in
// the list's order.
std::vector<Neighbor> Expected(const std::vector<Neighbor>& list, std::size_t k) {
  std::vector<std::size_t> order(list.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return list[a].squared_distance < list[b].squared_distance; });
  order.resize(std::min(k, order.size()));
  std::sort(order.begin(), order.end());
  std::vector<Neighbor> out;
  for (std::size_t i : order) out.push_back(list[i]);
  return out;
}

void ExpectEqual(const std::vector<Neighbor>& a, const std::vector<Neighbor>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].index, b[i].index) << "entry " << i;
    EXPECT_EQ(a[i].squared_distance, b[i].squared_distance) << "entry " << i;
  }
}

TEST(NearestSelectionTest, KeepsTheKNearestInTheListsOrderWithTiesToTheEarlierEntries) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 300; ++trial) {
    const std::size_t n = 1 + rng() % 400;
    const std::size_t k = rng() % (n + 20);
    // Few distinct values in some trials: many ties at the k-th distance; zeros included.
    const int levels = trial % 3 == 0 ? 4 : 1000000;
    std::vector<Neighbor> list(n);
    for (std::size_t i = 0; i < n; ++i) {
      list[i] = {static_cast<std::uint32_t>(rng()), static_cast<float>(rng() % levels) * 1e-4f};
    }
    std::vector<Neighbor> kept = list;
    KeepNearest(&kept, k);
    ExpectEqual(kept, Expected(list, k));
  }
}

TEST(NearestSelectionTest, ShortListsAndKZero) {
  std::vector<Neighbor> list = {{1, 0.5f}, {2, 0.1f}};
  KeepNearest(&list, 2);
  ExpectEqual(list, {{1, 0.5f}, {2, 0.1f}});
  KeepNearest(&list, 1);
  ExpectEqual(list, {{2, 0.1f}});
  KeepNearest(&list, 0);
  EXPECT_TRUE(list.empty());
}

}  // namespace
}  // namespace adpro::internal
