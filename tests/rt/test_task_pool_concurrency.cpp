// TaskPool: every task runs exactly once, on a lane no concurrent task shares, the helpers take
// part, run() allocates nothing; and the payload segmenter on a pool of 2 and 3 lanes gives
// exactly the sequential result (ThreadSanitizer runs this binary: label "concurrency").
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "core/segmentation/payload_segmenter.hpp"
#include "rt/task_pool.hpp"
#include "tests/segmentation/synthetic_payload.hpp"

namespace sylva {
namespace {

struct Counting {
  std::vector<std::atomic<int>> runs;
  std::vector<std::atomic<int>> in_lane;
  std::atomic<int> lane_clashes{0};
  explicit Counting(std::size_t tasks, std::size_t lanes) : runs(tasks), in_lane(lanes) {}
  static void task(void* self, std::size_t i, std::size_t lane) {
    auto& c = *static_cast<Counting*>(self);
    if (c.in_lane[lane].fetch_add(1) != 0) c.lane_clashes.fetch_add(1);
    volatile double x = 0.0;  // a little work, so the helpers get a share
    for (int k = 0; k < 2000; ++k) x = x + static_cast<double>(k) * 1e-9;
    c.runs[i].fetch_add(1);
    c.in_lane[lane].fetch_sub(1);
  }
};

TEST(TaskPool, RunsEveryTaskOnceOnUnsharedLanesWithoutAllocating) {
  ASSERT_TRUE(alloc_guard::hooks_installed());
  for (const std::size_t lanes : {1u, 2u, 4u}) {
    rt::TaskPool pool(lanes);
    ASSERT_EQ(pool.lanes(), lanes);
    for (const std::size_t count : {0u, 1u, 3u, 1000u}) {
      Counting c(count, lanes);
      std::uint64_t allocations = 0;
      for (int round = 0; round < 20; ++round) {
        allocations +=
            alloc_guard::count_allocations([&] { pool.run(count, &Counting::task, &c); });
      }
      EXPECT_EQ(allocations, 0u);
      EXPECT_EQ(c.lane_clashes.load(), 0);
      for (std::size_t i = 0; i < count; ++i) EXPECT_EQ(c.runs[i].load(), 20) << i;
    }
    std::uint64_t total = 0;
    for (std::size_t lane = 0; lane < lanes; ++lane) total += pool.tasks_run(lane);
    EXPECT_EQ(total, 20u * (1 + 3 + 1000));
  }
}

TEST(TaskPool, WhatTheHelpersAllocateIsCounted) {
  ASSERT_TRUE(alloc_guard::hooks_installed());
  rt::TaskPool pool(2);
  static std::atomic<int*> escape{nullptr};  // so the compiler cannot elide the allocation
  static std::atomic<bool> helper_ran{false};
  const auto task = [](void*, std::size_t, std::size_t lane) {
    if (lane == 0) {
      // The calling lane waits for the helper to take a task, so the helper's share does not
      // depend on how the machine schedules it (a loaded machine once gave it none of 5000
      // tasks). Bounded, so a helper that never runs fails the test instead of hanging it.
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while (!helper_ran.load(std::memory_order_acquire) &&
             std::chrono::steady_clock::now() < give_up) {
        std::this_thread::yield();
      }
      return;
    }
    helper_ran.store(true, std::memory_order_release);
    volatile int x = 1;
    delete escape.exchange(new int(x));  // one allocation per task on the helper
  };
  EXPECT_EQ(pool.helper_allocations(), 0u);
  helper_ran.store(false);  // (a repeated run of the test waits again)
  pool.run(100, task, nullptr);
  ASSERT_GT(pool.tasks_run(1), 0u) << "the helper never took a task in 60 s";
  EXPECT_EQ(pool.helper_allocations(), pool.tasks_run(1));
  delete escape.exchange(nullptr);
}

TEST(TaskPool, PayloadSegmenterOnThreadsEqualsSequential) {
  synth::SyntheticSceneOptions o;  // the unit tests' payload (tests/segmentation)
  std::printf("synthetic payload seed %llu\n", static_cast<unsigned long long>(o.seed));
  const synth::SyntheticPayload p = synth::make_synthetic_payload(o);
  MethodConfig config;
  PayloadSegmenter sequential;
  ASSERT_TRUE(sequential.configure(config, p.points_sensor.size()).ok());
  auto expected = sequential.process(p.points_sensor, p.map_from_sensor);
  ASSERT_TRUE(expected.ok());
  ASSERT_GT(sequential.clusters().size(), 5u);
  for (const std::size_t lanes : {2u, 3u}) {
    SCOPED_TRACE(lanes);
    rt::TaskPool pool(lanes);
    PayloadSegmenter parallel;
    ASSERT_TRUE(parallel.configure(config, p.points_sensor.size(), lanes).ok());
    for (int round = 0; round < 2; ++round) {
      auto got = parallel.process(p.points_sensor, p.map_from_sensor, {}, &pool);
      ASSERT_TRUE(got.ok());
      EXPECT_EQ(got->candidates, expected->candidates);
      EXPECT_EQ(got->assigned_points, expected->assigned_points);
      EXPECT_EQ(got->truncated_slices, expected->truncated_slices);
      ASSERT_EQ(parallel.clusters().size(), sequential.clusters().size());
      for (std::size_t c = 0; c < sequential.clusters().size(); ++c) {
        const SegmentedCluster& x = parallel.clusters()[c];
        const SegmentedCluster& y = sequential.clusters()[c];
        EXPECT_EQ(x.first_point, y.first_point);
        EXPECT_EQ(x.point_count, y.point_count);
        EXPECT_EQ(x.axis_point_sensor.x_m, y.axis_point_sensor.x_m);
        EXPECT_EQ(x.axis_point_sensor.y_m, y.axis_point_sensor.y_m);
        EXPECT_EQ(x.axis_point_sensor.z_m, y.axis_point_sensor.z_m);
        EXPECT_EQ(x.radius_m, y.radius_m);
        EXPECT_EQ(x.fitness, y.fitness);
      }
      const auto a = parallel.cluster_point_indices();
      const auto b = sequential.cluster_point_indices();
      EXPECT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end()));
    }
    EXPECT_GT(pool.tasks_run(1), 0u);  // a helper really ran some of the work
  }
}

}  // namespace
}  // namespace sylva
