#include "parallel_for.h"

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace adpro::internal {
namespace {

// Every item exactly once, whatever the count, threads and block.
void ExpectEachOnce(std::size_t n, int threads, std::size_t block) {
  std::vector<std::atomic<int>> seen(n);
  ParallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
    ASSERT_LE(begin, end);
    ASSERT_LE(end, n);
    for (std::size_t i = begin; i < end; ++i) seen[i].fetch_add(1);
  }, block);
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(seen[i].load(), 1) << "item " << i << " of " << n;
}

TEST(ParallelForTest, EveryItemOnceAtAnyThreadCountAndBlock) {
  for (std::size_t n : {0u, 1u, 7u, 64u, 65u, 1000u}) {
    for (int threads : {1, 2, 3, 16}) {
      for (std::size_t block : {1u, 4u, 64u}) ExpectEachOnce(n, threads, block);
    }
  }
}

TEST(ParallelForTest, NestedAndConcurrentCallsFinish) {
  // Calls from inside a block (a screening's own passes) and from several threads at once
  // (registrations side by side): each must finish even when no helper is free.
  std::vector<std::thread> callers;
  std::atomic<int> total{0};
  for (int c = 0; c < 4; ++c) {
    callers.emplace_back([&] {
      for (int round = 0; round < 50; ++round) {
        ParallelFor(8, 2, [&](std::size_t begin, std::size_t end) {
          for (std::size_t i = begin; i < end; ++i) {
            ParallelFor(100, 2, [&](std::size_t b, std::size_t e) { total.fetch_add(static_cast<int>(e - b)); }, 8);
          }
        }, 1);
      }
    });
  }
  for (auto& t : callers) t.join();
  EXPECT_EQ(total.load(), 4 * 50 * 8 * 100);
}

TEST(ParallelForTest, AnExceptionReachesTheCallerFromAnyThreadAndThePoolStillServes) {
  for (int round = 0; round < 100; ++round) {
    // Some block throws, on whichever thread took it (a helper's must not end the process).
    const std::size_t throwing = static_cast<std::size_t>(round % 10) * 10;
    EXPECT_THROW(ParallelFor(100, 2, [&](std::size_t begin, std::size_t) {
                   if (begin == throwing) throw std::runtime_error("block");
                 }, 1),
                 std::runtime_error);
  }
  ExpectEachOnce(500, 2, 16);
}

}  // namespace
}  // namespace adpro::internal
