#include "heap_arenas.h"

#include <malloc.h>

#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace adpro::server {
namespace {

// AddressSanitizer replaces malloc: glibc's arenas and malloc_info are not there to count.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kGlibcMalloc = false;
#else
constexpr bool kGlibcMalloc = true;
#endif

// The heaps glibc reports (malloc_info's <heap nr=...> elements: the main arena and every
// thread arena made so far).
int HeapCount() {
  char* text = nullptr;
  std::size_t size = 0;
  FILE* out = open_memstream(&text, &size);
  if (out == nullptr) return -1;
  malloc_info(0, out);
  std::fclose(out);
  const std::string xml(text, size);
  std::free(text);
  int count = 0;
  for (std::size_t at = xml.find("<heap nr="); at != std::string::npos; at = xml.find("<heap nr=", at + 1)) ++count;
  return count;
}

// Six threads that allocate at the same time (each holds its blocks until all have
// allocated, so none can reuse another's arena), then the heap count as the exit code.
[[noreturn]] void AllocateOnSixThreadsAndExitWithTheHeapCount(int configured) {
  LimitHeapArenas(configured, /*engine_threads=*/0);
  constexpr int kThreads = 6;
  std::mutex mutex;
  std::condition_variable changed;
  int allocated = 0;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&] {
      std::vector<std::unique_ptr<char[]>> held;
      for (int i = 0; i < 64; ++i) held.emplace_back(new char[4096 + static_cast<std::size_t>(i) * 512]);
      std::unique_lock<std::mutex> lock(mutex);
      ++allocated;
      changed.notify_all();
      changed.wait(lock, [&] { return allocated == kThreads; });
    });
  }
  for (auto& t : threads) t.join();
  std::_Exit(HeapCount());
}

TEST(HeapArenasTest, TheLimitBoundsTheArenasThatThreadsGet) {
  if (!kGlibcMalloc) GTEST_SKIP() << "not glibc's malloc";
  GTEST_FLAG_SET(death_test_style, "threadsafe");  // a fresh process: no arena from an earlier test
  EXPECT_EXIT(AllocateOnSixThreadsAndExitWithTheHeapCount(2), testing::ExitedWithCode(2), "");
  EXPECT_EXIT(AllocateOnSixThreadsAndExitWithTheHeapCount(1), testing::ExitedWithCode(1), "");
}

// The control: without a limit the same threads get arenas of their own, so the count
// above is the limit's doing.
TEST(HeapArenasTest, WithoutALimitEachThreadGetsItsOwnArena) {
  if (!kGlibcMalloc) GTEST_SKIP() << "not glibc's malloc";
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(AllocateOnSixThreadsAndExitWithTheHeapCount(-1), testing::ExitedWithCode(7), "");
}

TEST(HeapArenasTest, ZeroMeansOnePerEngineCoreAndMinusOneSetsNothing) {
  if (!kGlibcMalloc) GTEST_SKIP() << "not glibc's malloc";
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(std::_Exit(LimitHeapArenas(0, 3)), testing::ExitedWithCode(3), "");
  EXPECT_EXIT(std::_Exit(LimitHeapArenas(5, 3)), testing::ExitedWithCode(5), "");
  EXPECT_EQ(LimitHeapArenas(-1, 4), 0);
}

}  // namespace
}  // namespace adpro::server
