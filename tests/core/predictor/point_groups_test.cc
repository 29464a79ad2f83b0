// The grouping against its definition: each center's k nearest points by (squared distance,
// index), nearest first, as a partial sort gives them; ties (duplicate points) included.
#include "point_groups.h"

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace adpro::predictor_internal {
namespace {

std::vector<std::int32_t> NearestByDefinition(const std::vector<Eigen::Vector3f>& points, std::size_t center, int k) {
  std::vector<float> d(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const float dx = points[center].x() - points[i].x();
    const float dy = points[center].y() - points[i].y();
    const float dz = points[center].z() - points[i].z();
    const float xy = dx * dx + dy * dy;
    d[i] = xy + dz * dz;
  }
  std::vector<std::int32_t> order(points.size());
  std::iota(order.begin(), order.end(), 0);
  std::partial_sort(order.begin(), order.begin() + k, order.end(), [&](std::int32_t a, std::int32_t b) {
    return d[static_cast<std::size_t>(a)] < d[static_cast<std::size_t>(b)] ||
           (d[static_cast<std::size_t>(a)] == d[static_cast<std::size_t>(b)] && a < b);
  });
  order.resize(static_cast<std::size_t>(k));
  return order;
}

void ExpectDefinition(const std::vector<Eigen::Vector3f>& points, int groups, int k) {
  const float scale = 10.f;
  const PointGroups got = GroupPoints(points, groups, k, scale);
  ASSERT_EQ(got.local.rows(), static_cast<Eigen::Index>(groups) * k);
  for (int g = 0; g < groups; ++g) {
    const Eigen::Vector3f& c = points[static_cast<std::size_t>(g)];
    const std::vector<std::int32_t> want = NearestByDefinition(points, static_cast<std::size_t>(g), k);
    for (int j = 0; j < k; ++j) {
      const Eigen::Vector3f& p = points[static_cast<std::size_t>(want[static_cast<std::size_t>(j)])];
      for (int a = 0; a < 3; ++a) {
        ASSERT_EQ(got.local(static_cast<Eigen::Index>(g) * k + j, a), (p[a] - c[a]) * scale)
            << "group " << g << ", neighbour " << j << ", axis " << a;
      }
    }
  }
}

TEST(PointGroupsTest, TheKNearestOfEachCenterByDistanceThenIndex) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 1024; ++i) points.emplace_back(u(rng), u(rng), u(rng));
  ExpectDefinition(points, 32, 128);
  // Ties: every point three times over, on a coarse lattice where many distances are equal.
  std::vector<Eigen::Vector3f> lattice;
  for (int i = 0; i < 90; ++i) {
    const Eigen::Vector3f p(static_cast<float>(i % 5) * 0.25f, static_cast<float>((i / 5) % 3) * 0.25f,
                            static_cast<float>(i / 15) * 0.25f);
    lattice.insert(lattice.end(), 3, p);
  }
  std::shuffle(lattice.begin(), lattice.end(), rng);
  ExpectDefinition(lattice, 8, 64);
  ExpectDefinition(lattice, 4, static_cast<int>(lattice.size()));  // every point
}

}  // namespace
}  // namespace adpro::predictor_internal
