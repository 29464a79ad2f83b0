#include "kept_scratch.h"

#include <cstdint>

#include <gtest/gtest.h>

namespace adpro::internal {
namespace {

TEST(KeptScratchTest, GrowsInWholeHugePagesAlignedToThemAndKeepsItsSlotsWhenAskedForLess) {
  KeptScratch<std::uint64_t> scratch;
  constexpr std::size_t kHugePage = std::size_t{2} << 20;
  std::uint64_t* first = scratch.Reserve(1000);
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(first) % kHugePage, 0u);
  // One 2 MiB page holds 262144 slots: no reallocation below that.
  first[262143] = 7;
  EXPECT_EQ(scratch.Reserve(262144), first);
  EXPECT_EQ(scratch.Reserve(10), first);
  EXPECT_EQ(first[262143], 7u);
  std::uint64_t* grown = scratch.Reserve(262145);
  ASSERT_NE(grown, nullptr);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(grown) % kHugePage, 0u);
  grown[2 * 262144 - 1] = 1;  // two pages, all writable
}

}  // namespace
}  // namespace adpro::internal
