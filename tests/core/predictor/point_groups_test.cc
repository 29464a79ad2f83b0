// The grouping against its definition: each center's k nearest points by (squared distance,
// index), as a partial sort chooses them, ties (duplicate points) included; a group's rows
// are compared as a set (the PointNet max-pools them: their order is free).
#include "point_groups.h"

#include <algorithm>
#include <array>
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

using Row = std::array<float, 3>;

void ExpectDefinition(const std::vector<Eigen::Vector3f>& points, int groups, int k) {
  const float scale = 10.f;
  GroupScratch scratch;  // shared by the groups, as the encode shares it
  for (int g = 0; g < groups; ++g) {
    std::vector<float> local(static_cast<std::size_t>(3 * k));
    GroupOne(points, g, k, scale, local.data(), &scratch);
    const Eigen::Vector3f& c = points[static_cast<std::size_t>(g)];
    std::vector<Row> want, have;
    for (std::int32_t i : NearestByDefinition(points, static_cast<std::size_t>(g), k)) {
      const Eigen::Vector3f& p = points[static_cast<std::size_t>(i)];
      want.push_back({(p.x() - c.x()) * scale, (p.y() - c.y()) * scale, (p.z() - c.z()) * scale});
    }
    for (int j = 0; j < k; ++j) {
      const auto row = static_cast<std::size_t>(3 * j);
      have.push_back({local[row], local[row + 1], local[row + 2]});
    }
    std::sort(want.begin(), want.end());
    std::sort(have.begin(), have.end());
    ASSERT_EQ(have, want) << "group " << g;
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
  // Every distance zero: the k-th is the smallest possible one.
  ExpectDefinition(std::vector<Eigen::Vector3f>(50, Eigen::Vector3f(0.5f, -0.25f, 0.f)), 2, 10);
  // Distances that overflow to infinity (points far outside the workspace, still finite).
  std::vector<Eigen::Vector3f> far = points;
  far.resize(200);
  for (int i = 100; i < 200; ++i) far[static_cast<std::size_t>(i)] = Eigen::Vector3f(3e19f * static_cast<float>(i % 2 ? 1 : -1), 0.f, 0.f);
  ExpectDefinition(far, 4, 150);
}

}  // namespace
}  // namespace adpro::predictor_internal
