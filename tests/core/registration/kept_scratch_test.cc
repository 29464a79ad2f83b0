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

namespace adpro::internal {
namespace {

TEST(KeptScratchTest, AnArenaCarvesAlignedArraysFromTheKeptBufferOrFromItsOwnAboveTheBound) {
  KeptScratch<unsigned char> kept;
  const unsigned char* const kept_slots = kept.Reserve(1 << 20);
  ScratchArena small;
  small.Add<float>(3);
  small.Add<std::uint64_t>(5);
  small.Allocate(&kept, 1 << 20);
  float* a = small.Take<float>(3);
  std::uint64_t* b = small.Take<std::uint64_t>(5);
  EXPECT_EQ(reinterpret_cast<unsigned char*>(a), kept_slots);  // from the kept buffer
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b) % ScratchArena::kAlignment, 0u);
  EXPECT_GE(reinterpret_cast<unsigned char*>(b) - reinterpret_cast<unsigned char*>(a), 12);
  b[4] = 9;
  ScratchArena large;
  large.Add<float>(1000);
  large.Allocate(&kept, 100);  // over the bound: memory of its own
  float* c = large.Take<float>(1000);
  EXPECT_NE(reinterpret_cast<unsigned char*>(c), kept_slots);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(c) % ScratchArena::kAlignment, 0u);
  c[999] = 1.f;
}

}  // namespace
}  // namespace adpro::internal
