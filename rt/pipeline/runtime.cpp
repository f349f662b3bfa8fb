// Runtime: the threads around Mission (see runtime.hpp).
#include "rt/pipeline/runtime.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>

#include "core/base/alloc_guard.hpp"
#include "core/base/buffer_bytes.hpp"
#include "drivers/lidar/revolution_assembler.hpp"
#include "drivers/lidar/sensor_model.hpp"
#include "drivers/lidar/vlp16_packet.hpp"
#include "drivers/lidar/xt32_packet.hpp"
#include "rt/resident_memory.hpp"
#include "rt/spsc_ring.hpp"
#include "rt/thread_setup.hpp"

namespace sylva {
namespace {

constexpr StampNs kReceiveTimeoutNs = 5'000'000;  // a quiet source is polled every 5 ms
constexpr std::size_t kOdometryBatch = 256;
constexpr std::size_t kLatencySamples = 1 << 18;
constexpr std::size_t kPayloadSamples = 1 << 14;

double ms_between(StampNs from_ns, StampNs to_ns) {
  return static_cast<double>(to_ns - from_ns) / 1e6;
}

double real_ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Idle wait of a worker with nothing to do: real time, not the hal::Clock, so that a ManualClock
// only moves by the work (and injected faults) it is meant to measure. 1 ms: at most that much
// added to a scan's (100 ms apart) or a payload's way through, and ~1000 wake-ups a second per
// idle worker (200 us cost ~0.03 cores with two polling workers, docs/RUNTIME.md).
void idle_pause() { std::this_thread::sleep_for(std::chrono::milliseconds(1)); }

}  // namespace

struct Runtime::Event {
  enum class Kind : std::uint8_t { kScan, kOdometry, kGraph, kPayload, kEnd };
  Kind kind = Kind::kEnd;
  bool last_payload = false;  ///< kPayload: the mission's last (partial) one, at full quality
  std::uint32_t slot = 0;     ///< scan, pose-graph or payload slot
  StampNs ingest_ns = 0;  ///< hal::Clock time ingest queued it (the end: the accumulator took it)
  StampedPose pose{};
};

struct Runtime::ScanSlot {
  ScanHeader header{};
  FixedVector<LidarPoint> points;
  StampNs last_point_ns = 0;
};

struct Runtime::GraphSlot {
  std::uint64_t graph_version = 0;
  FixedVector<StampedPose> keyframes;
};

struct Runtime::Rings {
  rt::SpscRing<Event, kEventRingSlots> events;      // ingest -> accumulator
  rt::SpscRing<Event, kEventRingSlots> payloads;    // accumulator -> mission (and the poses)
  rt::SpscRing<std::uint32_t, 65'536> free_scans;   // accumulator -> ingest
  rt::SpscRing<std::uint32_t, 1024> free_graphs;    // mission -> ingest
  rt::SpscRing<std::uint32_t, 1024> free_payloads;  // mission -> accumulator
};

Runtime::Runtime() = default;

Runtime::~Runtime() {
  request_stop();
  (void)join();
}

std::vector<Runtime::BufferUse> Runtime::buffer_use() const {
  std::vector<BufferUse> use;
  for (const rt::BudgetItem& item : budget_.items()) use.push_back({item.name, item.bytes, {}});
  const auto set = [&use](std::size_t item, std::uint64_t resident) {
    if (item < use.size()) use[item].resident_bytes = resident;
  };
  // Every buffer_bytes() below reports resident bytes instead of its capacity.
  const ScopedStorageProbe probe(&rt::resident_bytes);
  std::uint64_t bytes = 0;
  for (const ScanSlot& slot : scan_slots_) bytes += sylva::buffer_bytes(slot.points);
  set(budget_items_.scan_slots, bytes);
  set(budget_items_.packet_batch, sylva::buffer_bytes(packets_));
  bytes = sylva::buffer_bytes(graph_scratch_);
  for (const GraphSlot& slot : graph_slots_) bytes += sylva::buffer_bytes(slot.keyframes);
  set(budget_items_.graph_slots, bytes);
  if (rings_) set(budget_items_.rings, storage_bytes_at(rings_.get(), sizeof(Rings)));
  const std::vector<Mission::BufferSize> mission = mission_.buffer_sizes();
  for (std::size_t i = 0; budget_items_.mission_begin < use.size() && i < mission.size(); ++i) {
    const std::size_t item = budget_items_.mission_begin + i;
    if (item < use.size() && use[item].name == mission[i].name) set(item, mission[i].bytes);
  }
  bytes = 0;
  for (const CompletedPayload& slot : payload_slots_)
    bytes += sylva::buffer_bytes_of(slot.points, slot.path);
  set(budget_items_.payload_slots, bytes);
  return use;
}

Status Runtime::configure(const SylvaConfig& config, const RuntimeOptions& options,
                          hal::LidarSource& lidar, hal::PoseSource& poses, hal::Clock& clock) {
  config_ = config;
  options_ = options;
  // Every payload goes into one of the payload slots (hand_over_payload): the accumulator needs
  // no payload buffer of its own.
  options_.mission.payloads_into_slots = true;
  lidar_ = &lidar;
  poses_ = &poses;
  clock_ = &clock;
  const MemoryConfig& m = config.runtime.memory;
  const std::uint64_t scan_slots = m.scan_slots;
  const std::uint64_t points = m.max_points_per_scan;
  budget_ = {};
  budget_items_ = {};
  budget_items_.scan_slots = budget_.items().size();
  budget_.add("scan slots (" + std::to_string(scan_slots) + " x " + std::to_string(points) +
                  " points x " + std::to_string(sizeof(LidarPoint)) + " B)",
              scan_slots * points * sizeof(LidarPoint));
  budget_.add("revolution assembler (2 x " + std::to_string(points) + " points)",
              2 * points * sizeof(LidarPoint));
  budget_items_.packet_batch = budget_.items().size();
  budget_.add("packet batch (" + std::to_string(m.packet_slots) + " x " +
                  std::to_string(sizeof(hal::PacketSlot)) + " B)",
              std::uint64_t{m.packet_slots} * sizeof(hal::PacketSlot));
  budget_items_.graph_slots = budget_.items().size();
  budget_.add("pose-graph slots (" + std::to_string(m.graph_slots + 1) + " x " +
                  std::to_string(m.max_keyframes) + " keyframes)",
              std::uint64_t{m.graph_slots + 1} * m.max_keyframes * sizeof(StampedPose));
  budget_items_.rings = budget_.items().size();
  budget_.add("rings", sizeof(Rings));
  // First the runtime's own buffers, before any of them exists.
  if (auto s = budget_.check(m.memory_budget_mb); !s) return s;
  if (m.scan_slots > 65'536 || m.graph_slots > 1024) {
    return fail(ErrorCode::kConfig, "memory.scan_slots <= 65536 and memory.graph_slots <= 1024");
  }
  const std::uint32_t payload_slots = config.runtime.scheduler.payload_queue_depth;
  if (payload_slots < 1 || payload_slots > 1024) {
    return fail(ErrorCode::kConfig, "scheduler.payload_queue_depth: expected 1 to 1024, found " +
                                        std::to_string(payload_slots));
  }

  // Then Mission's, as its configure() sized them (its stages size themselves, so their exact
  // figures exist only afterwards), before any thread starts or the runtime allocates.
  if (auto s = mission_.configure(config, options_.mission); !s) return s;
  budget_items_.mission_begin = budget_.items().size();
  for (const Mission::BufferSize& b : mission_.buffer_sizes()) budget_.add(b.name, b.bytes);
  CompletedPayload sizing;  // the slots' capacities, as Mission's accumulator has them
  mission_.allocate_payload(sizing);
  budget_items_.payload_slots = budget_.items().size();
  budget_.add(
      "payload slots (scheduler.payload_queue_depth = " + std::to_string(payload_slots) + " x " +
          std::to_string(sizing.points.capacity()) + " points)",
      std::uint64_t{payload_slots} * (sizing.points.storage_bytes() + sizing.path.storage_bytes()));
  sizing = {};
  if (auto s = budget_.check(m.memory_budget_mb); !s) return s;
  rings_ = std::make_unique<Rings>();
  payload_slots_ = std::vector<CompletedPayload>(payload_slots);
  for (std::uint32_t i = 0; i < payload_slots; ++i) {
    mission_.allocate_payload(payload_slots_[i]);
    (void)rings_->free_payloads.try_push(i);
  }
  payload_assembly_ms_.assign(payload_slots, 0.0);
  free_payload_slots_.reset(payload_slots);
  scan_slots_ = std::vector<ScanSlot>(m.scan_slots);
  free_scan_slots_.reset(m.scan_slots);
  slot_used_ = std::vector<bool>(m.scan_slots, false);
  for (std::uint32_t i = 0; i < m.scan_slots; ++i) {
    scan_slots_[i].points.allocate(m.max_points_per_scan);
    if (m.lock_memory) {  // pre-fault: construct every point once so the pages are resident
      (void)scan_slots_[i].points.try_resize(m.max_points_per_scan);
      scan_slots_[i].points.clear();
    }
    (void)rings_->free_scans.try_push(i);
  }
  graph_slots_ = std::vector<GraphSlot>(m.graph_slots);
  for (std::uint32_t i = 0; i < m.graph_slots; ++i) {
    graph_slots_[i].keyframes.allocate(m.max_keyframes);
    (void)rings_->free_graphs.try_push(i);
  }
  graph_scratch_.assign(m.max_keyframes, StampedPose{});
  packets_ = std::vector<hal::PacketSlot>(m.packet_slots);
  odometry_batch_.assign(kOdometryBatch, StampedPose{});
  pending_.assign(m.scan_slots, 0);
  pending_origin_.assign(m.scan_slots, 0);
  ladder_ = std::make_unique<rt::DegradationLadder>(config.runtime.scheduler);
  for (rt::LatencyRecorder* r :
       {&ingest_batch_ms_, &accumulator_ms_, &pose_graph_ms_, &idle_reconstruction_ms_}) {
    r->reserve(kLatencySamples);
  }
  for (rt::LatencyRecorder* r : {&assembly_ms_, &segmentation_ms_, &tree_manager_ms_, &terrain_ms_,
                                 &reconstruction_ms_, &payload_latency_ms_}) {
    r->reserve(kPayloadSamples);
  }
  report_ = {};
  report_.ladder_events.reserve(kMaxLadderEvents);
  report_.allocation_hooks = alloc_guard::hooks_installed();
  return {};
}

Status Runtime::start() {
  if (!rings_) return fail(ErrorCode::kInternal, "Runtime::start() before configure()");
  mission_thread_ = std::thread([this] { mission_main(); });
  accumulator_thread_ = std::thread([this] { accumulator_main(); });
  ingest_thread_ = std::thread([this] { ingest_main(); });
  return {};
}

Status Runtime::join() {
  if (ingest_thread_.joinable()) ingest_thread_.join();
  if (accumulator_thread_.joinable()) accumulator_thread_.join();
  if (mission_thread_.joinable()) mission_thread_.join();
  report_.thread_warnings = ingest_warning_;
  for (const std::string* w : {&accumulator_warning_, &mission_warning_}) {
    if (!w->empty()) report_.thread_warnings += (report_.thread_warnings.empty() ? "" : " ") + *w;
  }
  if (ingest_error_) return *ingest_error_;
  return {};
}

// ---------------------------------------------------------------------------------------------
// Ingest thread.

void Runtime::ingest_main() {
  if (auto s = rt::apply_thread_config(config_.runtime.threads.ingest, "sylva-ingest"); !s) {
    ingest_warning_ = s.error().message;
  }
  const bool vlp16 = options_.sensor_model.find("vlp16") != std::string::npos ||
                     options_.sensor_model.find("velodyne") != std::string::npos;
  lidar::SensorModel model = vlp16 ? lidar::vlp16_model() : lidar::xt32_nominal_model();
  if (!vlp16 && !options_.calibration_csv.empty()) {
    auto parsed = lidar::xt32_model_from_csv_text(options_.calibration_csv, "sensor_calibration");
    if (!parsed) {
      ingest_error_ = std::move(parsed).error();
    } else {
      model = *parsed;
    }
  }
  lidar::DecodeOptions decode;
  decode.return_mode = ReturnMode::kStrongest;
  decode.min_range_m = model.min_range_m;
  decode.max_range_m = model.max_range_m;
  lidar::RevolutionAssembler assembler(config_.runtime.memory.max_points_per_scan);
  lidar::PacketPoints packet_points;
  hal::PoseGraphUpdate graph;
  Rings& rings = *rings_;
  const SchedulerConfig& scheduler = config_.runtime.scheduler;
  const bool ingest_fault =
      scheduler.fault_stage == FaultStage::kIngest && scheduler.fault_delay_ms > 0.0;

  // Pushes an event; a lockstep replay waits for room, live data is dropped (false).
  const auto push = [&](const Event& event) {
    while (!rings.events.try_push(event)) {
      if (!options_.lockstep || stop_requested_.load(std::memory_order_acquire)) return false;
      idle_pause();
    }
    report_.event_ring_high_water =
        std::max(report_.event_ring_high_water, rings.events.size_approx());
    return true;
  };
  // The most recently freed slot (FreeSlots), so the slots in use cycle through as few slots as
  // the queue ever needed instead of through all of them in turn.
  const auto take_slot = [&](std::uint32_t& slot) {
    while (!free_scan_slots_.take(rings.free_scans, slot)) {
      if (!options_.lockstep || stop_requested_.load(std::memory_order_acquire)) return false;
      idle_pause();
    }
    if (!slot_used_[slot]) {
      slot_used_[slot] = true;
      ++report_.scan_slots_used;
    }
    return true;
  };
  const auto on_scan = [&](const lidar::Scan& scan) {
    ++report_.scans;
    std::uint32_t slot = 0;
    // Room for the scan event must exist before a slot is taken (one producer: size only falls).
    if (!options_.lockstep && rings.events.size_approx() >= kEventRingSlots) {
      scans_dropped_ingest_.store(++report_.scans_dropped_no_slot, std::memory_order_relaxed);
      return;
    }
    // Counted in use before the free slots are looked at (sequentially consistent, as the
    // accumulator's push-then-decrement): a slot freed after that look still counts, so a slot
    // never filled before is only taken when every filled one is in use, and scan_slots_used
    // never exceeds the high-water mark.
    const std::size_t in_use = slots_in_use_.fetch_add(1) + 1;
    if (!take_slot(slot)) {
      slots_in_use_.fetch_sub(1);
      scans_dropped_ingest_.store(++report_.scans_dropped_no_slot, std::memory_order_relaxed);
      return;
    }
    // (A lockstep wait for a free slot holds the count one above the slots: capped.)
    report_.scan_slots_high_water =
        std::max(report_.scan_slots_high_water, std::min(in_use, scan_slots_.size()));
    ScanSlot& s = scan_slots_[slot];
    s.header = scan.header;
    s.points.clear();
    s.last_point_ns = scan.header.stamp_ns;
    for (const LidarPoint& p : scan.points) {
      if (!s.points.try_push_back(p)) {
        ++report_.scan_points_truncated;
        continue;
      }
      s.last_point_ns = std::max(s.last_point_ns, scan.header.stamp_ns + p.time_offset_ns);
    }
    Event e;
    e.kind = Event::Kind::kScan;
    e.slot = slot;
    e.ingest_ns = clock_->now_ns();
    if (!push(e)) {  // (cannot happen outside lockstep stop)
      scans_dropped_ingest_.store(++report_.scans_dropped_no_slot, std::memory_order_relaxed);
    }
    if (ingest_fault) {
      clock_->sleep_until_ns(clock_->now_ns() + from_seconds(scheduler.fault_delay_ms / 1e3));
    }
  };

  alloc_guard::enter_steady_state();
  bool lidar_ended = false, poses_ended = false;
  std::uint32_t graph_slot = 0;
  bool have_graph_slot = false;
  while (!ingest_error_) {
    ingest_heartbeat_.fetch_add(1, std::memory_order_relaxed);
    if (stop_requested_.load(std::memory_order_acquire)) {
      report_.stopped_early = !(lidar_ended && poses_ended);
      break;
    }
    std::size_t received = 0;
    if (!lidar_ended) {
      auto got = lidar_->receive(packets_, kReceiveTimeoutNs);
      if (!got) {
        ingest_error_ = std::move(got).error();
        break;
      }
      received = *got;
      const StampNs t0 = clock_->now_ns();
      for (std::size_t i = 0; i < received; ++i) {
        const hal::PacketSlot& packet = packets_[i];
        ++report_.packets;
        Status decoded;
        if (vlp16) {
          auto parsed = lidar::parse_vlp16(packet.payload(), report_.packets - 1);
          decoded = parsed ? lidar::decode_vlp16(*parsed, packet.receive_stamp_ns, model, decode,
                                                 packet_points)
                           : Status(std::move(parsed).error());
        } else {
          auto parsed = lidar::parse_xt32(packet.payload(), report_.packets - 1);
          decoded = parsed ? lidar::decode_xt32(*parsed, model, decode, packet_points)
                           : Status(std::move(parsed).error());
        }
        if (!decoded) {
          ++report_.bad_packets;
          continue;
        }
        assembler.add(packet_points, on_scan);
      }
      if (received > 0) ingest_batch_ms_.record(ms_between(t0, clock_->now_ns()));
      status_packets_.store(report_.packets, std::memory_order_relaxed);
      lidar_ended = received == 0 && lidar_->link_state() == hal::LinkState::kEnded;
    }
    if (!poses_ended) {
      // A graph update needs a slot to land in; without one it lands in scratch and is dropped.
      if (!have_graph_slot) {
        have_graph_slot = rings.free_graphs.try_pop(graph_slot);
        while (!have_graph_slot && options_.lockstep &&
               !stop_requested_.load(std::memory_order_acquire)) {
          idle_pause();
          have_graph_slot = rings.free_graphs.try_pop(graph_slot);
        }
      }
      if (have_graph_slot) {
        FixedVector<StampedPose>& kf = graph_slots_[graph_slot].keyframes;
        (void)kf.try_resize(kf.capacity());
        graph.keyframes = kf.span();
      } else {
        graph.keyframes = graph_scratch_;
      }
      auto batch = poses_->receive(odometry_batch_, graph, received == 0 ? kReceiveTimeoutNs : 0);
      if (!batch) {
        ingest_error_ = std::move(batch).error();
        break;
      }
      for (std::size_t i = 0; i < batch->odometry_count; ++i) {
        Event e;
        e.kind = Event::Kind::kOdometry;
        e.pose = odometry_batch_[i];
        e.ingest_ns = clock_->now_ns();
        if (!push(e)) ++report_.odometry_dropped;
      }
      if (batch->has_graph) {
        report_.graph_keyframes_truncated += graph.truncated_keyframes;
        bool queued = false;
        if (have_graph_slot) {
          GraphSlot& g = graph_slots_[graph_slot];
          g.graph_version = graph.graph_version;
          g.keyframes.truncate(graph.keyframe_count);
          Event e;
          e.kind = Event::Kind::kGraph;
          e.slot = graph_slot;
          e.ingest_ns = clock_->now_ns();
          queued = push(e);
          have_graph_slot = !queued;  // a slot not handed over is kept for the next update
        }
        if (!queued) ++report_.graphs_dropped;
      }
      poses_ended = batch->ended;
    }
    if (lidar_ended && poses_ended) break;
  }
  // End of the mission (or a stop): the buffered revolution still carries data.
  assembler.flush(on_scan);
  report_.lost_packets = assembler.counters().lost_packets;
  report_.ingest_allocations = alloc_guard::this_thread_steady_state_allocations();
  alloc_guard::leave_steady_state();
  Event end;
  end.kind = Event::Kind::kEnd;
  end.ingest_ns = clock_->now_ns();
  while (!rings.events.try_push(end)) idle_pause();  // the end marker must arrive
  ingest_done_.store(true, std::memory_order_release);
}

// ---------------------------------------------------------------------------------------------
// Accumulator thread.

StampNs Runtime::origin_of(const Event& event) {
  // Lockstep: queueing behind back-pressure is not real time, so latency starts when the
  // accumulator takes the event.
  return options_.lockstep ? clock_->now_ns() : event.ingest_ns;
}

void Runtime::forward(const Event& event) {
  // Waits rather than drops: the mission thread takes odometry and graph events quickly; while
  // this waits, scans wait in their slots (the slot safeguard runs only when scans are taken).
  while (!rings_->payloads.try_push(event)) idle_pause();
}

void Runtime::feed_scan(std::uint32_t slot, StampNs origin_ns) {
  ScanSlot& s = scan_slots_[slot];
  if (drop_scans_left_ > 0) {
    --drop_scans_left_;
    ++report_.scans_dropped_by_ladder;
    scans_dropped_by_ladder_.store(report_.scans_dropped_by_ladder, std::memory_order_relaxed);
  } else {
    ++report_.scans_fed;
    // Stage times on the real clock, as Mission's own: a ManualClock (tests) moves by other
    // threads' injected delays.
    const auto t0 = std::chrono::steady_clock::now();
    const bool complete = mission_.accumulate_scan(s.header, s.points.span());
    accumulator_ms_.record(real_ms_since(t0));
    if (complete) hand_over_payload(origin_ns, false);
  }
  // Back to ingest first, then out of the count: a slot ingest cannot see yet still counts as
  // in use, so the distinct slots ingest ever took never exceed the high-water mark.
  (void)rings_->free_scans.try_push(slot);  // never full: it holds at most scan_slots indices
  slots_in_use_.fetch_sub(1);
}

void Runtime::hand_over_payload(StampNs origin_ns, bool last) {
  // Counted as queued from here, before the wait for a slot and the assembly: the mission thread
  // starts no idle-time reconstruction while a payload is on its way, and a budgeted pass yields
  // to it (on one thread the assembly kept the mission from starting one).
  payloads_queued_.fetch_add(1, std::memory_order_relaxed);
  // A free payload slot, most recently freed first (as few slots resident as were ever needed).
  std::uint32_t slot = 0;
  while (!free_payload_slots_.take(rings_->free_payloads, slot)) {
    idle_pause();  // every slot queued or in work: the mission thread frees one per payload
  }
  const auto t0 = std::chrono::steady_clock::now();
  const bool taken = mission_.take_payload(payload_slots_[slot]);
  const double assembly_ms = real_ms_since(t0);
  if (!taken) {
    // Nothing to process (no scan since the last payload, or no odometry at its centre): the
    // slot goes back on this thread's own stack (free_payloads has one producer, the mission
    // thread). The counters are cumulative and travel with the next payload, or reach finish().
    free_payload_slots_.put_back(slot);
    payloads_queued_.fetch_sub(1, std::memory_order_relaxed);
    return;
  }
  report_.payload_slots_high_water = std::max(report_.payload_slots_high_water,
                                              payload_slots_.size() - free_payload_slots_.free());
  assembly_ms_.record(assembly_ms);
  ++report_.payloads_assembled;
  payload_assembly_ms_[slot] = assembly_ms;
  Event e;
  e.kind = Event::Kind::kPayload;
  e.slot = slot;
  e.ingest_ns = origin_ns;
  e.last_payload = last;
  payloads_in_ring_.fetch_add(1, std::memory_order_relaxed);
  forward(e);
}

void Runtime::release_scans(bool all) {
  while (pending_count_ > 0) {
    const std::uint32_t slot = pending_[pending_head_];
    if (!all && !(have_odometry_ && scan_slots_[slot].last_point_ns <= latest_odometry_ns_)) break;
    pending_head_ = (pending_head_ + 1) % pending_.size();
    --pending_count_;
    feed_scan(slot, pending_origin_[slot]);
  }
}

void Runtime::accumulator_main() {
  if (auto s = rt::apply_thread_config(config_.runtime.threads.accumulator, "sylva-accum"); !s) {
    accumulator_warning_ = s.error().message;
  }
  Rings& rings = *rings_;
  alloc_guard::enter_steady_state();
  Event e;
  for (;;) {
    accumulator_heartbeat_.fetch_add(1, std::memory_order_relaxed);
    if (!rings.events.try_pop(e)) {
      idle_pause();
      continue;
    }
    if (e.kind == Event::Kind::kEnd) break;
    switch (e.kind) {
      case Event::Kind::kScan: {
        // Safeguard outside the ladder: when the scan slots are nearly all taken, ingest is about
        // to drop fresh data; drop the oldest queued scans instead, down to half the slots.
        const std::size_t in_use = slots_in_use_.load(std::memory_order_relaxed);
        const std::size_t slots = scan_slots_.size();
        if (!options_.lockstep && drop_scans_left_ == 0 && in_use * 8 > slots * 7) {
          drop_scans_left_ = in_use - slots / 2;
          ++report_.overflow_drops;
          std::fprintf(stderr,
                       "sylva: scheduler: %zu of %zu scan slots in use: dropping the oldest %llu "
                       "queued scans so that ingest loses nothing\n",
                       in_use, slots, static_cast<unsigned long long>(drop_scans_left_));
        }
        const std::size_t tail = (pending_head_ + pending_count_) % pending_.size();
        pending_[tail] = e.slot;
        pending_origin_[e.slot] = origin_of(e);
        ++pending_count_;
        report_.pending_scans_high_water =
            std::max(report_.pending_scans_high_water, pending_count_);
        release_scans(false);
        break;
      }
      case Event::Kind::kOdometry: {
        mission_.accumulate_odometry(e.pose);
        forward(e);  // in order with the payloads, as `sylva process` calls them
        latest_odometry_ns_ =
            have_odometry_ ? std::max(latest_odometry_ns_, e.pose.stamp_ns) : e.pose.stamp_ns;
        have_odometry_ = true;
        release_scans(false);
        break;
      }
      case Event::Kind::kGraph:
        forward(e);
        break;
      case Event::Kind::kPayload:
      case Event::Kind::kEnd:
        break;
    }
  }
  // The end: the scans still held, then the last partial payload (it carries data too).
  const StampNs end_ns = clock_->now_ns();
  release_scans(true);
  hand_over_payload(options_.lockstep ? clock_->now_ns() : end_ns, true);
  report_.accumulator_allocations = alloc_guard::this_thread_steady_state_allocations();
  alloc_guard::leave_steady_state();
  Event end;
  end.kind = Event::Kind::kEnd;
  end.ingest_ns = end_ns;
  forward(end);
  accumulator_done_.store(true, std::memory_order_release);
}

// ---------------------------------------------------------------------------------------------
// Mission thread.

void Runtime::apply_degradation() {
  MissionDegradation d;
  d.defer_reconstructions = ladder_->defer_reconstructions();
  d.fewer_rht_iterations = ladder_->fewer_rht_iterations();
  d.skip_canopy_hulls = ladder_->skip_canopy_hulls();
  d.reconstruction_budget_s =
      options_.lockstep ? 0.0 : config_.runtime.scheduler.reconstruction_budget_s;
  d.follow_rigid_moves = !options_.lockstep && config_.runtime.scheduler.follow_rigid_moves;
  d.yield_while_nonzero = options_.lockstep ? nullptr : &payloads_queued_;
  mission_.set_degradation(d);
}

void Runtime::observe_payloads(StampNs origin_ns) {
  const auto& timings = mission_.timings();
  const SchedulerConfig& scheduler = config_.runtime.scheduler;
  while (timings_seen_ < timings.size()) {
    const PayloadTiming& t = timings[timings_seen_++];
    ++report_.payloads;
    segmentation_ms_.record(t.segmentation_ms);
    tree_manager_ms_.record(t.tree_manager_ms);
    terrain_ms_.record(t.terrain_ms);
    reconstruction_ms_.record(t.reconstruction_ms);
    // The payload's clusters reached the tree database after segmentation and the Tree Manager;
    // terrain and reconstructions come after. The call began at `now - all stages`.
    const double stages_ms =
        t.segmentation_ms + t.tree_manager_ms + t.terrain_ms + t.reconstruction_ms;
    double latency_ms =
        ms_between(origin_ns, clock_->now_ns()) - stages_ms + t.segmentation_ms + t.tree_manager_ms;
    latency_ms = std::max(latency_ms, t.segmentation_ms + t.tree_manager_ms);
    // Fault injection (tests and benchmarks only): the slowed stage's delay counts in the payload.
    const std::uint64_t index = report_.payloads - 1;
    const bool in_fault_window =
        scheduler.fault_delay_ms > 0.0 && index >= scheduler.fault_first_payload &&
        (scheduler.fault_payload_count == 0 ||
         index < std::uint64_t{scheduler.fault_first_payload} + scheduler.fault_payload_count);
    double fault_ms = 0.0;
    if (in_fault_window && scheduler.fault_stage == FaultStage::kPayload) {
      fault_ms = scheduler.fault_delay_ms;
    } else if (in_fault_window && scheduler.fault_stage == FaultStage::kReconstruction) {
      fault_ms = scheduler.fault_delay_ms * t.reconstructions;
    }
    if (fault_ms > 0.0) {
      clock_->sleep_until_ns(clock_->now_ns() + from_seconds(fault_ms / 1e3));
      latency_ms += fault_ms;
    }
    payload_latency_ms_.record(latency_ms);
    const rt::LadderChange change = ladder_->observe(latency_ms / 1e3);
    if (change.changed()) {
      std::fprintf(stderr, "sylva: scheduler: payload %llu took %.3f s of %.1f s: %s -> %s\n",
                   static_cast<unsigned long long>(report_.payloads), latency_ms / 1e3,
                   scheduler.payload_deadline_s, rt::to_string(change.from),
                   rt::to_string(change.to));
      if (report_.ladder_events.size() < kMaxLadderEvents) {
        report_.ladder_events.push_back(
            {report_.payloads, change.from, change.to, latency_ms / 1e3});
      }
      apply_degradation();
    }
    if (change.deadline_missed) {
      std::fprintf(stderr, "sylva: scheduler: payload %llu missed its deadline (%.3f s > %.1f s)\n",
                   static_cast<unsigned long long>(report_.payloads), latency_ms / 1e3,
                   scheduler.payload_deadline_s);
    }
    // The last step: when a payload waits behind this one, the oldest queued one is dropped
    // (one handed over, not one still being assembled, which may yet come to nothing).
    if (ladder_->drop_oldest_payload() && !drop_next_payload_ &&
        payloads_in_ring_.load(std::memory_order_relaxed) > 0) {
      drop_next_payload_ = true;
    }
    publish_status();
    call_payload_hook(&t, latency_ms / 1e3);
  }
}

void Runtime::call_payload_hook(const PayloadTiming* timing, double latency_s) {
  if (!payload_hook_) return;
  PayloadReport r;
  r.timing = timing;
  r.finished = timing == nullptr;
  r.payloads = report_.payloads;
  r.latency_s = latency_s;
  r.deadline_s = config_.runtime.scheduler.payload_deadline_s;
  r.level = ladder_->level();
  r.highest_level = ladder_->highest_level();
  r.deadline_misses = ladder_->deadline_misses();
  r.scans_dropped_ingest = scans_dropped_ingest_.load(std::memory_order_relaxed);
  r.scans_dropped_by_ladder = scans_dropped_by_ladder_.load(std::memory_order_relaxed);
  r.payloads_dropped = report_.payloads_dropped;
  report_.hook_allocations += alloc_guard::count_allocations([&] { payload_hook_(mission_, r); });
}

void Runtime::publish_status() {
  std::uint32_t reconstructed = 0;
  for (const TreeRecord& t : mission_.trees().trees()) {
    if (t.alive && t.id < mission_.results().size() && mission_.results()[t.id].reconstructed) {
      ++reconstructed;
    }
  }
  status_payloads_.store(report_.payloads, std::memory_order_relaxed);
  status_deadline_misses_.store(ladder_->deadline_misses(), std::memory_order_relaxed);
  status_trees_reconstructed_.store(reconstructed, std::memory_order_relaxed);
  status_level_.store(static_cast<std::uint8_t>(ladder_->level()), std::memory_order_relaxed);
}

RuntimeStatus Runtime::status() const noexcept {
  RuntimeStatus s;
  s.packets = status_packets_.load(std::memory_order_relaxed);
  s.payloads = status_payloads_.load(std::memory_order_relaxed);
  s.deadline_misses = status_deadline_misses_.load(std::memory_order_relaxed);
  s.trees_reconstructed = status_trees_reconstructed_.load(std::memory_order_relaxed);
  s.level = static_cast<rt::DegradeLevel>(status_level_.load(std::memory_order_relaxed));
  return s;
}

bool Runtime::reconstruct_when_idle() {
  const StampNs t0 = clock_->now_ns();
  if (!mission_.reconstruct_next()) return false;
  idle_reconstruction_ms_.record(ms_between(t0, clock_->now_ns()));
  return true;
}

void Runtime::mission_main() {
  if (auto s = rt::apply_thread_config(config_.runtime.threads.payload_worker, "sylva-mission");
      !s) {
    mission_warning_ = s.error().message;
  }
  Rings& rings = *rings_;
  apply_degradation();  // the ladder at normal, and the reconstruction budget
  alloc_guard::enter_steady_state();
  const std::uint64_t helper_allocations_before = mission_.helper_allocations();  // resume()
  Event e;
  for (;;) {
    mission_heartbeat_.fetch_add(1, std::memory_order_relaxed);
    if (!rings.payloads.try_pop(e)) {
      // Idle: one ready tree per reconstruction lane at once (the budget's leftovers, realigned
      // trees), so that the next message waits for one reconstruction at most. Not in lockstep,
      // which must equal `sylva process` call for call.
      if (!options_.lockstep && payloads_queued_.load(std::memory_order_relaxed) == 0 &&
          reconstruct_when_idle()) {
        continue;
      }
      idle_pause();
      continue;
    }
    if (e.kind == Event::Kind::kEnd) break;
    switch (e.kind) {
      case Event::Kind::kOdometry: {
        const StampNs origin_ns = origin_of(e);
        const std::size_t before = mission_.timings().size();
        mission_.add_pose_odometry(e.pose);  // may process a payload held for want of a pose
        if (mission_.timings().size() != before) observe_payloads(origin_ns);
        break;
      }
      case Event::Kind::kGraph: {
        GraphSlot& g = graph_slots_[e.slot];
        const StampNs t0 = clock_->now_ns();
        mission_.add_pose_graph(g.graph_version, g.keyframes.span());
        pose_graph_ms_.record(ms_between(t0, clock_->now_ns()));
        (void)rings.free_graphs.try_push(e.slot);
        break;
      }
      case Event::Kind::kPayload: {
        payloads_in_ring_.fetch_sub(1, std::memory_order_relaxed);
        payloads_queued_.fetch_sub(1, std::memory_order_relaxed);
        // The mission's end, as Mission::finish() would: the last partial payload at full
        // quality, never dropped.
        if (e.last_payload) mission_.set_degradation({});
        if (drop_next_payload_ && !e.last_payload) {  // the ladder's last step: the oldest goes
          drop_next_payload_ = false;
          ++report_.payloads_dropped;
          std::fprintf(stderr, "sylva: scheduler: dropped the oldest queued payload (%zu points)\n",
                       payload_slots_[e.slot].points.size());
        } else {
          // Latency runs from the completing scan's arrival (lockstep: from the hand-over, as
          // queueing behind back-pressure is not real time), the assembly included.
          const StampNs origin_ns =
              options_.lockstep
                  ? clock_->now_ns() - static_cast<StampNs>(payload_assembly_ms_[e.slot] * 1e6)
                  : e.ingest_ns;  // the completing scan's arrival
          const std::size_t before = mission_.timings().size();
          mission_.add_completed_payload(payload_slots_[e.slot]);
          if (mission_.timings().size() != before) observe_payloads(origin_ns);
        }
        (void)rings.free_payloads.try_push(e.slot);  // never full: at most queue-depth indices
        break;
      }
      case Event::Kind::kScan:
      case Event::Kind::kEnd:
        break;
    }
  }
  const StampNs end_ns = e.ingest_ns;  // when the accumulator took ingest's end marker
  report_.pipeline_allocations =
      alloc_guard::this_thread_steady_state_allocations() - report_.hook_allocations;
  report_.embree_allocations = alloc_guard::this_thread_library_allocations();
  report_.helper_allocations = mission_.helper_allocations() - helper_allocations_before;
  alloc_guard::leave_steady_state();
  // Mission end: the final reconstructions, with everything the ladder deferred (the last
  // partial payload came as the last kPayload). Back to full quality for them.
  mission_.set_degradation({});
  const std::uint64_t hook_before_finish = report_.hook_allocations;
  report_.finish_allocations = alloc_guard::count_allocations([&] {
    mission_.finish();
    observe_payloads(end_ns);
  });
  report_.finish_allocations -= report_.hook_allocations - hook_before_finish;
  report_.final_reconstruction_s = to_seconds(clock_->now_ns() - end_ns);
  report_.deadline_misses = ladder_->deadline_misses();
  report_.steps_up = ladder_->steps_up();
  report_.steps_down = ladder_->steps_down();
  report_.highest_level = ladder_->highest_level();
  report_.ingest_batch = ingest_batch_ms_.summary();
  report_.accumulator = accumulator_ms_.summary();
  report_.pose_graph = pose_graph_ms_.summary();
  report_.payload_assembly = assembly_ms_.summary();
  report_.segmentation = segmentation_ms_.summary();
  report_.tree_manager = tree_manager_ms_.summary();
  report_.terrain = terrain_ms_.summary();
  report_.reconstruction = reconstruction_ms_.summary();
  report_.idle_reconstruction = idle_reconstruction_ms_.summary();
  report_.payload_latency = payload_latency_ms_.summary();
  publish_status();                 // with finish()'s reconstructions
  call_payload_hook(nullptr, 0.0);  // the final state, with finish()'s reconstructions
  finished_.store(true, std::memory_order_release);
}

}  // namespace sylva
