#include "adpro/cloud/kdtree.h"

#include <cmath>
#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace adpro {
namespace {

TEST(KdTreeTest, NearestWithinAgreesWithNearestAndTheLimit) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-0.1f, 0.1f);
  PointCloud cloud;
  for (int i = 0; i < 2000; ++i) cloud.points.emplace_back(u(rng), u(rng), u(rng));
  const PointKdTree tree(cloud);
  int within = 0, beyond = 0;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3f q(3 * u(rng), 3 * u(rng), 3 * u(rng));
    const float limit2 = 0.0004f * static_cast<float>(k % 7);  // 0 to 1.2 cm
    const Neighbor nearest = tree.Nearest1(q);
    const Neighbor bounded = tree.Nearest1Within(q, limit2);
    if (nearest.squared_distance <= limit2) {
      EXPECT_EQ(bounded.index, nearest.index);
      EXPECT_EQ(bounded.squared_distance, nearest.squared_distance);
      ++within;
    } else {
      EXPECT_EQ(bounded.squared_distance, std::numeric_limits<float>::infinity());
      ++beyond;
    }
  }
  EXPECT_GT(within, 100);
  EXPECT_GT(beyond, 100);
  // A point exactly at the limit counts.
  const Neighbor at = tree.Nearest1Within(cloud.points[5] + Eigen::Vector3f(0, 0, 0), 0.f);
  EXPECT_EQ(at.index, 5u);
  EXPECT_TRUE(std::isinf(PointKdTree(PointCloud{}).Nearest1Within(Eigen::Vector3f::Zero(), 1.f).squared_distance));
}

// A hint changes how fast the search is, not what it answers: the same point and distance
// as without it, for hints near and far, on duplicated points (ties), and for a hint that is
// not a point of the tree.
TEST(KdTreeTest, AHintGivesTheSamePointAsNoHint) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<float> u(-0.05f, 0.05f);
  PointCloud cloud;
  for (int i = 0; i < 1500; ++i) cloud.points.emplace_back(u(rng), u(rng), 0.2f * u(rng));
  for (int i = 0; i < 300; ++i) cloud.points.push_back(cloud.points[static_cast<std::size_t>(i)]);  // ties
  const PointKdTree tree(cloud);
  std::uniform_int_distribution<std::uint32_t> any(0, static_cast<std::uint32_t>(cloud.size() - 1));
  int found = 0;
  for (int k = 0; k < 3000; ++k) {
    const Eigen::Vector3f q = k % 3 == 0 ? cloud.points[any(rng)] : Eigen::Vector3f(u(rng), u(rng), u(rng));
    const float limit2 = k % 5 == 0 ? 1e-6f : 4e-4f;
    const Neighbor plain = tree.Nearest1Within(q, limit2);
    const std::uint32_t near_hint = tree.Nearest1(q + Eigen::Vector3f(0.002f, -0.001f, 0.f)).index;
    for (const std::uint32_t hint : {near_hint, any(rng), static_cast<std::uint32_t>(cloud.size() + 7)}) {
      const Neighbor hinted = tree.Nearest1Within(q, limit2, hint);
      ASSERT_EQ(hinted.index, plain.index) << k;
      ASSERT_EQ(hinted.squared_distance, plain.squared_distance) << k;
    }
    found += std::isfinite(plain.squared_distance) ? 1 : 0;
  }
  EXPECT_GT(found, 1000);
  EXPECT_LT(found, 3000);
}

// The leaf size changes how the tree is built, not what it answers: the nearest point and
// its distance are the brute-force scan's (to float rounding) for every leaf size (0 is
// taken as 1).
TEST(KdTreeTest, EveryLeafSizeGivesTheBruteForceNearest) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-0.1f, 0.1f);
  PointCloud cloud;
  for (int i = 0; i < 1500; ++i) cloud.points.emplace_back(u(rng), u(rng), u(rng));
  for (const int leaf : {0, 1, PointKdTree::kDefaultLeafSize, 64, 4096}) {
    const PointKdTree tree(cloud, leaf);
    for (int k = 0; k < 300; ++k) {
      const Eigen::Vector3f q(2 * u(rng), 2 * u(rng), 2 * u(rng));
      float best = std::numeric_limits<float>::infinity();
      for (const auto& p : cloud.points) best = std::min(best, (p - q).squaredNorm());
      const Neighbor nearest = tree.Nearest1(q);
      ASSERT_LT(nearest.index, cloud.size());
      EXPECT_NEAR(nearest.squared_distance, best, 1e-6f * best) << "leaf size " << leaf;
      EXPECT_NEAR((cloud.points[nearest.index] - q).squaredNorm(), best, 1e-6f * best) << "leaf size " << leaf;
    }
  }
}

// The buffered Nearest: the k smallest distances of a brute-force scan, closest first, each
// with a point at that distance; duplicates (equal distances) included; and the caller's
// storage reused once it has held k.
TEST(KdTreeTest, BufferedNearestIsTheBruteForceKNearestAndReusesItsStorage) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-0.1f, 0.1f);
  PointCloud cloud;
  for (int i = 0; i < 500; ++i) cloud.points.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < 50; ++i) cloud.points.push_back(cloud.points[static_cast<std::size_t>(i)]);  // duplicates
  const PointKdTree tree(cloud);
  std::vector<Neighbor> found;
  const Neighbor* storage = nullptr;
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3f query = q % 3 == 0 ? cloud.points[static_cast<std::size_t>(q % 50)]
                                             : Eigen::Vector3f(u(rng), u(rng), u(rng));
    const int k = 1 + q % 9;
    tree.Nearest(query, k, &found);
    if (k == 9) {
      if (storage == nullptr) storage = found.data();
      EXPECT_EQ(found.data(), storage) << "query " << q << ": the buffer was reallocated";
    }
    std::vector<float> brute;
    for (const auto& p : cloud.points) brute.push_back((p - query).squaredNorm());
    std::sort(brute.begin(), brute.end());
    ASSERT_EQ(found.size(), static_cast<std::size_t>(k));
    for (int j = 0; j < k; ++j) {
      // nanoflann sums the squares in its own order: equal to a few ulps.
      EXPECT_FLOAT_EQ(found[static_cast<std::size_t>(j)].squared_distance, brute[static_cast<std::size_t>(j)]) << q << " " << j;
      EXPECT_FLOAT_EQ((cloud.points[found[static_cast<std::size_t>(j)].index] - query).squaredNorm(),
                      found[static_cast<std::size_t>(j)].squared_distance);
    }
  }
  // More than the cloud holds: all of it; none asked or none there: nothing.
  tree.Nearest(Eigen::Vector3f::Zero(), 10000, &found);
  EXPECT_EQ(found.size(), cloud.size());
  EXPECT_TRUE(std::is_sorted(found.begin(), found.end(), [](const Neighbor& a, const Neighbor& b) {
    return a.squared_distance < b.squared_distance;
  }));
  tree.Nearest(Eigen::Vector3f::Zero(), 0, &found);
  EXPECT_TRUE(found.empty());
  PointKdTree(PointCloud{}).Nearest(Eigen::Vector3f::Zero(), 3, &found);
  EXPECT_TRUE(found.empty());
}

}  // namespace
}  // namespace adpro
