#include "adpro/cloud/kdtree.h"

#include <cmath>
#include <limits>
#include <random>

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

}  // namespace
}  // namespace adpro
