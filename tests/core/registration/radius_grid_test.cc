#include "radius_grid.h"

#include "nearest_selection.h"

#include <algorithm>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace adpro::internal {
namespace {

std::vector<std::uint32_t> Sorted(std::vector<Neighbor> found) {
  std::vector<std::uint32_t> ids;
  for (const Neighbor& n : found) ids.push_back(n.index);
  std::sort(ids.begin(), ids.end());
  return ids;
}

TEST(RadiusGridTest, FindsExactlyThePointsWithinTheRadiusAnywhere) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  PointCloud cloud;
  for (int i = 0; i < 3000; ++i) cloud.points.emplace_back(u(rng), u(rng), 0.3f * u(rng));
  const float radius = 0.03f;
  const RadiusGrid grid(cloud, radius);
  std::vector<Neighbor> found;
  // Queries at the points, between them and outside the cloud's box (below its origin too).
  std::vector<Eigen::Vector3f> queries(cloud.points.begin(), cloud.points.begin() + 200);
  for (int i = 0; i < 100; ++i) queries.emplace_back(1.3f * u(rng), 1.3f * u(rng), 1.3f * u(rng));
  queries.emplace_back(-0.21f, -0.21f, -0.07f);
  for (const Eigen::Vector3f& q : queries) {
    grid.Neighbors(q, 0, &found);
    std::vector<Neighbor> expected;
    for (std::uint32_t i = 0; i < cloud.size(); ++i) {
      const float d2 = (cloud.points[i] - q).squaredNorm();
      if (d2 <= radius * radius) expected.push_back({i, d2});
    }
    ASSERT_EQ(Sorted(found), Sorted(expected));
    for (const Neighbor& n : found) EXPECT_FLOAT_EQ(n.squared_distance, (cloud.points[n.index] - q).squaredNorm());
  }
}

TEST(RadiusGridTest, KeepsTheClosestWhenCapped) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(0.f, 0.05f);
  PointCloud cloud;
  for (int i = 0; i < 2000; ++i) cloud.points.emplace_back(u(rng), u(rng), u(rng));
  const RadiusGrid grid(cloud, 0.02);
  std::vector<Neighbor> found;
  const Eigen::Vector3f q(0.025f, 0.025f, 0.025f);
  grid.Neighbors(q, 30, &found);
  ASSERT_EQ(found.size(), 30u);
  std::vector<float> all;
  for (const auto& p : cloud.points) all.push_back((p - q).squaredNorm());
  std::sort(all.begin(), all.end());
  for (const Neighbor& n : found) EXPECT_LE(n.squared_distance, all[29]);
}

// The cap keeps what KeepNearest keeps of the whole list, in the grid's order: the order the
// features' sums run in does not depend on a selection algorithm.
TEST(RadiusGridTest, TheCappedListIsTheUncappedOnesNearestInItsOrder) {
  std::mt19937 rng(6);
  std::uniform_real_distribution<float> u(0.f, 0.05f);
  PointCloud cloud;
  for (int i = 0; i < 3000; ++i) cloud.points.emplace_back(u(rng), u(rng), 0.2f * u(rng));
  const RadiusGrid grid(cloud, 0.01);
  std::vector<Neighbor> capped, all;
  for (int i = 0; i < 200; ++i) {
    grid.Neighbors(cloud.points[static_cast<std::size_t>(i)], 20, &capped);
    grid.Neighbors(cloud.points[static_cast<std::size_t>(i)], 0, &all);
    KeepNearest(&all, 20);
    ASSERT_EQ(capped.size(), all.size());
    for (std::size_t k = 0; k < all.size(); ++k) {
      EXPECT_EQ(capped[k].index, all[k].index);
      EXPECT_EQ(capped[k].squared_distance, all[k].squared_distance);
    }
  }
}

// The AVX-512 kernel (where the CPU has it) and the portable one find the same hits with the
// same bits, in the same order.
TEST(RadiusGridTest, EveryKernelFindsTheSameHitsInTheSameOrder) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.f, 0.05f);
  PointCloud cloud;
  for (int i = 0; i < 2500; ++i) cloud.points.emplace_back(u(rng), u(rng), 0.3f * u(rng));
  const RadiusGrid grid(cloud, 0.008);
  std::vector<Neighbor> chosen, portable;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3f q = cloud.points[static_cast<std::size_t>(i)] + Eigen::Vector3f(0.001f, 0.f, 0.f);
    for (int cap : {0, 7}) {
      grid.Neighbors(q, cap, &chosen);
      DisableRadiusGridAvx512(true);
      grid.Neighbors(q, cap, &portable);
      DisableRadiusGridAvx512(false);
      ASSERT_EQ(chosen.size(), portable.size());
      for (std::size_t k = 0; k < chosen.size(); ++k) {
        EXPECT_EQ(chosen[k].index, portable[k].index);
        EXPECT_EQ(chosen[k].squared_distance, portable[k].squared_distance);
      }
    }
  }
}

}  // namespace
}  // namespace adpro::internal
