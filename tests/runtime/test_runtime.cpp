// The runtime's pieces: the degradation ladder's order, the memory budget check and its message,
// latency percentiles without allocation, the sd_notify writer, the recording replay's ordering and
// pacing, and the Runtime's scheduler under fault injection with a ManualClock (deterministic).
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <thread>

#include "core/base/alloc_guard.hpp"
#include "drivers/mcap/recording.hpp"
#include "drivers/replay/recording_replay.hpp"
#include "rt/degradation_ladder.hpp"
#include "rt/latency_recorder.hpp"
#include "rt/memory_budget.hpp"
#include "rt/pipeline/runtime.hpp"
#include "rt/sd_notify.hpp"
#include "tests/runtime/synthetic_source.hpp"

namespace sylva {
namespace {

using rt::DegradeLevel;

SchedulerConfig ladder_config() {
  SchedulerConfig c;
  c.payload_deadline_s = 10.0;
  c.degrade_at_fraction = 0.7;
  c.recover_below_fraction = 0.35;
  return c;
}

TEST(DegradationLadder, ClimbsInTheDocumentedOrderAndDescendsInReverse) {
  rt::DegradationLadder ladder(ladder_config());
  EXPECT_EQ(ladder.observe(1.0).to, DegradeLevel::kNormal);
  const DegradeLevel up[] = {DegradeLevel::kDeferReconstructions, DegradeLevel::kFewerRhtIterations,
                             DegradeLevel::kSkipCanopyHulls, DegradeLevel::kDropOldestPayload};
  for (DegradeLevel expected : up) {
    const rt::LadderChange c = ladder.observe(8.0);
    EXPECT_TRUE(c.changed());
    EXPECT_EQ(c.to, expected);
  }
  EXPECT_TRUE(ladder.defer_reconstructions());
  EXPECT_TRUE(ladder.fewer_rht_iterations());
  EXPECT_TRUE(ladder.skip_canopy_hulls());
  EXPECT_TRUE(ladder.drop_oldest_payload());
  // At the top it stays; a miss is counted.
  const rt::LadderChange top = ladder.observe(12.0);
  EXPECT_FALSE(top.changed());
  EXPECT_TRUE(top.deadline_missed);
  EXPECT_EQ(ladder.deadline_misses(), 1U);
  // Between the two thresholds nothing moves.
  EXPECT_FALSE(ladder.observe(5.0).changed());
  const DegradeLevel down[] = {DegradeLevel::kSkipCanopyHulls, DegradeLevel::kFewerRhtIterations,
                               DegradeLevel::kDeferReconstructions, DegradeLevel::kNormal};
  for (DegradeLevel expected : down) EXPECT_EQ(ladder.observe(0.5).to, expected);
  EXPECT_FALSE(ladder.defer_reconstructions());
  for (std::size_t i = 1; i < rt::kDegradeLevels; ++i) {
    EXPECT_EQ(ladder.steps_up()[i], 1U) << i;
    EXPECT_EQ(ladder.steps_down()[i], 1U) << i;
  }
  EXPECT_EQ(ladder.highest_level(), DegradeLevel::kDropOldestPayload);
}

TEST(MemoryBudget, AFailingConfigurationNamesTheNumbers) {
  rt::MemoryBudget budget;
  budget.add("scan slots (64 x 131072 points x 24 B)", 64ULL * 131072 * 24);
  budget.add("rings", 1 << 20);
  EXPECT_TRUE(budget.check(1024.0));
  const Status s = budget.check(100.0);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kCapacity);
  EXPECT_NE(s.error().message.find("need 193.0 MB but the budget is 100.0 MB"), std::string::npos)
      << s.error().message;
  EXPECT_NE(s.error().message.find("scan slots (64 x 131072 points x 24 B): 192.0 MB"),
            std::string::npos)
      << s.error().message;
  EXPECT_NE(s.error().message.find("memory.memory_budget_mb"), std::string::npos);
}

TEST(Runtime, ConfigureFailsBeforeStartWhenTheBuffersExceedTheBudget) {
  SylvaConfig config;
  config.runtime.memory.memory_budget_mb = 16.0;
  config.runtime.memory.lock_memory = false;
  test::SyntheticSource source(1);
  hal::ManualClock clock;
  Runtime runtime;
  const Status s = runtime.configure(config, {}, source, source, clock);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kCapacity);
  EXPECT_NE(s.error().message.find("budget is 16.0 MB"), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find("scan slots"), std::string::npos);
}

TEST(Runtime, TheBudgetCountsTheMissionsBuffersAsConfigured) {
  SylvaConfig config;
  config.runtime.memory.lock_memory = false;
  config.runtime.memory.scan_slots = 4;  // the runtime's own buffers: about 100 MB
  config.runtime.memory.memory_budget_mb = 300.0;
  test::SyntheticSource source(1);
  hal::ManualClock clock;
  Runtime runtime;
  const Status s = runtime.configure(config, {}, source, source, clock);
  ASSERT_FALSE(s);  // the default payload and tree-database capacities need more than 300 MB
  EXPECT_EQ(s.error().code, ErrorCode::kCapacity);
  EXPECT_NE(s.error().message.find("payload segmenter (payload.max_points = 6000000"),
            std::string::npos)
      << s.error().message;
  EXPECT_NE(s.error().message.find("tree database (tree_manager.max_cluster_points = 40000000"),
            std::string::npos)
      << s.error().message;
  EXPECT_NE(s.error().message.find("scan registration's plane map (registration.map_max_voxels = "
                                   "262144): 19.8 MB"),
            std::string::npos)
      << s.error().message;
  // The queue between the accumulator and mission threads: 2 x 6 M points x 12 B.
  EXPECT_NE(s.error().message.find("payload slots (scheduler.payload_queue_depth = 2 x 6000000 "
                                   "points): 137."),
            std::string::npos)
      << s.error().message;
  // Smaller capacities fit, and the items are reported.
  config.method.payload.max_points = 1'000'000;
  config.method.segmentation.max_band_points = 200'000;
  config.method.tree_manager.max_cluster_points = 2'000'000;
  config.runtime.scheduler.payload_queue_depth = 1;
  config.method.global_terrain.max_cells = 4'000'000;
  config.method.reconstruction.max_tree_points = 1'000'000;
  config.runtime.memory.max_pose_samples = 36'000;
  config.method.payload.registration.map_max_voxels = 16'384;
  Runtime smaller;
  const Status fits = smaller.configure(config, {}, source, source, clock);
  ASSERT_TRUE(fits) << fits.error().message;
}

TEST(LatencyRecorder, PercentilesAndNoAllocationWithinCapacity) {
  rt::LatencyRecorder recorder(1000);
  ASSERT_TRUE(alloc_guard::hooks_installed());
  const std::uint64_t allocations = alloc_guard::count_allocations([&] {
    for (int i = 1; i <= 100; ++i) recorder.record(static_cast<double>(i));
  });
  EXPECT_EQ(allocations, 0U);
  const rt::LatencySummary s = recorder.summary();
  EXPECT_EQ(s.count, 100U);
  EXPECT_DOUBLE_EQ(s.p50_ms, 50.0);
  EXPECT_DOUBLE_EQ(s.p95_ms, 95.0);
  EXPECT_DOUBLE_EQ(s.p99_ms, 99.0);
  EXPECT_DOUBLE_EQ(s.max_ms, 100.0);
  EXPECT_DOUBLE_EQ(s.mean_ms, 50.5);
}

TEST(SystemdNotifier, SendsOneDatagramToNotifySocket) {
  const std::string path = ::testing::TempDir() + "/sylva_notify_" + std::to_string(getpid());
  std::filesystem::remove(path);
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, path.c_str(), sizeof(address.sun_path) - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0);
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "30000000", 1);
  {
    rt::SystemdNotifier notifier;
    EXPECT_TRUE(notifier.enabled());
    EXPECT_EQ(notifier.watchdog_usec(), 30'000'000U);
    EXPECT_TRUE(notifier.notify("READY=1\nSTATUS=test"));
  }
  char buffer[64] = {};
  const ssize_t n = ::recv(fd, buffer, sizeof(buffer) - 1, MSG_DONTWAIT);
  EXPECT_EQ(std::string(buffer, n > 0 ? static_cast<std::size_t>(n) : 0), "READY=1\nSTATUS=test");
  ::close(fd);
  std::filesystem::remove(path);
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  rt::SystemdNotifier off;
  EXPECT_FALSE(off.enabled());
  EXPECT_TRUE(off.notify("READY=1"));  // not under systemd: a successful no-op
}

// A recording with packets, odometry and a graph update interleaved in log time.
std::string write_interleaved_recording() {
  const std::string path =
      ::testing::TempDir() + "/sylva_replay_" + std::to_string(getpid()) + ".mcap";
  recording::RecordingWriter writer;
  EXPECT_TRUE(writer.open(path));
  std::array<std::byte, 100> bytes{};
  const StampNs t0 = 5'000'000'000;
  for (int i = 0; i < 10; ++i) {
    bytes[0] = static_cast<std::byte>(i);
    EXPECT_TRUE(writer.write_lidar_packet(t0 + i * 100'000'000, bytes));
    if (i % 3 == 2) {
      StampedPose p;
      p.stamp_ns = t0 + i * 100'000'000 + 50'000'000;
      EXPECT_TRUE(writer.write_odometry(p));
    }
    if (i == 6) {
      StampedPose kf;
      kf.stamp_ns = t0;
      EXPECT_TRUE(writer.write_pose_graph(7, std::span<const StampedPose>(&kf, 1),
                                          t0 + i * 100'000'000 + 60'000'000));
    }
  }
  EXPECT_TRUE(writer.close());
  return path;
}

TEST(RecordingReplay, PollingBothSourcesInTurnKeepsTheRecordedOrder) {
  const std::string path = write_interleaved_recording();
  hal::ManualClock clock(1'000);
  replay::RecordingReplay replay;
  ASSERT_TRUE(replay.open(path, clock, {0.0}));  // lockstep
  std::vector<hal::PacketSlot> packets(16);
  std::vector<StampedPose> odometry(16);
  std::vector<StampedPose> keyframes(8);
  std::string order;
  for (int guard = 0; guard < 100 && !replay.ended(); ++guard) {
    auto n = replay.lidar().receive(packets, 0);
    ASSERT_TRUE(n);
    for (std::size_t i = 0; i < *n; ++i)
      order += std::to_string(static_cast<int>(packets[i].bytes[0]));
    hal::PoseGraphUpdate graph;
    graph.keyframes = keyframes;
    auto b = replay.poses().receive(odometry, graph, 0);
    ASSERT_TRUE(b);
    order += std::string(b->odometry_count, 'o');
    if (b->has_graph) {
      order.push_back('g');
      order.append(std::to_string(graph.graph_version));
    }
  }
  EXPECT_EQ(order, "012o345o6g778o9");
  EXPECT_EQ(replay.lidar().link_state(), hal::LinkState::kEnded);
  std::filesystem::remove(path);
}

TEST(RecordingReplay, PacesMessagesByTheClockAtTheGivenSpeed) {
  const std::string path = write_interleaved_recording();
  hal::ManualClock clock(1'000);
  replay::RecordingReplay replay;
  ASSERT_TRUE(replay.open(path, clock, {2.0}));  // 2x: 100 ms of log time = 50 ms of clock
  std::vector<hal::PacketSlot> packets(16);
  auto n = replay.lidar().receive(packets, 0);
  ASSERT_TRUE(n);
  EXPECT_EQ(*n, 1U);  // the first is due at once, the second only 50 ms later
  n = replay.lidar().receive(packets, 0);
  EXPECT_EQ(*n, 0U);
  clock.advance_ns(49'000'000);
  EXPECT_EQ(*replay.lidar().receive(packets, 0), 0U);
  clock.advance_ns(1'000'000);
  EXPECT_EQ(*replay.lidar().receive(packets, 0), 1U);
  // Waiting with a timeout sleeps on the clock (a ManualClock jumps) until the packet is due.
  EXPECT_EQ(*replay.lidar().receive(packets, 100'000'000), 1U);
  std::filesystem::remove(path);
}

SylvaConfig synthetic_config() {
  SylvaConfig config;
  config.runtime.memory.lock_memory = false;
  config.runtime.memory.scan_slots = 16;
  config.runtime.memory.packet_slots = 256;
  config.runtime.memory.max_keyframes = 256;
  config.runtime.threads = {};  // normal scheduling in tests
  config.runtime.threads.ingest.priority = 0;
  config.runtime.threads.accumulator.priority = 0;
  config.runtime.threads.payload_worker.priority = 0;
  config.runtime.threads.reconstruction_worker.priority = 0;
  config.runtime.threads.store.priority = 0;
  config.method.payload.cut = PayloadCut::kTime;
  config.method.payload.duration_s = 0.3;
  config.method.payload.voxel_size_m = 0.25;  // a small payload: the tests are about hand-over
  config.method.payload.max_points = 200'000;
  config.method.global_terrain.max_cells = 1'000'000;
  return config;
}

TEST(Runtime, LockstepDeliversEveryScanAndPayload) {
  SylvaConfig config = synthetic_config();
  test::SyntheticSource source(20);
  source.enable_graph_updates();
  hal::ManualClock clock;
  Runtime runtime;
  RuntimeOptions options;
  options.lockstep = true;
  ASSERT_TRUE(runtime.configure(config, options, source, source, clock));
  ASSERT_TRUE(runtime.start());
  ASSERT_TRUE(runtime.join());
  const RunReport& r = runtime.report();
  EXPECT_GE(r.scans, 19U);
  EXPECT_EQ(r.scans_dropped_no_slot, 0U);
  EXPECT_EQ(r.scans_fed, r.scans);
  EXPECT_EQ(r.bad_packets, 0U);
  EXPECT_EQ(r.odometry_dropped, 0U);
  EXPECT_EQ(r.graphs_dropped, 0U);
  EXPECT_GE(r.payloads, 5U);
  EXPECT_EQ(r.payloads, runtime.mission().counters().payloads);
  EXPECT_EQ(runtime.mission().counters().pose_graph_updates, 3U);  // at 0, 1 and 2 s
  EXPECT_EQ(r.highest_level, DegradeLevel::kNormal);
  EXPECT_LE(r.scan_slots_high_water, 16U);
  EXPECT_LE(r.scan_slots_used, r.scan_slots_high_water);
  EXPECT_TRUE(r.allocation_hooks);
  // The hot path: decoding packets and assembling revolutions into the scan slots.
  EXPECT_EQ(r.ingest_allocations, 0U);
  // The accumulator thread: deskew, registration, the voxel filter, the payload hand-over.
  EXPECT_EQ(r.accumulator_allocations, 0U);
  // The mission thread: segmentation, the Tree Manager, the pose-graph updates.
  EXPECT_EQ(r.pipeline_allocations, 0U);
  // Every payload went through a payload slot.
  EXPECT_EQ(r.payloads_assembled, r.payloads);
  EXPECT_GE(r.payload_slots_high_water, 1U);
  EXPECT_LE(r.payload_slots_high_water, std::size_t{config.runtime.scheduler.payload_queue_depth});
}

TEST(Runtime, BufferUseMeasuresEveryBudgetItemWithinItsReservation) {
  SylvaConfig config = synthetic_config();
  test::SyntheticSource source(20);
  hal::ManualClock clock;
  Runtime runtime;
  RuntimeOptions options;
  options.lockstep = true;
  ASSERT_TRUE(runtime.configure(config, options, source, source, clock));
  ASSERT_TRUE(runtime.start());
  ASSERT_TRUE(runtime.join());
  ASSERT_GE(runtime.report().payloads, 5U);
  const std::vector<Runtime::BufferUse> use = runtime.buffer_use();
  const auto& items = runtime.budget().items();
  ASSERT_EQ(use.size(), items.size());
  const std::uint64_t slack = 256 * 1024;  // whole pages at the ends of each buffer of an item
  std::uint64_t resident = 0;
  for (std::size_t i = 0; i < use.size(); ++i) {
    EXPECT_EQ(use[i].name, items[i].name);
    EXPECT_EQ(use[i].reserved_bytes, items[i].bytes) << use[i].name;
    if (use[i].name.starts_with("revolution assembler")) {  // inside the LiDAR driver
      EXPECT_FALSE(use[i].resident_bytes);
      continue;
    }
    ASSERT_TRUE(use[i].resident_bytes) << use[i].name;
    EXPECT_LE(*use[i].resident_bytes, use[i].reserved_bytes + slack) << use[i].name;
    resident += *use[i].resident_bytes;
    if (use[i].name.starts_with("payload slots")) {
      EXPECT_GT(*use[i].resident_bytes, 0U);  // the payloads went through them
    }
  }
  EXPECT_GT(resident, 0U);
  EXPECT_LT(resident, runtime.budget().total_bytes());  // lock_memory is off: not everything
}

TEST(Runtime, TheAccumulatorKeepsNoPayloadBufferOfItsOwn) {
  // Every payload goes into a payload slot, so the daemon's accumulator reserves payload.max_points
  // fewer points than `sylva process`'s (which memory.lock_memory would otherwise make resident).
  SylvaConfig config = synthetic_config();
  const auto accumulator_bytes = [](const auto& items) -> std::uint64_t {
    for (const auto& item : items) {
      if (item.name.starts_with("payload accumulator")) return item.bytes;
    }
    return 0;
  };
  Mission mission;
  ASSERT_TRUE(mission.configure(config));
  const std::uint64_t own = accumulator_bytes(mission.buffer_sizes());
  test::SyntheticSource source(20);
  hal::ManualClock clock;
  Runtime runtime;
  ASSERT_TRUE(runtime.configure(config, {}, source, source, clock));
  const std::uint64_t daemon = accumulator_bytes(runtime.budget().items());
  ASSERT_GT(daemon, 0U);
  EXPECT_EQ(own - daemon, std::uint64_t{config.method.payload.max_points} * sizeof(Point3f));
}

TEST(Runtime, PayloadHookSeesEveryPayloadThenTheEnd) {
  SylvaConfig config = synthetic_config();
  test::SyntheticSource source(20);
  hal::ManualClock clock;
  Runtime runtime;
  RuntimeOptions options;
  options.lockstep = true;
  ASSERT_TRUE(runtime.configure(config, options, source, source, clock));
  std::vector<PayloadReport> seen;
  std::vector<std::size_t> timings_at_call;
  seen.reserve(1024);  // the hook's own allocations are not the pipeline's: count them apart
  timings_at_call.reserve(1024);
  runtime.set_payload_hook([&](Mission& mission, const PayloadReport& r) {
    seen.push_back(r);
    timings_at_call.push_back(mission.timings().size());
    std::string allocates(1000, 'x');  // as the live view's documents do
    (void)allocates;
  });
  ASSERT_TRUE(runtime.start());
  ASSERT_TRUE(runtime.join());
  const RunReport& r = runtime.report();
  ASSERT_GE(r.payloads, 5U);
  ASSERT_EQ(seen.size(), r.payloads + 1);  // one per payload, then the end
  for (std::size_t i = 0; i + 1 < seen.size(); ++i) {
    EXPECT_EQ(seen[i].payloads, i + 1);
    EXPECT_FALSE(seen[i].finished);
    EXPECT_NE(seen[i].timing, nullptr);
    EXPECT_GE(timings_at_call[i], i + 1);
    EXPECT_EQ(seen[i].deadline_s, config.runtime.scheduler.payload_deadline_s);
  }
  EXPECT_TRUE(seen.back().finished);
  EXPECT_EQ(seen.back().timing, nullptr);
  EXPECT_EQ(seen.back().payloads, r.payloads);
  EXPECT_TRUE(r.allocation_hooks);
  EXPECT_GE(r.hook_allocations, seen.size());  // at least the string of every call
}

TEST(Runtime, FaultInjectionDrivesTheLadderInOrderAndItRecovers) {
  SylvaConfig config = synthetic_config();
  // A ManualClock only moves by the injected delays, so each faulty payload takes exactly 1000 s
  // of a 100 s deadline and every other one (real work, milliseconds) is far below 35 %.
  config.runtime.scheduler.payload_deadline_s = 100.0;
  config.runtime.scheduler.fault_stage = FaultStage::kPayload;
  config.runtime.scheduler.fault_delay_ms = 1'000'000.0;
  config.runtime.scheduler.fault_first_payload = 1;
  config.runtime.scheduler.fault_payload_count = 4;
  test::SyntheticSource source(40);
  hal::ManualClock clock;
  Runtime runtime;
  RuntimeOptions options;
  options.lockstep = true;
  ASSERT_TRUE(runtime.configure(config, options, source, source, clock));
  ASSERT_TRUE(runtime.start());
  ASSERT_TRUE(runtime.join());
  const RunReport& r = runtime.report();
  ASSERT_GE(r.ladder_events.size(), 8U);
  const DegradeLevel expected[8][2] = {
      {DegradeLevel::kNormal, DegradeLevel::kDeferReconstructions},
      {DegradeLevel::kDeferReconstructions, DegradeLevel::kFewerRhtIterations},
      {DegradeLevel::kFewerRhtIterations, DegradeLevel::kSkipCanopyHulls},
      {DegradeLevel::kSkipCanopyHulls, DegradeLevel::kDropOldestPayload},
      {DegradeLevel::kDropOldestPayload, DegradeLevel::kSkipCanopyHulls},
      {DegradeLevel::kSkipCanopyHulls, DegradeLevel::kFewerRhtIterations},
      {DegradeLevel::kFewerRhtIterations, DegradeLevel::kDeferReconstructions},
      {DegradeLevel::kDeferReconstructions, DegradeLevel::kNormal}};
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(r.ladder_events[i].from, expected[i][0]) << i;
    EXPECT_EQ(r.ladder_events[i].to, expected[i][1]) << i;
    EXPECT_EQ(r.ladder_events[i].payload, i + 2) << i;  // one step per payload, from payload 2
  }
  EXPECT_EQ(r.ladder_events.size(), 8U);
  EXPECT_EQ(r.deadline_misses, 4U);
  EXPECT_EQ(r.highest_level, DegradeLevel::kDropOldestPayload);
  // Ingest lost nothing (lockstep waits); at most the one payload the top step dropped is gone.
  EXPECT_EQ(r.scans_dropped_no_slot, 0U);
  EXPECT_LE(r.payloads_dropped, 1U);
  EXPECT_EQ(r.scans_fed + r.scans_dropped_by_ladder, r.scans);
  EXPECT_LE(r.scan_slots_high_water, 16U);
}

}  // namespace
}  // namespace sylva
