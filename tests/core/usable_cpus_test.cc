#include "adpro/usable_cpus.h"

#include <sched.h>

#include <thread>

#include <gtest/gtest.h>

namespace adpro {
namespace {

// taskset -c 0 adpro-server must size its engine for one core, not for the machine.
TEST(UsableCpusTest, FollowsTheAffinityMask) {
  cpu_set_t original;
  ASSERT_EQ(sched_getaffinity(0, sizeof(original), &original), 0);
  EXPECT_EQ(UsableCpuCount(), CPU_COUNT(&original));
  int first = 0;
  while (!CPU_ISSET(first, &original)) ++first;
  // In a thread of its own, so that no other test runs pinned.
  std::thread pinned([&] {
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(first, &one);
    ASSERT_EQ(sched_setaffinity(0, sizeof(one), &one), 0);
    EXPECT_EQ(UsableCpuCount(), 1);
  });
  pinned.join();
  EXPECT_EQ(UsableCpuCount(), CPU_COUNT(&original));
}

}  // namespace
}  // namespace adpro
