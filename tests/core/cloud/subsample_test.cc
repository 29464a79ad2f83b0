#include "adpro/cloud/subsample.h"

#include <set>

#include <gtest/gtest.h>

namespace adpro {
namespace {

PointCloud Line(std::size_t n) {
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) c.points.emplace_back(static_cast<float>(i), 0.f, 0.f);
  return c;
}

TEST(SubsampleTest, DistinctIndicesOfTheRequestedCount) {
  const auto idx = RandomSubsampleIndices(10000, 4096, 42);
  ASSERT_EQ(idx.size(), 4096u);
  const std::set<std::size_t> unique(idx.begin(), idx.end());
  EXPECT_EQ(unique.size(), 4096u);
  EXPECT_LT(*unique.rbegin(), 10000u);
}

TEST(SubsampleTest, SameSeedSameSampleOtherSeedOtherSample) {
  EXPECT_EQ(RandomSubsampleIndices(5000, 100, 7), RandomSubsampleIndices(5000, 100, 7));
  EXPECT_NE(RandomSubsampleIndices(5000, 100, 7), RandomSubsampleIndices(5000, 100, 8));
}

TEST(SubsampleTest, SmallCloudsAreKeptWhole) {
  const PointCloud c = Line(10);
  EXPECT_EQ(RandomSubsample(c, 4096, 1).size(), 10u);
  EXPECT_EQ(RandomSubsampleIndices(10, 50, 1).size(), 10u);
  EXPECT_TRUE(RandomSubsample(PointCloud{}, 5, 1).empty());
}

TEST(SubsampleTest, IsRoughlyUniform) {
  // Each of 1000 points is drawn with probability 0.3; over 200 seeds every point should
  // be chosen about 60 times. A biased sampler (e.g. favouring low indices) fails this.
  std::vector<int> hits(1000, 0);
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    for (std::size_t i : RandomSubsampleIndices(1000, 300, seed)) ++hits[i];
  }
  int low = 0, high = 0;
  for (std::size_t i = 0; i < 500; ++i) low += hits[i];
  for (std::size_t i = 500; i < 1000; ++i) high += hits[i];
  EXPECT_NEAR(static_cast<double>(low) / (low + high), 0.5, 0.02);
  for (int h : hits) {
    EXPECT_GT(h, 25);
    EXPECT_LT(h, 100);
  }
}

}  // namespace
}  // namespace adpro
