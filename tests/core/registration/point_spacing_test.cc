#include "adpro/registration/point_spacing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "adpro/cloud/kdtree.h"
#include "adpro/cloud/subsample.h"

namespace adpro {
namespace {

// The definition: each sampled point's second nearest by a kd-tree (the first is itself),
// the median of those distances.
double ReferenceMedian(const PointCloud& cloud, std::size_t sample_size, std::uint64_t seed) {
  const PointKdTree tree(cloud);
  std::vector<double> d;
  for (std::size_t i : RandomSubsampleIndices(cloud.size(), sample_size, seed)) {
    const std::vector<Neighbor> nn = tree.Nearest(cloud.points[i], 2);
    d.push_back(std::sqrt(static_cast<double>(nn[1].squared_distance)));
  }
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// A tabletop (a plane, a box's walls and a cylinder), as the registration's crops are.
PointCloud Tabletop(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  PointCloud cloud;
  while (cloud.size() < n) {
    const float a = u(rng), b = u(rng), which = u(rng);
    if (which < 0.5f) {
      cloud.points.emplace_back(0.3f * a - 0.15f, 0.2f * b - 0.1f, 0.f);
    } else if (which < 0.75f) {
      cloud.points.emplace_back(0.06f * a - 0.03f, which < 0.62f ? -0.03f : 0.03f, 0.1f * b);
    } else {
      const float t = 6.2831853f * a;
      cloud.points.emplace_back(0.08f + 0.02f * std::cos(t), 0.05f + 0.02f * std::sin(t), 0.12f * b);
    }
  }
  return cloud;
}

void ExpectReference(const PointCloud& cloud, std::size_t sample_size = 1024, std::uint64_t seed = 1) {
  const CloudScale scale = EstimateCloudScale(cloud, sample_size, seed);
  EXPECT_EQ(scale.median_nn_distance_m, ReferenceMedian(cloud, sample_size, seed)) << cloud.size() << " points";
  EXPECT_GT(scale.diagonal_m, 0.0);
}

TEST(PointSpacingTest, TheMedianIsTheKdTreesOnSurfacesAndVolumes) {
  for (std::size_t n : {2u, 3u, 40u, 512u, 3000u}) ExpectReference(Tabletop(n, static_cast<std::uint32_t>(n)));
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  PointCloud volume;
  for (int i = 0; i < 2000; ++i) volume.points.emplace_back(u(rng), u(rng), u(rng));
  ExpectReference(volume);
  // A sample of a larger cloud: the same seeded points.
  ExpectReference(Tabletop(5000, 3), 1024, 11);
}

TEST(PointSpacingTest, DuplicatesLinesAndAStrayPoint) {
  PointCloud dup = Tabletop(300, 4);
  for (int i = 0; i < 200; ++i) dup.points.push_back(dup.points[static_cast<std::size_t>(i)]);
  ExpectReference(dup);  // most points have a twin: distance 0 counts
  EXPECT_EQ(EstimateCloudScale(dup).median_nn_distance_m, 0.0);
  PointCloud line;
  for (int i = 0; i < 100; ++i) line.points.emplace_back(0.001f * static_cast<float>(i * i % 97), 0.f, 0.f);
  ExpectReference(line);
  PointCloud stray = Tabletop(800, 5);
  stray.points.emplace_back(500.f, -300.f, 40.f);  // the grid coarsens to hold it
  ExpectReference(stray);
  PointCloud same;
  same.points.assign(10, Eigen::Vector3f(1.f, 2.f, 3.f));
  EXPECT_EQ(EstimateCloudScale(same).median_nn_distance_m, 0.0);
  PointCloud one;
  one.points.emplace_back(0.f, 0.f, 0.f);
  EXPECT_EQ(EstimateCloudScale(one).median_nn_distance_m, 0.0);
  // A non-finite point: the kd-tree answers, as before.
  PointCloud bad = Tabletop(100, 6);
  bad.points[3].x() = std::numeric_limits<float>::quiet_NaN();
  const CloudScale s = EstimateCloudScale(bad);
  EXPECT_TRUE(std::isfinite(s.median_nn_distance_m));
}

}  // namespace
}  // namespace adpro
