// Mission (see mission.hpp).
#include "rt/pipeline/mission.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

#include "core/algo/circle_fitters.hpp"
#include "core/base/buffer_bytes.hpp"
#include "core/geometry/pose_math.hpp"
#include "rt/pipeline/store_replay.hpp"

namespace sylva {
namespace {

double elapsed_ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

std::string fmt(double v, int digits = 4) {
  if (!std::isfinite(v)) return "";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
}

// Writes `text` to `path` atomically: a temporary file beside it, then a rename.
Status write_atomically(const std::string& path, const std::string& text) {
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return fail(ErrorCode::kIo, temporary + ": cannot open for writing");
    out << text;
    out.flush();
    if (!out) return fail(ErrorCode::kIo, temporary + ": write failed (disk full?)");
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) return fail(ErrorCode::kIo, path + ": rename failed: " + ec.message());
  return {};
}

}  // namespace

/// The voxel filter as the accumulator's streaming sink. Its buffer holds distinct voxels (each
/// scan is folded as it arrives), so a payload of any length fits as long as its voxels do; the
/// points that find no room are counted.
class Mission::VoxelSink final : public PointSink {
 public:
  Status configure(std::size_t capacity, double voxel_m) {
    return filter_.configure(capacity, voxel_m);
  }
  std::size_t add(std::span<const Point3f> points) override {
    const std::uint64_t before = filter_.stats().dropped_capacity;
    filter_.add(points);
    return static_cast<std::size_t>(filter_.stats().dropped_capacity - before);
  }
  void finish(FixedVector<Point3f>& out) override {
    auto stats = filter_.finish(out);
    if (stats) {
      dropped_ += stats->dropped_out_of_range + stats->dropped_capacity;
      thinned_ += stats->thinned_voxels;
    }
  }
  /// Points that found no room in the buffer or fell outside its key range.
  [[nodiscard]] std::uint64_t dropped() const { return dropped_; }
  /// Voxels beyond payload.max_points, thinned evenly at the end of their payload.
  [[nodiscard]] std::uint64_t thinned() const { return thinned_; }
  [[nodiscard]] std::uint64_t buffer_bytes() const { return filter_.buffer_bytes(); }

 private:
  VoxelFilter filter_;
  std::uint64_t dropped_ = 0;
  std::uint64_t thinned_ = 0;
};

std::vector<Mission::BufferSize> Mission::buffer_sizes() const {
  const MethodConfig& m = config_.method;
  std::vector<BufferSize> sizes;
  const auto add = [&](std::string name, std::uint64_t bytes) {
    sizes.push_back({std::move(name), bytes});
  };
  const std::string payload = std::to_string(m.payload.max_points);
  if (voxel_sink_)
    add("voxel filter (payload.max_points = " + payload +
            " x payload.voxel_buffer_ratio = " + fmt(m.payload.voxel_buffer_ratio, 2) + ")",
        voxel_sink_->buffer_bytes());
  add(accumulator_.has_own_payload_buffer()
          ? "payload accumulator (payload.max_points = " + payload + ")"
          : std::string(
                "payload accumulator (no payload buffer: payloads go into the payload slots)"),
      accumulator_.buffer_bytes());
  // Whether the plane map exists, from its capacity even under a resident-memory probe (the list
  // must keep its items whatever is resident: Runtime::buffer_use() matches them to the budget).
  bool registration = false;
  {
    const ScopedStorageProbe capacity(nullptr);
    registration = accumulator_.registration_buffer_bytes() > 0;
  }
  if (registration)
    add("scan registration's plane map (registration.map_max_voxels = " +
            std::to_string(m.payload.registration.map_max_voxels) + ")",
        accumulator_.registration_buffer_bytes());
  add("payload segmenter (payload.max_points = " + payload + ", segmentation.max_band_points = " +
          std::to_string(m.segmentation.max_band_points) + ")",
      segmenter_.buffer_bytes());
  add("tree database (tree_manager.max_cluster_points = " +
          std::to_string(m.tree_manager.max_cluster_points) +
          ", max_clusters = " + std::to_string(m.tree_manager.max_clusters) + ")",
      tree_manager_.buffer_bytes());
  add("global terrain (global_terrain.max_cells = " + std::to_string(m.global_terrain.max_cells) +
          ", max_local_terrains = " + std::to_string(m.global_terrain.max_local_terrains) + ")",
      terrain_.buffer_bytes());
  std::uint64_t lane_bytes = 0;
  for (const ReconstructionLane& lane : lanes_) {
    lane_bytes += sylva::buffer_bytes_of(lane.points, lane.spans);
  }
  add("reconstruction: one tree's points per lane (" + std::to_string(lanes_.size()) +
          " x reconstruction.max_tree_points = " +
          std::to_string(m.reconstruction.max_tree_points) + ") and the stem curves",
      lane_bytes + sylva::buffer_bytes_of(results_, ready_trees_, ready_ok_, fitted_stems_) +
          curves_.buffer_bytes());
  add("pose view (memory.max_pose_samples = " +
          std::to_string(config_.runtime.memory.max_pose_samples) + ")",
      sylva::buffer_bytes_of(odometry_, keyframes_, corrections_, view_) + poses_.buffer_bytes());
  return sizes;
}

std::uint64_t Mission::helper_allocations() const noexcept {
  return segmentation_pool_ ? segmentation_pool_->helper_allocations() : 0;
}

Mission::Mission() = default;
Mission::~Mission() = default;

Status Mission::configure(const SylvaConfig& config, const MissionOptions& options) {
  config_ = config;
  options_ = options;
  const MethodConfig& m = config.method;
  const std::size_t payload_points = m.payload.max_points;
  voxel_sink_ = std::make_unique<VoxelSink>();
  const auto voxel_entries = static_cast<std::size_t>(
      std::ceil(static_cast<double>(payload_points) * m.payload.voxel_buffer_ratio));
  if (auto s = voxel_sink_->configure(voxel_entries, m.payload.voxel_size_m); !s) return s;
  if (auto s = accumulator_.configure(
          m.payload, config.runtime.memory.max_points_per_scan, payload_points, 20'000,
          options.payloads_into_slots ? PayloadAccumulator::PayloadBuffer::kCallerSupplied
                                      : PayloadAccumulator::PayloadBuffer::kOwn);
      !s) {
    return s;
  }
  const std::size_t lanes = config.runtime.scheduler.segmentation_threads;
  segmentation_pool_.reset();
  const double payload_extent_m = options.uncropped_payloads ? 0.0 : m.payload.range_crop_m;
  if (auto s = segmenter_.configure(m, payload_points, lanes, payload_extent_m); !s) return s;
  segmentation_pool_ = std::make_unique<rt::TaskPool>(lanes);
  TreeManagerCapacity capacity;
  capacity.max_trees = m.tree_manager.max_trees;
  capacity.max_clusters = m.tree_manager.max_clusters;
  capacity.max_cluster_points = m.tree_manager.max_cluster_points;
  if (auto s = tree_manager_.configure(m.tree_manager, m.reconstruction, m.payload.range_crop_m,
                                       capacity);
      !s) {
    return s;
  }
  // A static scan's cloth is sized for its whole extent: nothing is reserved for it then.
  const std::size_t local_nodes = options.uncropped_payloads ? 0 : segmenter_.max_cloth_nodes();
  if (auto s = terrain_.configure(m.global_terrain, 512LL << 20, local_nodes); !s) return s;
  StemCapacity stem_capacity;
  RhtConfig fewer = m.rht;  // the runtime's degradations (MissionDegradation)
  fewer.iterations = config.runtime.scheduler.degraded_rht_iterations;
  ReconstructionConfig no_canopy = m.reconstruction;
  no_canopy.canopy_min_height_m = std::numeric_limits<double>::infinity();
  lanes_.clear();
  lanes_.resize(segmentation_pool_->lanes());
  for (ReconstructionLane& lane : lanes_) {
    lane.fitter =
        make_circle_fitter(m.reconstruction.fitter, m.rht, stem_capacity.max_slice_points);
    lane.reconstructor =
        std::make_unique<StemReconstructor>(m.reconstruction, m.segmentation, stem_capacity);
    lane.degraded_fitter =
        make_circle_fitter(m.reconstruction.fitter, fewer, stem_capacity.max_slice_points);
    lane.no_canopy_reconstructor =
        std::make_unique<StemReconstructor>(no_canopy, m.segmentation, stem_capacity);
    lane.points.allocate(m.reconstruction.max_tree_points);
    lane.spans.allocate(stem_capacity.max_clusters + 1);  // one more still fails as too many
  }
  degradation_ = {};
  ready_trees_.allocate(m.tree_manager.max_trees);
  ready_ok_.allocate(m.tree_manager.max_trees);
  fitted_stems_.allocate(m.tree_manager.max_trees);
  curves_.configure(stem_capacity.max_slices, m.reconstruction.reserved_curve_trees,
                    m.tree_manager.max_trees);
  const std::size_t pose_samples = config.runtime.memory.max_pose_samples;
  const std::size_t keyframes = config.runtime.memory.max_keyframes;
  odometry_.clear();
  odometry_.reserve(pose_samples);
  keyframes_.clear();
  keyframes_.reserve(keyframes);
  corrections_.clear();
  corrections_.reserve(keyframes);
  view_.clear();
  view_.reserve(pose_samples + keyframes);
  held_.clear();
  results_.clear();
  results_.reserve(m.tree_manager.max_trees);
  timings_.clear();
  timings_.reserve(TreeManagerCapacity{}.max_payloads);
  warnings_.clear();
  capacity_warned_ = false;
  tree_points_warned_ = false;
  counters_ = {};
  accumulation_ = {};
  reconstruction_backlog_ = false;
  graph_version_ = 0;
  poses_ = PoseGraphView{};
  poses_.reserve(pose_samples + keyframes);
  resume_after_ns_ = std::numeric_limits<StampNs>::min();
  correction_pending_ = false;
  return {};
}

void Mission::warn(std::string message) {
  std::fprintf(stderr, "sylva: warning: %s\n", message.c_str());
  warnings_.push_back(std::move(message));
}

void Mission::rebuild_pose_view() {
  // The map pose at a stamp is the SLAM correction T_map_odom there applied to the odometry. The
  // correction varies slowly, so it is interpolated between the keyframes (1 m apart); the poses
  // themselves are not: in a turn the sensor yaws tens of degrees between two keyframes, and a
  // pose interpolated from them alone was off by degrees, which moved a whole payload's stems by
  // a metre at 20 m. After the last keyframe its correction holds. Without odometry (a resumed
  // mission before it ties, registered payloads) the keyframes are the view.
  correction_ = Eigen::Isometry3d::Identity();
  corrections_.clear();  // T_map_odom at each keyframe with odometry there
  for (const StampedPose& k : keyframes_) {
    if (const auto odom_at_kf = PoseGraphView::pose_in(odometry_, k.stamp_ns, 1'000'000'000)) {
      corrections_.push_back(
          {k.stamp_ns, from_isometry(to_isometry(k.pose) * to_isometry(*odom_at_kf).inverse())});
    }
  }
  view_.clear();
  if (corrections_.empty()) {
    view_.assign(keyframes_.begin(), keyframes_.end());
    const StampNs after =
        view_.empty() ? std::numeric_limits<StampNs>::min() : view_.back().stamp_ns;
    for (const StampedPose& o : odometry_) {
      if (o.stamp_ns > after) view_.push_back(o);
    }
    poses_.update(graph_version_, view_);
    return;
  }
  correction_ = to_isometry(corrections_.back().pose);
  // Keyframes older than the odometry (restored ones) stay as they are.
  for (const StampedPose& k : keyframes_) {
    if (k.stamp_ns < odometry_.front().stamp_ns) view_.push_back(k);
  }
  for (const StampedPose& o : odometry_) {
    const auto c =
        PoseGraphView::pose_in(corrections_, o.stamp_ns, std::numeric_limits<StampNs>::max());
    view_.push_back({o.stamp_ns, from_isometry(to_isometry(*c) * to_isometry(o.pose))});
  }
  poses_.update(graph_version_, view_);
}

void Mission::add_odometry(const StampedPose& pose) {
  accumulate_odometry(pose);
  add_pose_odometry(pose);
}

void Mission::accumulate_odometry(const StampedPose& pose) { accumulator_.add_odometry(pose); }

void Mission::add_pose_odometry(const StampedPose& pose) {
  ++counters_.odometry;
  // The pose view keeps odometry at up to 20 Hz (enough for payload and cluster stamps).
  if (!odometry_.empty() && pose.stamp_ns - odometry_.back().stamp_ns < 50'000'000) return;
  if (!odometry_.empty() && pose.stamp_ns <= odometry_.back().stamp_ns) return;
  odometry_.push_back(pose);
  if (correction_pending_) {
    // A resumed mission: odometry before the restored poses' end is kept for the tie only; once
    // it reaches their end, the frames are tied.
    if (pose.stamp_ns < keyframes_.back().stamp_ns) return;
    correction_pending_ = false;
    rebuild_pose_view();
    if (!held_.empty()) retry_held_payloads(false);
    return;
  }
  // After the last keyframe the view is odometry corrected by that keyframe's correction: append
  // the new sample instead of rebuilding the whole view (which would be quadratic in the mission).
  poses_.append(
      keyframes_.empty()
          ? pose
          : StampedPose{pose.stamp_ns, from_isometry(correction_ * to_isometry(pose.pose))});
  if (!held_.empty()) retry_held_payloads(false);
}

void Mission::add_pose_graph(std::uint64_t version, std::span<const StampedPose> keyframes) {
  ++counters_.pose_graph_updates;
  if (!options_.use_pose_graph) return;
  if (version <= graph_version_ && graph_version_ != 0) return;
  graph_version_ = version;
  keyframes_.assign(keyframes.begin(), keyframes.end());
  std::sort(keyframes_.begin(), keyframes_.end(),
            [](const StampedPose& a, const StampedPose& b) { return a.stamp_ns < b.stamp_ns; });
  rebuild_pose_view();
  if (!options_.realign_on_pose_graph) return;
  realign();
  if (auto s = terrain_.rebuild(poses_); !s) warn("global terrain: " + s.error().describe());
  reconstruction_backlog_ = true;
}

void Mission::realign() {
  tree_manager_.realign(poses_, degradation_.follow_rigid_moves);
  for (const TreeManager::RigidMove& m : tree_manager_.rigid_moves()) {
    if (m.tree_id >= results_.size() || !results_[m.tree_id].reconstructed) {
      // Its last attempt failed: nothing to move, and the new poses (and terrain) deserve the
      // retry a realignment gives.
      tree_manager_.mark_for_reconstruction(m.tree_id);
      continue;
    }
    TreeResult& r = results_[m.tree_id];
    r.traits.x_m += m.shift_m.x_m;
    r.traits.y_m += m.shift_m.y_m;
    r.traits.terrain_z_m += m.shift_m.z_m;
    r.curve = curves_.translate(m.tree_id, r.curve.size(), m.shift_m.x_m, m.shift_m.y_m);
    ++counters_.rigid_follows;
  }
}

void Mission::add_scan(const ScanHeader& header, std::span<const LidarPoint> points) {
  const bool complete = accumulate_scan(header, points);
  merge_accumulation_counters(accumulation_);
  if (complete) complete_payload();
}

bool Mission::accumulate_scan(const ScanHeader& header, std::span<const LidarPoint> points) {
  ++accumulation_.scans;
  if (header.stamp_ns <= resume_after_ns_) {
    ++accumulation_.scans_skipped_resumed;
    return false;
  }
  accumulator_.add_scan(header, points, *voxel_sink_);
  return accumulator_.payload_complete();
}

void Mission::merge_accumulation_counters(const AccumulationCounters& c) {
  counters_.scans = c.scans;
  counters_.scans_skipped_resumed = c.scans_skipped_resumed;
  counters_.voxel_dropped = c.voxel_dropped;
  counters_.voxels_thinned = c.voxels_thinned;
}

void Mission::complete_payload() {
  auto payload = accumulator_.finish(*voxel_sink_);
  accumulation_.voxel_dropped = voxel_sink_->dropped();
  accumulation_.voxels_thinned = voxel_sink_->thinned();
  merge_accumulation_counters(accumulation_);
  if (!payload) return;
  dispatch_payload(payload->stamp_ns, payload->odom_pose, payload->points, payload->path,
                   payload->last_stamp_ns);
}

bool Mission::take_payload(CompletedPayload& out) {
  // Into the slot itself when it has the accumulator's capacity (allocate_payload()): the payload
  // is not copied, and the accumulator's own buffer stays untouched, not resident.
  // Without a buffer of its own (payloads_into_slots) the accumulator writes into any slot; its
  // capacity bounds the points, as payload.max_points does.
  const bool direct = out.points.capacity() == accumulator_.payload_capacity() ||
                      !accumulator_.has_own_payload_buffer();
  auto payload =
      direct ? accumulator_.finish(*voxel_sink_, out.points) : accumulator_.finish(*voxel_sink_);
  accumulation_.voxel_dropped = voxel_sink_->dropped();
  accumulation_.voxels_thinned = voxel_sink_->thinned();
  out.counters = accumulation_;
  if (!payload) return false;
  out.stamp_ns = payload->stamp_ns;
  out.last_scan_ns = payload->last_stamp_ns;
  out.odom_pose = payload->odom_pose;
  out.path.clear();
  for (const Point3f& p : payload->path) (void)out.path.try_push_back(p);  // same capacity
  if (!direct) {  // a slot not from allocate_payload(): copied, as much as fits
    out.points.clear();
    for (const Point3f& p : payload->points) {
      if (!out.points.try_push_back(p)) break;
    }
  }
  return true;
}

void Mission::allocate_payload(CompletedPayload& out) const {
  out.points.allocate(accumulator_.payload_capacity());
  out.path.allocate(accumulator_.path_capacity());
}

void Mission::add_completed_payload(const CompletedPayload& payload) {
  merge_accumulation_counters(payload.counters);
  dispatch_payload(payload.stamp_ns, payload.odom_pose, payload.points.span(), payload.path.span(),
                   payload.last_scan_ns);
}

void Mission::dispatch_payload(StampNs stamp_ns, const Pose& odom_pose,
                               std::span<const Point3f> points, std::span<const Point3f> path,
                               StampNs last_scan_ns) {
  // The payload is kept in its own sensor frame; its map pose comes from the pose graph. With
  // nothing held before it and its pose known, it is processed from its buffer at once (what
  // retry_held_payloads would do with the copy), saving the copy and its allocation.
  if (held_.empty()) {
    if (const auto pose = poses_.pose_at(stamp_ns)) {
      process_payload(stamp_ns, *pose, points, path, last_scan_ns);
      return;
    }
  }
  HeldPayload held;
  held.stamp_ns = stamp_ns;
  held.odom_pose = odom_pose;
  held.points.assign(points.begin(), points.end());
  held.path.assign(path.begin(), path.end());
  held.last_scan_ns = last_scan_ns;
  held_.push_back(std::move(held));
  retry_held_payloads(false);
}

void Mission::retry_held_payloads(bool final_attempt) {
  const StampNs hold_ns = from_seconds(config_.drivers.poses.hold_payload_without_pose_s);
  const StampNs newest = odometry_.empty() ? 0 : odometry_.back().stamp_ns;
  while (!held_.empty()) {
    HeldPayload& h = held_.front();
    const auto pose = poses_.pose_at(h.stamp_ns);
    if (pose) {
      HeldPayload payload = std::move(h);
      held_.erase(held_.begin());
      process_payload(payload.stamp_ns, *pose, payload.points, payload.path, payload.last_scan_ns);
      continue;
    }
    if (final_attempt || newest - h.stamp_ns > hold_ns) {
      ++counters_.payloads_skipped_no_pose;
      warn("payload " + std::to_string(h.stamp_ns) + " skipped: no pose after holding it " +
           fmt(config_.drivers.poses.hold_payload_without_pose_s, 1) + " s");
      held_.erase(held_.begin());
      continue;
    }
    break;
  }
}

void Mission::add_registered_payload(StampNs stamp_ns, const Pose& map_from_sensor,
                                     std::span<const Point3f> points,
                                     std::span<const Point3f> path) {
  if (poses_.pose_at(stamp_ns) == std::nullopt) {
    poses_.append({stamp_ns, map_from_sensor});
  }
  process_payload(stamp_ns, map_from_sensor, points, path, stamp_ns);
}

void Mission::process_payload(StampNs stamp_ns, const Pose& map_from_sensor,
                              std::span<const Point3f> points, std::span<const Point3f> path,
                              StampNs last_scan_ns) {
  ++counters_.payloads;
  PayloadTiming timing;
  timing.stamp_ns = stamp_ns;
  timing.points = points.size();
  auto t0 = std::chrono::steady_clock::now();
  auto segmented = segmenter_.process(points, map_from_sensor, {}, segmentation_pool_.get());
  timing.segmentation_ms = elapsed_ms(t0);
  if (!segmented) {
    ++counters_.payload_errors;
    warn("payload " + std::to_string(stamp_ns) + ": " + segmented.error().describe());
    timings_.push_back(timing);
    return;
  }
  timing.csf_stopped_early = segmented->csf_stopped_early;
  for (const std::uint64_t k : segmented->band_points) {
    timing.largest_band_points = std::max(timing.largest_band_points, k);
  }
  timing.cluster_points = segmenter_.cluster_points().size();
  if (segmented->thinned_band_points > 0) {
    counters_.band_points_thinned += segmented->thinned_band_points;
    warn("payload " + std::to_string(stamp_ns) + ": a height band held " +
         std::to_string(timing.largest_band_points) + " points, more than segmentation." +
         "max_band_points = " + std::to_string(config_.method.segmentation.max_band_points) + "; " +
         std::to_string(segmented->thinned_band_points) +
         " band points were left out (the band thinned evenly); raise the capacity");
  }
  t0 = std::chrono::steady_clock::now();
  if (auto s = tree_manager_.add_payload(stamp_ns, path); !s) {
    ++counters_.payload_errors;
    warn("payload " + std::to_string(stamp_ns) + ": " + s.error().describe());
    timings_.push_back(timing);
    return;
  }
  const auto cluster_points = segmenter_.cluster_points();
  for (const SegmentedCluster& c : segmenter_.clusters()) {
    ClusterInput input;
    input.payload_stamp_ns = stamp_ns;
    input.points_sensor = cluster_points.subspan(c.first_point, c.point_count);
    input.axis_point_sensor = c.axis_point_sensor;
    input.radius_m = c.radius_m;
    input.fitness = c.fitness;
    if (auto r = tree_manager_.add_cluster(input, poses_); r) {
      ++counters_.clusters;
    } else {
      ++counters_.clusters_rejected;
      // Once per mission: a full database rejects every later cluster the same way.
      if (r.error().code == ErrorCode::kCapacity && !capacity_warned_) {
        capacity_warned_ = true;
        warn("payload " + std::to_string(stamp_ns) + ": " + r.error().describe() +
             "; later clusters are rejected and counted (clusters_rejected)");
      }
    }
  }
  timing.clusters = segmenter_.clusters().size();
  timing.tree_manager_ms = elapsed_ms(t0);
  t0 = std::chrono::steady_clock::now();
  if (auto s = terrain_.add_local(stamp_ns, segmenter_.local_terrain(), poses_); !s) {
    warn("payload " + std::to_string(stamp_ns) + ": global terrain: " + s.error().describe());
  }
  timing.terrain_ms = elapsed_ms(t0);
  if (payload_observer_) {
    payload_observer_({stamp_ns, map_from_sensor, path, segmenter_.clusters(), cluster_points,
                       &segmenter_.local_terrain(), last_scan_ns});
  }
  t0 = std::chrono::steady_clock::now();
  if (!degradation_.defer_reconstructions) {
    timing.reconstructions = reconstruct_ready(false);
    (void)merge_coinciding_stems();
  }
  timing.reconstruction_ms = elapsed_ms(t0);
  reconstruction_backlog_ = true;
  timings_.push_back(timing);
}

std::uint32_t Mission::reconstruct_ready(bool all) {
  if (results_.size() < tree_manager_.trees().size()) results_.resize(tree_manager_.trees().size());
  const double budget_s = degradation_.reconstruction_budget_s;
  if (lanes_.size() > 1) {
    return reconstruct_ready_in_parallel(all, ready_trees_.capacity(), budget_s).done;
  }
  std::uint32_t done = 0, attempted = 0;
  begin_pass(budget_s);
  for (const TreeRecord& t : tree_manager_.trees()) {
    if (!t.alive) continue;
    if (t.reconstructed) continue;
    if (!all && !tree_manager_.needs_reconstruction(t.id, poses_)) continue;
    // The budget: the trees left keep reconstructed = false and are taken up by the next call
    // (or while idle). A payload waiting behind the pass cuts it short as well.
    if (pass_.should_stop(attempted)) break;
    ++attempted;
    if (reconstruct_tree(t.id)) ++done;
  }
  count_pass_cut();
  return done;
}

void Mission::begin_pass(double budget_s) noexcept {
  pass_.start = std::chrono::steady_clock::now();
  pass_.budget_s = budget_s;
  pass_.yield_while_nonzero = degradation_.yield_while_nonzero;
  pass_.stopped.store(false, std::memory_order_relaxed);
  pass_.yielded.store(false, std::memory_order_relaxed);
}

void Mission::count_pass_cut() noexcept {
  if (!pass_.stopped.load(std::memory_order_relaxed)) return;
  ++counters_.reconstruction_budget_cuts;
  if (pass_.yielded.load(std::memory_order_relaxed)) ++counters_.reconstruction_yields;
}

bool Mission::ParallelPass::should_stop(std::size_t task) noexcept {
  if (task == 0 || !(budget_s > 0.0)) return false;  // the first tree always, as one lane does
  if (stopped.load(std::memory_order_relaxed)) return true;
  const bool yield =
      yield_while_nonzero != nullptr && yield_while_nonzero->load(std::memory_order_relaxed) > 0;
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!yield && elapsed_s < budget_s) return false;
  // Relaxed: the flags are read by the lanes as hints and by the mission thread after run()
  // returned (its synchronisation orders them).
  if (yield) yielded.store(true, std::memory_order_relaxed);
  stopped.store(true, std::memory_order_relaxed);
  return true;
}

Mission::PassCount Mission::reconstruct_ready_in_parallel(bool all, std::size_t max_trees,
                                                          double budget_s) {
  // The ready trees first (coverage uses the Tree Manager's scratch: this thread only), then
  // the trees over the lanes. Each tree's result depends only on its clusters, the poses and its
  // fitter seed, so the results equal the sequential pass's. With a reconstruction budget a lane
  // takes no further tree once the budget is spent or a payload waits (the trees left stay
  // unreconstructed for the next pass), as the sequential pass stops between trees.
  ready_trees_.clear();
  for (const TreeRecord& t : tree_manager_.trees()) {
    if (ready_trees_.size() >= max_trees) break;
    if (!t.alive || t.reconstructed) continue;
    if (!all && !tree_manager_.needs_reconstruction(t.id, poses_)) continue;
    if (!ready_trees_.try_push_back(t.id)) break;  // capacity max_trees: cannot be full
    results_[t.id].coverage_deg =
        tree_manager_.coverage(t.id, poses_).angle_rad * 180.0 / std::numbers::pi;
    curves_.reserve_slot(t.id);
  }
  if (ready_trees_.empty()) return {};
  ready_ok_.clear();
  (void)ready_ok_.try_resize(ready_trees_.size());
  begin_pass(budget_s);
  const auto task = [](void* context, std::size_t i, std::size_t lane) {
    auto* self = static_cast<Mission*>(context);
    if (self->pass_.should_stop(i)) {
      self->ready_ok_[i] = kNotAttempted;
      return;
    }
    self->ready_ok_[i] =
        self->reconstruct_on_lane(self->ready_trees_[i], self->lanes_[lane]) ? kSucceeded : kFailed;
  };
  segmentation_pool_->run(ready_trees_.size(), task, this);
  PassCount count;
  for (std::size_t i = 0; i < ready_trees_.size(); ++i) {
    if (ready_ok_[i] == kNotAttempted) continue;
    ++count.attempted;
    if (finish_reconstruction(ready_trees_[i], ready_ok_[i] == kSucceeded)) ++count.done;
  }
  count_pass_cut();
  collect_left_out_clusters();
  return count;
}

std::uint32_t Mission::reconstruct_next() {
  if (!reconstruction_backlog_ || degradation_.defer_reconstructions) return 0;
  if (results_.size() < tree_manager_.trees().size()) results_.resize(tree_manager_.trees().size());
  if (lanes_.size() > 1) {
    // One ready tree per lane at once, without a budget: the next message waits for one
    // reconstruction at most.
    const PassCount count = reconstruct_ready_in_parallel(false, lanes_.size(), 0.0);
    counters_.idle_reconstructions += count.attempted;
    if (count.attempted == 0) reconstruction_backlog_ = false;
    return count.attempted;
  }
  for (const TreeRecord& t : tree_manager_.trees()) {
    if (!t.alive || t.reconstructed) continue;
    if (!tree_manager_.needs_reconstruction(t.id, poses_)) continue;
    ++counters_.idle_reconstructions;
    reconstruct_tree(t.id);
    return 1;
  }
  reconstruction_backlog_ = false;
  return 0;
}

bool Mission::reconstruct_tree(std::uint32_t tree_id) {
  if (results_.size() <= tree_id) results_.resize(tree_id + 1);
  results_[tree_id].coverage_deg =
      tree_manager_.coverage(tree_id, poses_).angle_rad * 180.0 / std::numbers::pi;
  curves_.reserve_slot(tree_id);
  const bool ok = finish_reconstruction(tree_id, reconstruct_on_lane(tree_id, lanes_[0]));
  collect_left_out_clusters();
  return ok;
}

bool Mission::reconstruct_on_lane(std::uint32_t tree_id, ReconstructionLane& lane) {
  lane.points.clear();
  lane.spans.clear();
  tree_manager_.for_each_cluster(tree_id, [&](std::uint32_t cluster, StampNs, std::uint32_t count) {
    if (lane.spans.size() == lane.spans.capacity()) return;  // too many: fails as such below
    const std::size_t first = lane.points.size();
    if (lane.points.capacity() - first < count) {
      ++lane.clusters_left_out;
      lane.left_out_tree = tree_id;
      return;
    }
    const Point3d shift = config_.method.reconstruction.align_clusters_on_axis
                              ? tree_manager_.cluster_alignment_shift(cluster)
                              : Point3d{};
    if (!tree_manager_.append_cluster_points_map(cluster, poses_, lane.points, shift)) return;
    (void)lane.spans.try_push_back(
        std::span<const Point3f>(lane.points.data() + first, lane.points.size() - first));
  });
  CircleFitter& fitter = degradation_.fewer_rht_iterations ? *lane.degraded_fitter : *lane.fitter;
  StemReconstructor& reconstructor =
      degradation_.skip_canopy_hulls ? *lane.no_canopy_reconstructor : *lane.reconstructor;
  fitter.reseed(config_.method.rht.seed * 1'000'003ULL + tree_id);
  TerrainRef terrain{&terrain_.grid(), 0.0};
  const TreeRecord* record = tree_manager_.tree(tree_id);
  const Circle prior = record != nullptr ? Circle{record->position_map.x_m,
                                                  record->position_map.y_m, record->mean_radius_m}
                                         : Circle{};
  const bool ok =
      reconstructor.attempt(lane.spans.span(), terrain, fitter, prior) == StemFailure::kNone;
  TreeResult& result = results_[tree_id];
  result.reconstructed = ok;
  if (ok) {
    result.traits = reconstructor.traits();
    result.curve = curves_.store(tree_id, reconstructor.curve());
  }
  return ok;
}

bool Mission::finish_reconstruction(std::uint32_t tree_id, bool ok) {
  tree_manager_.mark_reconstructed(tree_id, poses_.version());
  if (!ok) {
    ++counters_.reconstruction_failures;
    return false;
  }
  ++counters_.reconstructions;
  return true;
}

void Mission::collect_left_out_clusters() {
  for (ReconstructionLane& lane : lanes_) {
    if (lane.clusters_left_out == 0) continue;
    counters_.clusters_left_out += lane.clusters_left_out;
    lane.clusters_left_out = 0;
    if (!tree_points_warned_) {
      tree_points_warned_ = true;
      warn("tree " + std::to_string(lane.left_out_tree) + ": its clusters hold more than " +
           "reconstruction.max_tree_points = " +
           std::to_string(config_.method.reconstruction.max_tree_points) +
           " points; the clusters beyond are left out of its reconstruction and counted "
           "(clusters_left_out)");
    }
  }
}

void Mission::finish() {
  merge_accumulation_counters(accumulation_);  // the runtime's accumulator thread has ended
  // The last partial payload carries data too: process it rather than lose it. (With
  // payloads_into_slots the runtime's accumulator thread has handed it over already.)
  if (accumulator_.stats().scans > 0 && accumulator_.has_own_payload_buffer()) complete_payload();
  retry_held_payloads(true);
  // A last merge pass: duplicates appear between pose-graph updates too (a cluster whose axis
  // point fell just outside its tree's reach).
  if (options_.realign_on_pose_graph) realign();
  reconstruct_ready(options_.reconstruct_all_at_end);
  // Stems that coincide once fitted, then their merged trees fitted again.
  for (int round = 0; round < kMaxFinalStemMergeRounds && merge_coinciding_stems() > 0; ++round) {
    reconstruct_ready(options_.reconstruct_all_at_end);
  }
}

std::uint32_t Mission::merge_coinciding_stems() {
  const std::span<const TreeRecord> trees = tree_manager_.trees();
  fitted_stems_.clear();
  for (std::size_t id = 0; id < trees.size() && id < results_.size(); ++id) {
    // Capacity max_trees: cannot be full.
    if (!fitted_stems_.try_push_back(fitted_stem(trees[id], results_[id]))) break;
  }
  const std::uint32_t merged = tree_manager_.merge_coinciding_stems(fitted_stems_.span());
  if (merged == 0) return 0;
  for (std::size_t id = 0; id < trees.size() && id < results_.size(); ++id) {
    if (!trees[id].alive) results_[id].reconstructed = false;
  }
  reconstruction_backlog_ = true;
  return merged;
}

Status Mission::resume(const store::StoreContents& contents, StampNs resume_after_ns) {
  if (counters_.scans != 0 || counters_.payloads != 0 || counters_.odometry != 0 ||
      counters_.payloads_restored != 0) {
    return fail(ErrorCode::kInvalidArgument,
                "resume: the mission has already started; resume a freshly configured one");
  }
  // The clusters, posed as the mission posed them when it processed each payload.
  auto associated = associate_stored_clusters(contents, tree_manager_);
  if (!associated) return fail(associated.error().code, "resume: " + associated.error().describe());
  counters_.clusters += associated->clusters;
  counters_.clusters_rejected += associated->rejected;
  counters_.payloads_restored += associated->payloads;
  // The poses: the stored graph, then the stored payload poses after its last keyframe (they are
  // the map-frame poses the mission used). Newer graph versions replace them as usual.
  keyframes_ = stored_keyframes(contents, options_.use_pose_graph);
  if (contents.pose_graph && options_.use_pose_graph) graph_version_ = contents.pose_graph->version;
  rebuild_pose_view();
  correction_pending_ = !keyframes_.empty();
  tree_manager_.realign(poses_);
  StampNs newest_payload = std::numeric_limits<StampNs>::min();
  for (const store::PayloadRecord& p : contents.payloads) {
    newest_payload = std::max(newest_payload, p.stamp_ns);
    auto local = stored_terrain(p.terrain);
    if (!local) continue;
    if (auto s = terrain_.add_local(p.stamp_ns, std::move(*local), poses_); !s) {
      warn("resume: payload " + std::to_string(p.stamp_ns) +
           ": global terrain: " + s.error().describe());
    }
  }
  resume_after_ns_ = std::max(resume_after_ns, newest_payload);
  (void)reconstruct_ready(false);
  return {};
}

TreeListing tree_listing(const TreeRecord& tree, const TreeResult* result,
                         const ReconstructionConfig& config, std::uint32_t mission_payloads) {
  // The caliper reads the measured DBH. The segmentation radius (the mean of the clusters'
  // two-circle cylinders, each at least segmentation.min_radius_m) is the estimate of a tree
  // without one; near the limit (below sapling_max_dbh_m) it must confirm a measured DBH too
  // (caliper_reads_cylinders): a sapling's merged breast-height slice reads wider than its
  // cylinders. A thicker measured stem is listed on its own.
  const bool measured = result != nullptr && result->reconstructed && result->traits.has_dbh;
  const double estimate_m = measured ? result->traits.dbh_m : 2.0 * tree.mean_radius_m;
  // Written so that a NaN estimate (a cluster radius that was not a number) is not listed.
  if (!(estimate_m >= config.min_listed_dbh_m)) return TreeListing::kBelowCaliper;
  // Near the caliper limit a measured DBH must be confirmed by the segmentation cylinders: a
  // sapling's merged breast-height slice reads wider than each payload's cylinder of it.
  if (measured && config.caliper_reads_cylinders && estimate_m < config.sapling_max_dbh_m &&
      !(2.0 * tree.mean_radius_m >= config.min_listed_dbh_m)) {
    return TreeListing::kCylindersBelowCaliper;
  }
  // A smeared sapling passes the caliper but its stem ends at its top, a few metres up. Only a
  // reconstructed stem has a height to read: a tree without a stack (not yet reconstructed, or
  // its reconstruction failed) is listed on the caliper limit alone, at the mission's end too. A
  // NaN stem height does not make a sapling.
  const bool stack = result != nullptr && result->reconstructed;
  if (stack && config.sapling_max_stem_height_m > 0.0 && config.sapling_max_dbh_m > 0.0 &&
      estimate_m < config.sapling_max_dbh_m &&
      result->traits.stem_height_m < config.sapling_max_stem_height_m) {
    return TreeListing::kSapling;
  }
  const auto min_payloads = static_cast<std::uint32_t>(std::max(1, config.min_listed_payloads));
  if (mission_payloads >= min_payloads && tree.payload_count < min_payloads) {
    return TreeListing::kTooFewPayloads;
  }
  return TreeListing::kListed;
}

TreeListing Mission::listing(const TreeRecord& tree) const {
  const TreeResult* result = tree.id < results_.size() ? &results_[tree.id] : nullptr;
  return tree_listing(tree, result, config_.method.reconstruction, tree_manager_.payload_count());
}

Status Mission::write_timings(const std::string& directory) const {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec)
    return fail(ErrorCode::kIo, directory + ": cannot create the output folder: " + ec.message());
  std::ostringstream timings;
  timings << "{\n  \"payloads\": [\n";
  for (std::size_t i = 0; i < timings_.size(); ++i) {
    const PayloadTiming& t = timings_[i];
    timings << "    {\"stamp_ns\": " << t.stamp_ns << ", \"points\": " << t.points
            << ", \"clusters\": " << t.clusters
            << ", \"segmentation_ms\": " << fmt(t.segmentation_ms, 2)
            << ", \"tree_manager_ms\": " << fmt(t.tree_manager_ms, 2)
            << ", \"terrain_ms\": " << fmt(t.terrain_ms, 2)
            << ", \"reconstruction_ms\": " << fmt(t.reconstruction_ms, 2)
            << ", \"reconstructions\": " << t.reconstructions
            << ", \"csf_stopped_early\": " << (t.csf_stopped_early ? "true" : "false")
            << ", \"largest_band_points\": " << t.largest_band_points
            << ", \"cluster_points\": " << t.cluster_points << "}"
            << (i + 1 < timings_.size() ? "," : "") << "\n";
  }
  const MissionCounters& c = counters_;
  timings << "  ],\n  \"counters\": {\"scans\": " << c.scans << ", \"odometry\": " << c.odometry
          << ", \"pose_graph_updates\": " << c.pose_graph_updates
          << ", \"payloads\": " << c.payloads
          << ", \"payloads_skipped_no_pose\": " << c.payloads_skipped_no_pose
          << ", \"payload_errors\": " << c.payload_errors << ", \"clusters\": " << c.clusters
          << ", \"clusters_rejected\": " << c.clusters_rejected
          << ", \"reconstructions\": " << c.reconstructions
          << ", \"reconstruction_failures\": " << c.reconstruction_failures
          << ", \"voxel_dropped\": " << c.voxel_dropped
          << ", \"voxels_thinned\": " << c.voxels_thinned
          << ", \"payloads_restored\": " << c.payloads_restored
          << ", \"scans_skipped_resumed\": " << c.scans_skipped_resumed
          << ", \"band_points_thinned\": " << c.band_points_thinned
          << ", \"reconstruction_budget_cuts\": " << c.reconstruction_budget_cuts
          << ", \"reconstruction_yields\": " << c.reconstruction_yields
          << ", \"clusters_left_out\": " << c.clusters_left_out
          << ", \"idle_reconstructions\": " << c.idle_reconstructions
          << ", \"rigid_follows\": " << c.rigid_follows << "}\n}\n";
  return write_atomically(directory + "/timings.json", timings.str());
}

}  // namespace sylva
