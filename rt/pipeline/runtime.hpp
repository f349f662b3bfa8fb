// Runtime: the method (Mission) driven by threads from the HAL, for `sylva run` and
// `sylva bench deadline`.
//
// Threads and hand-overs (all buffers sized at configure() from [memory]; rings carry handles):
//   ingest   LidarSource + PoseSource -> decode packets, assemble revolutions into scan slots
//            -> SpscRing<Event> (scan slot index, odometry sample, pose-graph slot index).
//            Never blocks on a slow consumer: with no free slot or no ring space the scan (or
//            sample) is dropped and counted. Only a lockstep replay (speed 0) waits instead,
//            because a recording can wait and live data cannot.
//   accumulator  pops ingest's events in order, holds each scan until odometry covers its last
//            point (as `sylva process` does) and feeds Mission's accumulating side (deskew,
//            registration, voxel filter). A completed payload goes into a free payload slot
//            (scheduler.payload_queue_depth of them; its points handed over, not copied) ->
//            SpscRing<Event> to the mission thread, together with the odometry and pose-graph
//            events in their order. So scans keep flowing while a payload is processed.
//   mission  pops those events in order and drives Mission's processing side: poses, payload
//            segmentation, Tree Manager, terrain and reconstructions (and one ready tree at a
//            time while idle). The scheduler (DegradationLadder) observes every payload's
//            latency and sheds work in the documented order, the last step dropping the oldest
//            queued payload; fault injection slows a chosen stage.
//   caller   (sylva run / bench) supervises: signals, watchdog while every worker is alive.
// The results equal `sylva process` on the same recording whenever no scan is dropped and the
// ladder stays at normal (docs/RUNTIME.md gives the tolerance).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "drivers/hal/clock.hpp"
#include "drivers/hal/lidar_source.hpp"
#include "drivers/hal/pose_source.hpp"
#include "rt/degradation_ladder.hpp"
#include "rt/latency_recorder.hpp"
#include "rt/memory_budget.hpp"
#include "rt/pipeline/mission.hpp"

namespace sylva {

struct RuntimeOptions {
  MissionOptions mission{};
  /// Back-pressure instead of dropping (a lockstep replay); payload latency is then measured from
  /// when the mission thread takes the payload, its assembly added back (the wait in the queue
  /// left out), as queueing in lockstep is not real time.
  bool lockstep = false;
  /// Sensor model and XT32 calibration of the source (the replay reads them from the recording).
  std::string sensor_model = "hesai_xt32";
  std::string calibration_csv;
};

/// One step of the ladder, for the report.
struct LadderEvent {
  std::uint64_t payload = 0;  ///< payloads observed so far
  rt::DegradeLevel from = rt::DegradeLevel::kNormal;
  rt::DegradeLevel to = rt::DegradeLevel::kNormal;
  double latency_s = 0.0;
};

/// What the payload hook gets (Runtime::set_payload_hook), on the mission thread.
struct PayloadReport {
  const PayloadTiming* timing = nullptr;  ///< the payload; nullptr in the final call
  bool finished = false;                  ///< the final call, after Mission::finish()
  std::uint64_t payloads = 0;             ///< payloads observed so far
  double latency_s = 0.0;                 ///< this payload's latency, as the scheduler saw it
  double deadline_s = 0.0;                ///< scheduler.payload_deadline_s
  rt::DegradeLevel level = rt::DegradeLevel::kNormal;
  rt::DegradeLevel highest_level = rt::DegradeLevel::kNormal;
  std::uint64_t deadline_misses = 0;
  std::uint64_t scans_dropped_ingest = 0;  ///< so far (ingest's counter, read atomically)
  std::uint64_t scans_dropped_by_ladder = 0;
  std::uint64_t payloads_dropped = 0;
};
/// Called after each payload once the scheduler has seen its latency, and once more after
/// Mission::finish(); on the mission thread, with Mission's processing side quiescent (the live
/// view). Its accumulating side may run meanwhile on the accumulator thread: the hook must not
/// call accumulator_stats() or buffer_sizes().
using PayloadHook = std::function<void(Mission&, const PayloadReport&)>;

/// Everything `sylva bench deadline` reports.
struct RunReport {
  // Ingest.
  std::uint64_t packets = 0;
  std::uint64_t bad_packets = 0;
  std::uint64_t lost_packets = 0;  ///< missing from the sensor's sequence
  std::uint64_t scans = 0;         ///< revolutions assembled
  std::uint64_t scans_dropped_no_slot = 0;
  std::uint64_t scan_points_truncated = 0;
  std::uint64_t odometry_dropped = 0;
  std::uint64_t graphs_dropped = 0;
  std::uint64_t graph_keyframes_truncated = 0;
  // Accumulator thread.
  std::uint64_t scans_fed = 0;
  std::uint64_t scans_dropped_by_ladder = 0;  ///< by the slot safeguard (overflow_drops)
  std::uint64_t overflow_drops = 0;      ///< times the scan slots were 7/8 full and old scans went
  std::uint64_t payloads_assembled = 0;  ///< handed to the mission thread
  std::size_t payload_slots_high_water = 0;  ///< payload slots taken at once (queued + in work)
  // Mission thread.
  std::uint64_t payloads = 0;
  std::uint64_t payloads_dropped = 0;  ///< queued payloads dropped by the ladder's last step
  std::uint64_t deadline_misses = 0;
  std::array<std::uint64_t, rt::kDegradeLevels> steps_up{};
  std::array<std::uint64_t, rt::kDegradeLevels> steps_down{};
  rt::DegradeLevel highest_level = rt::DegradeLevel::kNormal;
  std::vector<LadderEvent> ladder_events;  ///< in order (the first kMaxLadderEvents)
  // Queues.
  std::size_t event_ring_high_water = 0;
  std::size_t scan_slots_high_water = 0;  ///< scan slots in use at once
  /// Distinct scan slots ingest ever filled (their pages resident); at most the high-water mark,
  /// as free slots are reused most recently freed first.
  std::size_t scan_slots_used = 0;
  std::size_t pending_scans_high_water = 0;
  // Latencies (ms).
  rt::LatencySummary ingest_batch;  ///< decode + assemble one receive() batch
  rt::LatencySummary accumulator;   ///< one scan into the accumulating side
  rt::LatencySummary pose_graph;
  rt::LatencySummary payload_assembly;  ///< take_payload: the voxel filter's finish, the crop
  rt::LatencySummary segmentation;
  rt::LatencySummary tree_manager;
  rt::LatencySummary terrain;
  rt::LatencySummary reconstruction;
  rt::LatencySummary
      idle_reconstruction;  ///< one tree per lane at once, between messages (not in lockstep)
  rt::LatencySummary payload_latency;  ///< payload complete -> its clusters in the tree database
  /// Mission end (the accumulator took ingest's end marker) -> finish() done: the last partial
  /// payload, what was queued, and the final reconstructions.
  double final_reconstruction_s = 0.0;
  // Allocations after enter_steady_state() (hooks_installed false = not counted).
  bool allocation_hooks = false;
  std::uint64_t ingest_allocations = 0;
  std::uint64_t accumulator_allocations = 0;
  std::uint64_t pipeline_allocations = 0;  ///< mission thread, before finish()
  std::uint64_t helper_allocations = 0;    ///< the segmentation / reconstruction helper threads
  /// The mission thread's allocations inside Embree (BVH builds, its mesh objects), before
  /// finish(): Embree's own allocator, bounded by its memory monitor; not in the figure above.
  std::uint64_t embree_allocations = 0;
  std::uint64_t finish_allocations = 0;  ///< finish() (end of mission, not steady state)
  std::uint64_t hook_allocations = 0;    ///< the payload hook's (live view), not counted above
  // Set-up.
  std::string thread_warnings;
  bool stopped_early = false;  ///< request_stop() before the source ended
};

/// What another thread (the supervisor: the CAN status frame, the status LED) may read while the
/// workers run; RunReport is the workers' own until finished(). Each field is read atomically.
struct RuntimeStatus {
  std::uint64_t packets = 0;  ///< LiDAR packets received
  std::uint64_t payloads = 0;
  std::uint64_t deadline_misses = 0;
  std::uint32_t trees_reconstructed = 0;  ///< alive trees with a reconstruction
  rt::DegradeLevel level = rt::DegradeLevel::kNormal;
};

class Runtime {
 public:
  static constexpr std::size_t kEventRingSlots = 8192;
  static constexpr std::size_t kMaxLadderEvents = 4096;

  Runtime();
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  /// Sizes every buffer and checks them against memory.memory_budget_mb (kCapacity with the
  /// numbers when they do not fit). The sources and the clock must outlive the Runtime.
  Status configure(const SylvaConfig& config, const RuntimeOptions& options,
                   hal::LidarSource& lidar, hal::PoseSource& poses, hal::Clock& clock);
  /// The buffers configure() sized (also when it failed the budget check).
  [[nodiscard]] const rt::MemoryBudget& budget() const noexcept { return budget_; }
  /// One item of budget() and how much of it is resident.
  struct BufferUse {
    std::string name;
    std::uint64_t reserved_bytes = 0;
    std::optional<std::uint64_t> resident_bytes;  ///< none: not measured (inside a driver)
  };
  /// budget()'s items with their resident bytes, measured now (mincore, through each stage's
  /// buffer_bytes(); rt/resident_memory.hpp). Pages stay resident once written, so after a
  /// mission these are the buffers' high-water marks. Call when the threads have stopped (or
  /// accept a racy snapshot); allocates (the names).
  [[nodiscard]] std::vector<BufferUse> buffer_use() const;

  /// Set before start(): see PayloadHook. Its time counts in no payload's latency (it runs after
  /// the scheduler's observation) and its allocations in hook_allocations, not
  /// pipeline_allocations.
  void set_payload_hook(PayloadHook hook) { payload_hook_ = std::move(hook); }

  /// Starts the ingest, accumulator and mission threads.
  Status start();
  /// Asks ingest to stop reading; queued data is still processed, then Mission::finish() runs.
  void request_stop() noexcept { stop_requested_.store(true, std::memory_order_release); }
  /// True once the mission thread has finished (finish() done). Then join().
  [[nodiscard]] bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }
  /// Loop counters of the workers: the supervisor's watchdog sends WATCHDOG=1 only while each
  /// moves (or has ended normally).
  [[nodiscard]] std::uint64_t ingest_heartbeat() const noexcept {
    return ingest_heartbeat_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t accumulator_heartbeat() const noexcept {
    return accumulator_heartbeat_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] bool accumulator_done() const noexcept {
    return accumulator_done_.load(std::memory_order_acquire);
  }
  [[nodiscard]] std::uint64_t mission_heartbeat() const noexcept {
    return mission_heartbeat_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] bool ingest_done() const noexcept {
    return ingest_done_.load(std::memory_order_acquire);
  }
  /// Counters for the supervisor thread (see RuntimeStatus).
  [[nodiscard]] RuntimeStatus status() const noexcept;
  /// Waits for the threads; the error of a source that failed, if any.
  Status join();

  [[nodiscard]] Mission& mission() noexcept { return mission_; }
  [[nodiscard]] const Mission& mission() const noexcept { return mission_; }
  [[nodiscard]] const RunReport& report() const noexcept { return report_; }

 private:
  struct Event;
  struct ScanSlot;
  struct GraphSlot;
  struct Rings;
  /// Free slot indices, which come back through an SpscRing in the order they were freed, handed
  /// out most recently freed first: only as many slots are ever filled (their pages resident) as
  /// were in use at once. Owned by the ring's consumer thread.
  class FreeSlots {
   public:
    void reset(std::size_t slots) {
      stack_.assign(slots, 0);
      size_ = 0;
    }
    /// Takes what the ring returned, then the most recently freed slot; false when none is free.
    template <typename Ring>
    bool take(Ring& ring, std::uint32_t& slot) noexcept {
      std::uint32_t freed = 0;
      while (size_ < stack_.size() && ring.try_pop(freed)) stack_[size_++] = freed;
      if (size_ == 0) return false;
      slot = stack_[--size_];
      return true;
    }
    /// A taken slot that was not used goes back on top.
    void put_back(std::uint32_t slot) noexcept { stack_[size_++] = slot; }
    [[nodiscard]] std::size_t free() const noexcept { return size_; }

   private:
    std::vector<std::uint32_t> stack_;
    std::size_t size_ = 0;
  };
  void ingest_main();
  void accumulator_main();
  void mission_main();
  /// Accumulator thread: the payload the last scan completed into a free slot, then to the
  /// mission thread (waits for a slot when every one is queued or in work).
  void hand_over_payload(StampNs origin_ns, bool last);
  /// Accumulator thread: pushes an event to the mission thread, waiting for room.
  void forward(const Event& event);
  /// One of Mission::reconstruct_next() while no message waits and no payload is on its way;
  /// false when no tree was ready.
  bool reconstruct_when_idle();
  // Mission thread helpers.
  void release_scans(bool all);
  void feed_scan(std::uint32_t slot, StampNs origin_ns);
  void observe_payloads(StampNs origin_ns);
  void apply_degradation();
  void call_payload_hook(const PayloadTiming* timing, double latency_s);
  void publish_status();
  StampNs origin_of(const Event& event);

  SylvaConfig config_{};
  RuntimeOptions options_{};
  hal::LidarSource* lidar_ = nullptr;
  hal::PoseSource* poses_ = nullptr;
  hal::Clock* clock_ = nullptr;
  rt::MemoryBudget budget_;
  struct BudgetItems {  ///< where configure() put each measured item in budget_
    std::size_t scan_slots = SIZE_MAX, packet_batch = SIZE_MAX, graph_slots = SIZE_MAX,
                rings = SIZE_MAX, mission_begin = SIZE_MAX, payload_slots = SIZE_MAX;
  };
  BudgetItems budget_items_;
  Mission mission_;
  std::unique_ptr<Rings> rings_;
  std::vector<ScanSlot> scan_slots_;
  std::vector<GraphSlot> graph_slots_;
  std::vector<hal::PacketSlot> packets_;
  std::vector<StampedPose> odometry_batch_;
  std::vector<StampedPose> graph_scratch_;
  // Ingest thread state: free scan slots, most recently freed on top (see take_slot).
  FreeSlots free_scan_slots_;
  std::vector<bool> slot_used_;  // per scan slot: ingest has taken it at least once
  // Payload slots: the queue between the accumulator and mission threads.
  std::vector<CompletedPayload> payload_slots_;
  std::vector<double> payload_assembly_ms_;  // per payload slot: take_payload's time
  // Accumulator thread state.
  FreeSlots free_payload_slots_;
  std::vector<std::uint32_t> pending_;   // scan slots waiting for odometry (a FIFO)
  std::vector<StampNs> pending_origin_;  // per scan slot: when its latency starts
  std::size_t pending_head_ = 0;
  std::size_t pending_count_ = 0;
  StampNs latest_odometry_ns_ = 0;
  bool have_odometry_ = false;
  std::uint64_t drop_scans_left_ = 0;
  // Mission thread state.
  std::size_t timings_seen_ = 0;
  bool drop_next_payload_ = false;  // the ladder's last step: the next queued payload goes
  std::unique_ptr<rt::DegradationLadder> ladder_;
  rt::LatencyRecorder ingest_batch_ms_, accumulator_ms_, pose_graph_ms_, assembly_ms_,
      segmentation_ms_, tree_manager_ms_, terrain_ms_, reconstruction_ms_, payload_latency_ms_,
      idle_reconstruction_ms_;
  RunReport report_{};
  std::atomic<std::size_t> slots_in_use_{0};
  std::atomic<bool> stop_requested_{false};
  std::atomic<bool> ingest_done_{false};
  std::atomic<std::uint64_t> ingest_heartbeat_{0};
  std::atomic<std::uint64_t> accumulator_heartbeat_{0};
  std::atomic<bool> accumulator_done_{false};
  std::atomic<std::uint64_t> mission_heartbeat_{0};
  std::atomic<std::size_t> payloads_queued_{0};   // being assembled or queued, not yet taken
  std::atomic<std::size_t> payloads_in_ring_{0};  // handed over (in the ring), not yet taken
  std::atomic<std::uint64_t> scans_dropped_by_ladder_{0};  // mirror of report_'s, for the hook
  std::atomic<bool> finished_{false};
  std::atomic<std::uint64_t> scans_dropped_ingest_{0};  // mirror of report_'s, for the hook
  PayloadHook payload_hook_;
  // RuntimeStatus: written by ingest (packets) and the mission thread (the rest), read by anyone.
  std::atomic<std::uint64_t> status_packets_{0};
  std::atomic<std::uint64_t> status_payloads_{0};
  std::atomic<std::uint64_t> status_deadline_misses_{0};
  /// Reconstructed trees of the tree database (saplings and stems below the caliper included).
  std::atomic<std::uint32_t> status_trees_reconstructed_{0};
  std::atomic<std::uint8_t> status_level_{0};
  std::optional<Error> ingest_error_;
  std::string ingest_warning_;       // written by the ingest thread only
  std::string mission_warning_;      // written by the mission thread only
  std::string accumulator_warning_;  // written by the accumulator thread only
  std::thread ingest_thread_;
  std::thread accumulator_thread_;
  std::thread mission_thread_;
};

}  // namespace sylva
