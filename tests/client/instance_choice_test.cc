#include "instance_choice.h"

#include <map>

#include <gtest/gtest.h>

namespace adpro::client {
namespace {

TEST(InstanceChoiceTest, NoEligibleInstanceOrOnlyTheExcludedOneIsNone) {
  std::mt19937_64 rng(1);
  EXPECT_EQ(ChooseInstance({}, "", &rng), -1);
  EXPECT_EQ(ChooseInstance({{"a", false, 0, 1}, {"b", false, 0, 1}}, "", &rng), -1);
  EXPECT_EQ(ChooseInstance({{"a", true, 0, 1}}, "a", &rng), -1);
  EXPECT_EQ(ChooseInstance({{"a", true, 5, 1}, {"b", false, 0, 1}}, "", &rng), 0);
}

TEST(InstanceChoiceTest, TheExcludedInstanceIsNeverChosen) {
  std::mt19937_64 rng(2);
  const std::vector<InstanceLoad> loads = {{"a", true, 9, 1}, {"b", true, 0, 1}, {"c", true, 9, 1}};
  for (int i = 0; i < 200; ++i) EXPECT_NE(ChooseInstance(loads, "b", &rng), 1);
}

TEST(InstanceChoiceTest, OfTwoInstancesTheOneWithLessOutstandingWorkPerCoreWins) {
  std::mt19937_64 rng(3);
  EXPECT_EQ(ChooseInstance({{"a", true, 3, 1}, {"b", true, 2, 1}}, "", &rng), 1);
  // Three calls on four cores is less work per core than two on one.
  EXPECT_EQ(ChooseInstance({{"a", true, 3, 4}, {"b", true, 2, 1}}, "", &rng), 0);
}

// A client that keeps its calls outstanding spreads them evenly; one that has a call at a
// time (outstanding always 0) spreads them at random.
TEST(InstanceChoiceTest, CallsSpreadEvenlyWhateverTheOutstandingWork) {
  std::mt19937_64 rng(4);
  std::vector<InstanceLoad> loads = {{"a", true, 0, 1}, {"b", true, 0, 1}, {"c", true, 0, 1}};
  for (int i = 0; i < 30; ++i) ++loads[ChooseInstance(loads, "", &rng)].outstanding;
  for (const auto& l : loads) EXPECT_EQ(l.outstanding, 10u) << l.name;
  std::map<int, int> chosen;
  for (auto& l : loads) l.outstanding = 0;
  for (int i = 0; i < 3000; ++i) ++chosen[ChooseInstance(loads, "", &rng)];
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(chosen[i], 1000, 150) << loads[i].name;
}

}  // namespace
}  // namespace adpro::client
