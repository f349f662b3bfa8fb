// The runtime's thread hand-over under TSan: ingest and mission threads exchanging scan slots,
// odometry and pose-graph slots over the SPSC rings, in lockstep (nothing may be lost) and
// free-running against a real clock at 20x (drops allowed, but every scan is accounted for).
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "drivers/hal/steady_clock.hpp"
#include "rt/pipeline/runtime.hpp"
#include "tests/runtime/synthetic_source.hpp"

// Mission's global terrain casts rays with Embree, which builds its scenes on TBB worker threads.
// Neither library is built with TSan, so the synchronisation inside them is invisible to it and
// it reports races in their allocations; those frames are suppressed, our own code is not.
extern "C" const char* __tsan_default_suppressions() {
  return "called_from_lib:libembree3.so.3\n"
         "called_from_lib:libtbb.so.12\n"
         "race:libembree3.so.3\n"
         "race:libtbb.so.12\n";
}

namespace sylva {
namespace {

SylvaConfig small_config() {
  SylvaConfig config;
  config.runtime.memory.lock_memory = false;
  config.runtime.memory.scan_slots = 4;  // few slots: the rings wrap many times
  config.runtime.memory.packet_slots = 64;
  config.runtime.memory.graph_slots = 1;
  config.runtime.memory.max_keyframes = 256;
  config.runtime.threads.ingest.priority = 0;
  config.runtime.threads.payload_worker.priority = 0;
  config.method.payload.cut = PayloadCut::kTime;
  config.method.payload.duration_s = 0.5;
  config.method.payload.voxel_size_m = 0.5;
  config.method.payload.max_points = 100'000;
  config.method.global_terrain.max_cells = 1'000'000;
  return config;
}

TEST(RuntimeConcurrency, LockstepHandOverLosesNothing) {
  test::SyntheticSource source(20);
  source.enable_graph_updates();
  hal::SteadyClock clock;
  Runtime runtime;
  RuntimeOptions options;
  options.lockstep = true;
  ASSERT_TRUE(runtime.configure(small_config(), options, source, source, clock));
  ASSERT_TRUE(runtime.start());
  ASSERT_TRUE(runtime.join());
  const RunReport& r = runtime.report();
  EXPECT_GE(r.scans, 19U);
  EXPECT_EQ(r.scans_fed, r.scans);
  EXPECT_EQ(r.graphs_dropped, 0U);
  EXPECT_EQ(r.odometry_dropped, 0U);
  EXPECT_EQ(runtime.mission().counters().scans, r.scans);
  EXPECT_GT(runtime.mission().counters().odometry, 200U);
  EXPECT_EQ(runtime.mission().counters().pose_graph_updates, 3U);  // at 0, 1 and 2 s
  EXPECT_LE(r.scan_slots_high_water, 4U);
}

TEST(RuntimeConcurrency, RealTimeNeverBlocksAndAccountsForEveryScan) {
  hal::SteadyClock clock;
  test::SyntheticSource source(20, &clock, 20.0);
  Runtime runtime;
  ASSERT_TRUE(runtime.configure(small_config(), {}, source, source, clock));
  ASSERT_TRUE(runtime.start());
  ASSERT_TRUE(runtime.join());
  const RunReport& r = runtime.report();
  EXPECT_GE(r.scans, 19U);
  EXPECT_EQ(r.scans_fed + r.scans_dropped_no_slot + r.scans_dropped_by_ladder, r.scans);
  EXPECT_EQ(runtime.mission().counters().scans, r.scans_fed);
}

TEST(RuntimeConcurrency, IngestReusesTheMostRecentlyFreedScanSlots) {
  // Many slots, a short queue: taking the free slots in the order they were freed would cycle
  // through one slot per scan (min(scans, 64) of them resident); most recently freed first
  // never fills more distinct slots than were in use at once.
  SylvaConfig config = small_config();
  config.runtime.memory.scan_slots = 64;
  hal::SteadyClock clock;
  test::SyntheticSource source(20, &clock, 20.0);
  Runtime runtime;
  ASSERT_TRUE(runtime.configure(config, {}, source, source, clock));
  ASSERT_TRUE(runtime.start());
  ASSERT_TRUE(runtime.join());
  const RunReport& r = runtime.report();
  ASSERT_GE(r.scans, 19U);
  EXPECT_GE(r.scan_slots_used, 1U);
  EXPECT_LE(r.scan_slots_used, r.scan_slots_high_water);
  EXPECT_LT(r.scan_slots_used, r.scans);
}

TEST(RuntimeConcurrency, ASlowPayloadStageDoesNotHoldTheScans) {
  // The first payload takes 4 s longer on the mission thread (fault injection) while the 30 scans
  // arrive within 1.5 s (2x real time). The accumulator thread keeps taking the scans off their
  // 16 slots and queues the payloads instead: with accumulation and processing on one thread the
  // scans behind the slowed payload would fill the slots and be dropped. One long delay rather
  // than a short one per payload: the accumulator has 4 s to assemble the second payload, so the
  // queueing this test is about happens even under ASan on a loaded machine (a 1 s delay per
  // payload once let the accumulator fall behind the mission thread there: 1 slot at most).
  // The accumulator itself must keep up with the scans, or the slots fill for that reason alone:
  // under ASan (-O0) scan registration took 240-390 ms per scan on 2026-12-25 (2.9 ms in
  // release), so this test places the scans by the odometry (registration off, 37 ms per scan
  // under ASan) and feeds them at 2x, not 4x.
  SylvaConfig config = small_config();
  config.runtime.scheduler.fault_stage = FaultStage::kPayload;
  config.runtime.memory.scan_slots = 16;
  config.runtime.scheduler.fault_delay_ms = 4000.0;
  config.runtime.scheduler.fault_first_payload = 0;
  config.runtime.scheduler.fault_payload_count = 1;
  config.runtime.scheduler.payload_queue_depth = 8;       // room for all the payloads of this test
  config.method.payload.registration.max_iterations = 0;  // the accumulator's speed is not tested
  hal::SteadyClock clock;
  test::SyntheticSource source(30, &clock, 2.0);
  Runtime runtime;
  ASSERT_TRUE(runtime.configure(config, {}, source, source, clock));
  ASSERT_TRUE(runtime.start());
  ASSERT_TRUE(runtime.join());
  const RunReport& r = runtime.report();
  ASSERT_GE(r.scans, 29U);
  EXPECT_EQ(r.scans_dropped_no_slot, 0U);
  EXPECT_EQ(r.scans_dropped_by_ladder, 0U);
  EXPECT_EQ(r.scans_fed, r.scans);
  EXPECT_GE(r.payloads_assembled, 5U);
  EXPECT_EQ(r.payloads + r.payloads_dropped, r.payloads_assembled);
  EXPECT_GE(r.payload_slots_high_water, 2U);  // payloads waited while one was processed
  EXPECT_EQ(runtime.mission().counters().scans, r.scans);
}

TEST(RuntimeConcurrency, StopRequestEndsTheMissionCleanly) {
  test::SyntheticSource source(100'000);  // far longer than the test waits
  hal::SteadyClock clock;
  Runtime runtime;
  RuntimeOptions options;
  options.lockstep = true;
  ASSERT_TRUE(runtime.configure(small_config(), options, source, source, clock));
  ASSERT_TRUE(runtime.start());
  while (runtime.mission_heartbeat() < 50 && !runtime.finished()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  runtime.request_stop();
  ASSERT_TRUE(runtime.join());
  EXPECT_TRUE(runtime.finished());
  EXPECT_TRUE(runtime.report().stopped_early);
}

}  // namespace
}  // namespace sylva
