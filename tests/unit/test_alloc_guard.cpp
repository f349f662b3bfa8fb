// The allocation guard catches heap allocations on steady-state threads, and only there.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/base/alloc_guard.hpp"

namespace sylva {
namespace {

TEST(AllocGuard, HooksAreLinkedIntoTests) { EXPECT_TRUE(alloc_guard::hooks_installed()); }

TEST(AllocGuard, CatchesOperatorNewInSteadyState) {
  const auto allocations = alloc_guard::count_allocations([] {
    auto p = std::make_unique<int>(42);
    EXPECT_EQ(*p, 42);
  });
  EXPECT_EQ(allocations, 1u);
}

TEST(AllocGuard, CatchesContainerGrowth) {
  std::vector<int> v;
  const auto allocations = alloc_guard::count_allocations([&] {
    for (int i = 0; i < 100; ++i) v.push_back(i);  // grows several times
  });
  EXPECT_GE(allocations, 2u);
}

TEST(AllocGuard, ALibrarysOwnAllocationsAreCountedApart) {
  const std::uint64_t library_before = alloc_guard::this_thread_library_allocations();
  const auto allocations = alloc_guard::count_allocations([] {
    {
      alloc_guard::LibraryScope library;
      auto inside = std::make_unique<int>(1);
      EXPECT_EQ(*inside, 1);
    }
    auto outside = std::make_unique<int>(2);  // after the scope: sylva's own again
    EXPECT_EQ(*outside, 2);
  });
  EXPECT_EQ(allocations, 1u);
  EXPECT_EQ(alloc_guard::this_thread_library_allocations() - library_before, 1u);
  // Outside steady state a library's allocations are not counted either.
  {
    alloc_guard::LibraryScope library;
    auto p = std::make_unique<int>(3);
    EXPECT_EQ(*p, 3);
  }
  EXPECT_EQ(alloc_guard::this_thread_library_allocations() - library_before, 1u);
}

TEST(AllocGuard, CatchesStringBeyondSmallBuffer) {
  const auto allocations = alloc_guard::count_allocations([] {
    std::string s(100, 'x');
    EXPECT_EQ(s.size(), 100u);
  });
  EXPECT_EQ(allocations, 1u);
}

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
TEST(AllocGuard, CatchesMallocOutsideSanitizers) {
  const auto allocations = alloc_guard::count_allocations([] {
    void* p = std::malloc(64);
    EXPECT_NE(p, nullptr);
    std::free(p);
  });
  EXPECT_EQ(allocations, 1u);
}
#endif

TEST(AllocGuard, IgnoresThreadsThatAreNotSteadyState) {
  const std::uint64_t before = alloc_guard::steady_state_allocations();
  std::thread worker([] {
    auto p = std::make_unique<std::vector<int>>(100);
    EXPECT_EQ(p->size(), 100u);
  });
  worker.join();
  EXPECT_EQ(alloc_guard::steady_state_allocations(), before);
}

TEST(AllocGuard, CountsPerThreadAndInTotal) {
  const std::uint64_t before = alloc_guard::steady_state_allocations();
  std::uint64_t worker_count = 0;
  std::thread worker([&] {
    alloc_guard::enter_steady_state();
    for (int i = 0; i < 3; ++i) {
      auto p = std::make_unique<int>(i);
      EXPECT_EQ(*p, i);
    }
    worker_count = alloc_guard::this_thread_steady_state_allocations();
    alloc_guard::leave_steady_state();
  });
  worker.join();
  EXPECT_EQ(worker_count, 3u);
  EXPECT_EQ(alloc_guard::steady_state_allocations() - before, 3u);
}

TEST(AllocGuard, ScopeRestoresState) {
  EXPECT_FALSE(alloc_guard::in_steady_state());
  {
    alloc_guard::SteadyStateScope scope;
    EXPECT_TRUE(alloc_guard::in_steady_state());
  }
  EXPECT_FALSE(alloc_guard::in_steady_state());
}

}  // namespace
}  // namespace sylva
