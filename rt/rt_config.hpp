// Parameters of the real-time runtime: deadline, memory budget, threads. Plain structs.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace sylva {

/// Scheduling of one worker thread.
struct ThreadConfig {
  std::int32_t priority = 0;  ///< SCHED_FIFO priority 1..99; 0 = normal scheduling
  std::int32_t cpu = -1;      ///< CPU to pin to; -1 = any
};

/// Which stage the fault injection slows (tests and benchmarks only; kNone in production).
enum class FaultStage : std::uint8_t { kNone, kIngest, kPayload, kReconstruction };

/// Sec. IV-E: the payload deadline and the degradation ladder.
struct SchedulerConfig {
  double payload_deadline_s =
      19.8;  ///< from payload completion to its clusters in the tree database
  double degrade_at_fraction =
      0.7;  ///< start degrading when a payload's projected time passes this share
  std::int32_t degraded_rht_iterations = 150;
  std::uint32_t payload_queue_depth = 2;  ///< payload slots: accumulator -> mission thread
  double recover_below_fraction =
      0.35;  ///< step back down the ladder when a payload took less than this share
  /// Threads a payload's segmentation runs its independent work on (the band-cylinder fits, the
  /// nearest-axis assignment) and for reconstruction passes without a time budget (`sylva
  /// process`, finish()): the payload worker plus segmentation_threads - 1 helpers.
  std::uint32_t segmentation_threads = 2;
  /// After a payload, reconstructions stop once they have taken this long (the tree in hand is
  /// finished); the rest follow the next payloads, or the mission end. They share the mission
  /// thread with the accumulator, so one loop closure that re-reconstructs a hundred trees would
  /// otherwise hold the scans for seconds. 0 = no limit. Not applied in lockstep replays (speed
  /// 0), whose output equals `sylva process`. Not in the paper.
  double reconstruction_budget_s = 2.0;
  /// A pose-graph update that moves a reconstructed tree's clusters all by one translation
  /// (within tree_manager.rigid_follow_tolerance_m) moves its result instead of reconstructing it.
  /// Not applied in lockstep replays, whose output equals `sylva process` (which reconstructs).
  /// Not in the paper.
  bool follow_rigid_moves = true;
  // Fault injection, for tests and benchmarks only: delays the chosen stage by fault_delay_ms per
  // scan (ingest), per payload (payload) or per reconstruction, for the payloads
  // [fault_first_payload, fault_first_payload + fault_payload_count) (count 0 = to the end).
  FaultStage fault_stage = FaultStage::kNone;
  double fault_delay_ms = 0.0;
  std::uint32_t fault_first_payload = 0;
  std::uint32_t fault_payload_count = 0;
};

/// Fixed memory budget: every buffer is sized from this at start-up.
struct MemoryConfig {
  double memory_budget_mb = 1536.0;
  std::uint32_t scan_slots = 64;  ///< revolutions buffered between ingest and accumulator
  std::uint32_t max_points_per_scan = 131'072;
  std::uint32_t packet_slots = 4096;
  bool lock_memory = true;               ///< mlockall + pre-faulting at start-up
  std::uint32_t graph_slots = 4;         ///< pose-graph updates buffered between ingest and mission
  std::uint32_t max_keyframes = 16'384;  ///< keyframes of one pose-graph update
  /// Odometry samples the mission's pose view keeps (at 20 Hz): 2 h of walking reserved at
  /// start-up; a longer mission still keeps every one, its storage then grows.
  std::uint32_t max_pose_samples = 144'000;
  /// glibc's mmap threshold, fixed at start-up: every allocation of at least this size gets its
  /// own mapping, returned to the system when freed. 0 = glibc's default, which raises the
  /// threshold to the largest block freed so far (up to 32 MB), after which such blocks come from
  /// the heap and stay resident once freed. Not in the paper.
  std::uint32_t malloc_mmap_threshold_kb = 128;
};

/// Where the daemon's data comes from; the live back-ends are the drivers' (issue 7).
enum class SourceBackend : std::uint8_t { kReplay, kLive };

struct SourcesConfig {
  SourceBackend backend = SourceBackend::kReplay;
  std::string replay_path;  ///< recording for the replay back-end (`sylva run --replay` overrides)
  double replay_speed = 1.0;  ///< 1 = real time, S = S x, 0 = lockstep (`--speed` overrides)
  /// Live back-end: the mission ends after this long without a LiDAR packet or a pose (counted
  /// from the first one); 0 = never (SIGTERM ends it).
  double live_idle_end_s = 0.0;
};

/// Budgets `sylva bench deadline --check` enforces (issue 6 targets); a negative value = unchecked.
struct BudgetConfig {
  double payload_latency_p50_s = 0.5;
  double payload_latency_p99_s = 1.0;
  double final_reconstruction_s = 2.0;  ///< mission end -> last reconstruction
  double peak_rss_mb = 512.0;
  std::int64_t max_deadline_misses = 0;
  std::int64_t max_dropped_scans = 0;
  std::int64_t max_ingest_allocations = 0;    ///< steady-state allocations of the ingest thread
  std::int64_t max_pipeline_allocations = 0;  ///< of the mission thread (Embree's own apart)
};

/// Threads of the pipeline (priorities for SCHED_FIFO where permitted).
struct ThreadsConfig {
  ThreadConfig ingest{80, -1};
  ThreadConfig accumulator{70, -1};
  ThreadConfig payload_worker{50, -1};
  ThreadConfig reconstruction_worker{40, -1};
  ThreadConfig store{30, -1};
};

struct RuntimeConfig {
  SchedulerConfig scheduler;
  MemoryConfig memory;
  ThreadsConfig threads;
  SourcesConfig sources;
  BudgetConfig budgets;
};

}  // namespace sylva
