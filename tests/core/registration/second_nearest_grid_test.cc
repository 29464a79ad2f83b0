#include "second_nearest_grid.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "adpro/cloud/kdtree.h"

namespace adpro::internal {
namespace {

// Every cloud point's answer and every off-cloud query's is the kd-tree's second nearest,
// to the bit.
void ExpectKdTreeAnswers(const PointCloud& cloud, std::uint32_t seed) {
  const SecondNearestGrid grid(cloud);
  ASSERT_TRUE(grid.ok());
  const PointKdTree tree(cloud);
  for (const Eigen::Vector3f& p : cloud.points) {
    ASSERT_EQ(grid.SecondNearest(p), tree.Nearest(p, 2)[1].squared_distance);
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (int k = 0; k < 500; ++k) {
    const Eigen::Vector3f q(u(rng), u(rng), u(rng));
    ASSERT_EQ(grid.SecondNearest(q), tree.Nearest(q, 2)[1].squared_distance) << "query " << k;
  }
}

TEST(SecondNearestGridTest, AnswersAsTheKdTreeOnSurfacesVolumesAndClusters) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  PointCloud plane, volume, clustered;
  for (int i = 0; i < 2000; ++i) plane.points.emplace_back(u(rng), u(rng), 0.01f * u(rng));
  for (int i = 0; i < 2000; ++i) volume.points.emplace_back(u(rng), u(rng), u(rng));
  // Sparse points in a volume beside a tight cluster: their nearest neighbours lie several
  // cells away, past the first 27 cells.
  for (int i = 0; i < 300; ++i) clustered.points.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < 1000; ++i) clustered.points.emplace_back(0.02f * u(rng), 0.02f * u(rng), 0.02f * u(rng));
  ExpectKdTreeAnswers(plane, 2);
  ExpectKdTreeAnswers(volume, 3);
  ExpectKdTreeAnswers(clustered, 4);
}

TEST(SecondNearestGridTest, DuplicatesLinesAndFarPoints) {
  PointCloud cloud;
  for (int i = 0; i < 50; ++i) cloud.points.emplace_back(0.003f * static_cast<float>(i), 0.f, 0.f);
  ExpectKdTreeAnswers(cloud, 5);  // a line
  cloud.points.push_back(cloud.points[7]);  // a duplicate: 0
  EXPECT_EQ(SecondNearestGrid(cloud).SecondNearest(cloud.points[7]), 0.f);
  cloud.points.emplace_back(300.f, -200.f, 50.f);  // coarsens the grid
  ExpectKdTreeAnswers(cloud, 6);
  PointCloud same;
  same.points.assign(5, Eigen::Vector3f(1.f, 2.f, 3.f));
  EXPECT_FALSE(SecondNearestGrid(same).ok());
  PointCloud one;
  one.points.emplace_back(0.f, 0.f, 0.f);
  EXPECT_FALSE(SecondNearestGrid(one).ok());
  PointCloud stray = cloud;  // a non-finite point: no cell holds it, the kd-tree answers instead
  stray.points[3].y() = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(SecondNearestGrid(stray).ok());
  stray.points[3].y() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(SecondNearestGrid(stray).ok());
}

}  // namespace
}  // namespace adpro::internal
