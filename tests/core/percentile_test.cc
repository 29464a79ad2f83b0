#include "adpro/percentile.h"

#include <gtest/gtest.h>

namespace adpro {
namespace {

TEST(PercentileTest, NearestRank) {
  std::vector<double> v = {5, 1, 4, 2, 3};
  EXPECT_EQ(Percentile(v, 0.5), 3);
  EXPECT_EQ(Percentile(v, 0.99), 5);
  EXPECT_EQ(Percentile(v, 0.0), 1);
  EXPECT_EQ(Percentile(v, 0.2), 1);
  EXPECT_EQ(Percentile(v, 0.21), 2);
  std::vector<double> empty;
  EXPECT_EQ(Percentile(empty, 0.5), 0);
}

}  // namespace
}  // namespace adpro
