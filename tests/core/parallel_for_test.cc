#include "parallel_for.h"

#include <atomic>
#include <chrono>
#include <cstddef>
#include <future>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "worker_pool.h"

namespace adpro::internal {
namespace {

// Every item is visited exactly once whatever the thread count; with two or more threads,
// in blocks of the asked size (one thread takes the whole range in one call).
TEST(ParallelForTest, VisitsEveryItemOnceInItsBlocks) {
  for (int threads : {1, 2, 3, 8}) {
    for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{63}, std::size_t{64}, std::size_t{1000}}) {
      std::vector<std::atomic<int>> visits(n);
      std::mutex mutex;
      std::set<std::pair<std::size_t, std::size_t>> blocks;
      ParallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
        {
          std::lock_guard<std::mutex> lock(mutex);
          blocks.insert({begin, end});
        }
        for (std::size_t i = begin; i < end; ++i) visits[i].fetch_add(1);
      }, /*block=*/64);
      for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(visits[i].load(), 1) << "item " << i << " of " << n;
      if (threads == 1 || n <= 64) {
        EXPECT_LE(blocks.size(), 1u);
        continue;
      }
      EXPECT_EQ(blocks.size(), (n + 63) / 64);
      for (const auto& [begin, end] : blocks) {
        EXPECT_EQ(begin % 64, 0u);
        EXPECT_EQ(end, std::min(n, begin + 64));
      }
    }
  }
}

// The helpers are kept: a second pass runs on threads that the first already used, not on
// new ones (a new thread would start with empty thread_local buffers).
TEST(ParallelForTest, TheHelpersAreKeptBetweenCalls) {
  ASSERT_GE(HelperThreadCount(), 1u);
  std::mutex mutex;
  std::set<std::thread::id> seen;
  const auto record = [&](std::size_t, std::size_t) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));  // long enough for a helper to join
    std::lock_guard<std::mutex> lock(mutex);
    seen.insert(std::this_thread::get_id());
  };
  for (int pass = 0; pass < 20; ++pass) ParallelFor(16, 2, record, /*block=*/1);
  // The caller and at most the kept helpers ever ran a block.
  EXPECT_LE(seen.size(), 1 + HelperThreadCount());
  EXPECT_GE(seen.size(), 2u) << "no helper ever joined a pass";
}

// A helper joins passes that follow each other at once (it is still polling) and passes
// spaced further apart than it polls (it sleeps and is woken): both paths take part.
TEST(ParallelForTest, HelpersJoinPassesBackToBackAndAfterTheySlept) {
  ASSERT_GE(HelperThreadCount(), 1u);
  for (const auto gap : {std::chrono::microseconds(0), std::chrono::microseconds(5000)}) {
    int passes_with_a_helper = 0;
    for (int pass = 0; pass < 20; ++pass) {
      std::atomic<bool> helped{false};
      std::atomic<int> visited{0};
      const std::thread::id caller = std::this_thread::get_id();
      ParallelFor(8, 2, [&](std::size_t begin, std::size_t end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));  // long enough for a helper to join
        if (std::this_thread::get_id() != caller) helped = true;
        visited.fetch_add(static_cast<int>(end - begin));
      }, /*block=*/1);
      ASSERT_EQ(visited.load(), 8);
      passes_with_a_helper += helped.load() ? 1 : 0;
      std::this_thread::sleep_for(gap);
    }
    EXPECT_GE(passes_with_a_helper, 10) << "gap " << gap.count() << " us";
  }
}

// A pass whose helpers are all busy in another caller's pass does not wait for them: the
// caller takes every block itself.
TEST(ParallelForTest, DoesNotWaitForAHelperBusyElsewhere) {
  const std::size_t helpers = HelperThreadCount();
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<std::size_t> blocked{0};
  // Occupy every helper (and a thread of our own as that pass's caller).
  std::thread occupier([&] {
    ParallelFor(helpers + 1, static_cast<int>(helpers + 1), [&](std::size_t, std::size_t) {
      blocked.fetch_add(1);
      released.wait();
    }, /*block=*/1);
  });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (blocked.load() < helpers + 1 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(blocked.load(), helpers + 1) << "the helpers never all joined the occupying pass";
  std::atomic<int> done{0};
  ParallelFor(100, 2, [&](std::size_t begin, std::size_t end) {
    done.fetch_add(static_cast<int>(end - begin));
  }, /*block=*/1);
  EXPECT_EQ(done.load(), 100);
  release.set_value();
  occupier.join();
}

// RunSideBySide calls each of its two tasks exactly once, and both have ended when it returns.
TEST(ParallelForTest, RunSideBySideRunsEachTaskOnce) {
  for (int round = 0; round < 50; ++round) {
    std::atomic<int> first{0}, second{0};
    RunSideBySide([&] {
      std::this_thread::sleep_for(std::chrono::microseconds(round % 5 * 100));
      first.fetch_add(1);
    }, [&] { second.fetch_add(1); });
    ASSERT_EQ(first.load(), 1) << "round " << round;
    ASSERT_EQ(second.load(), 1) << "round " << round;
  }
}

// A body may itself run a ParallelFor (a pass inside a side-by-side refinement).
TEST(ParallelForTest, NestedPassesFinish) {
  std::atomic<int> total{0};
  ParallelFor(8, 2, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      ParallelFor(50, 2, [&](std::size_t b, std::size_t e) { total.fetch_add(static_cast<int>(e - b)); }, 4);
    }
  }, /*block=*/1);
  EXPECT_EQ(total.load(), 8 * 50);
}

// Many callers at once, as the registration workers of a loaded server.
TEST(ParallelForTest, ConcurrentCallersEachGetTheirOwnItems) {
  std::vector<std::thread> callers;
  std::atomic<int> wrong{0};
  for (int c = 0; c < 4; ++c) {
    callers.emplace_back([&] {
      for (int pass = 0; pass < 200; ++pass) {
        std::vector<int> v(300, 0);
        ParallelFor(v.size(), 2, [&](std::size_t b, std::size_t e) {
          for (std::size_t i = b; i < e; ++i) v[i] += 1;
        }, 16);
        for (int x : v) wrong += x != 1;
      }
    });
  }
  for (auto& t : callers) t.join();
  EXPECT_EQ(wrong.load(), 0);
}

}  // namespace
}  // namespace adpro::internal
