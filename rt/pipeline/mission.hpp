// Mission: the method end to end, as one object fed with scans, odometry and pose-graph updates.
//
// The same stage code serves offline processing (`sylva process`, lockstep) and the daemon: it
// accumulates deskewed scans into payloads (PayloadAccumulator + VoxelFilter), segments each
// payload (PayloadSegmenter), hands the clusters to the TreeManager, blends the payload's local
// terrain into the GlobalTerrain, realigns everything when the pose graph changes, and
// reconstructs every tree that meets the coverage criteria (StemReconstructor with the configured
// circle fitter). Time is measured per stage for timings.json; the clock is only read here, never
// in core. Not thread-safe: the runtime splits it across threads stage by stage.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/algo/circle_fit.hpp"
#include "core/algo/voxel_filter.hpp"
#include "core/mapping/payload_accumulator.hpp"
#include "core/mapping/pose_graph_view.hpp"
#include "core/segmentation/payload_segmenter.hpp"
#include "core/stem/stem_reconstruction.hpp"
#include "core/tree/tree_manager.hpp"
#include "drivers/store/tree_store.hpp"
#include "rt/pipeline/config_loader.hpp"
#include "rt/pipeline/global_terrain.hpp"
#include "rt/pipeline/stem_curve_slots.hpp"
#include "rt/task_pool.hpp"

namespace sylva {

/// The result of one tree, as the exports write it.
struct TreeResult {
  bool reconstructed = false;
  TreeTraits traits{};
  std::span<const StemCurveRow> curve;  ///< in the owner's StemCurveSlots, valid for its mission
  double coverage_deg = 0.0;
};

/// The fitted stem TreeManager::merge_coinciding_stems() compares for `tree`: valid only for a
/// current fit (a tree marked for reconstruction holds a result of clusters since moved).
[[nodiscard]] inline FittedStem fitted_stem(const TreeRecord& tree, const TreeResult& result) {
  return {tree.alive && tree.reconstructed && result.reconstructed && result.traits.has_dbh,
          result.traits.x_m, result.traits.y_m, result.traits.dbh_m};
}
/// At a mission's end (Mission::finish(), the store replay): at most this many rounds of "merge
/// the stems that coincide once fitted, fit the merged trees again" (a merged stem may meet
/// another one; each round merges at least one pair).
inline constexpr int kMaxFinalStemMergeRounds = 4;

/// Whether a tree goes into the tree list, and if not why.
enum class TreeListing {
  kListed,
  kBelowCaliper,           ///< DBH estimate below reconstruction.min_listed_dbh_m
  kSapling,                ///< reconstructed, thinner than sapling_max_dbh_m, its stem stack ending
                           ///< below sapling_max_stem_height_m
  kTooFewPayloads,         ///< clusters from fewer than min_listed_payloads payloads
  kCylindersBelowCaliper,  ///< DBH estimate below sapling_max_dbh_m, its segmentation
                           ///< cylinders below min_listed_dbh_m (caliper_reads_cylinders)
};

/// The tree list's rules. The caliper limit: the tree's DBH estimate (the reconstructed DBH when
/// `result` has one, else twice its mean segmentation radius) must reach
/// reconstruction.min_listed_dbh_m; with reconstruction.caliper_reads_cylinders, a tree whose
/// estimate is below reconstruction.sapling_max_dbh_m must also reach it with twice its mean
/// segmentation radius. The sapling rule, only for a reconstructed tree (one with a
/// stem stack): a DBH estimate below reconstruction.sapling_max_dbh_m with a stack that ends
/// below reconstruction.sapling_max_stem_height_m is a sapling. The payload rule: in a mission
/// of `mission_payloads` >= reconstruction.min_listed_payloads payloads, the tree's clusters must
/// come from at least that many. The one place of the rules (the mission, the exports and `sylva
/// process`'s summary all ask it).
[[nodiscard]] TreeListing tree_listing(const TreeRecord& tree, const TreeResult* result,
                                       const ReconstructionConfig& config,
                                       std::uint32_t mission_payloads);
[[nodiscard]] inline bool listed_in_tree_list(const TreeRecord& tree, const TreeResult* result,
                                              const ReconstructionConfig& config,
                                              std::uint32_t mission_payloads) {
  return tree_listing(tree, result, config, mission_payloads) == TreeListing::kListed;
}

/// Wall time of one payload's stages, milliseconds.
struct PayloadTiming {
  StampNs stamp_ns = 0;
  std::size_t points = 0;
  std::size_t clusters = 0;
  double segmentation_ms = 0.0;
  double tree_manager_ms = 0.0;
  double terrain_ms = 0.0;
  double reconstruction_ms = 0.0;
  std::uint32_t reconstructions = 0;
  bool csf_stopped_early = false;
  std::uint64_t largest_band_points = 0;  ///< of the three height bands (sizes max_band_points)
  std::uint64_t cluster_points = 0;       ///< points given to the payload's clusters
};

struct MissionCounters {
  std::uint64_t scans = 0;
  std::uint64_t odometry = 0;
  std::uint64_t pose_graph_updates = 0;
  std::uint64_t payloads = 0;
  std::uint64_t payloads_skipped_no_pose = 0;
  std::uint64_t payload_errors = 0;
  std::uint64_t clusters = 0;
  std::uint64_t clusters_rejected = 0;
  std::uint64_t reconstructions = 0;
  std::uint64_t reconstruction_failures = 0;
  /// Points without room in the voxel buffer (also in the accumulator's dropped_sink_full) or
  /// outside its key range.
  std::uint64_t voxel_dropped = 0;
  std::uint64_t voxels_thinned = 0;  ///< payload voxels beyond payload.max_points (thinned evenly)
  std::uint64_t payloads_restored = 0;      ///< taken from a tree store by resume()
  std::uint64_t scans_skipped_resumed = 0;  ///< scans a resumed mission had already processed
  std::uint64_t band_points_thinned = 0;    ///< left out of bands over segmentation.max_band_points
  std::uint64_t reconstruction_budget_cuts = 0;  ///< payloads whose reconstructions hit the budget
  /// Passes after a payload that stopped early because a payload was waiting (of the cuts above).
  std::uint64_t reconstruction_yields = 0;
  /// Clusters left out of a reconstruction: over reconstruction.max_tree_points.
  std::uint64_t clusters_left_out = 0;
  std::uint64_t idle_reconstructions = 0;  ///< by reconstruct_next(), between messages
  std::uint64_t rigid_follows = 0;  ///< results moved with their tree instead of reconstructed
};

/// What the accumulating side of a Mission counts (scans in, the voxel filter's losses). With
/// the runtime's accumulator thread it travels to the processing side with each payload, so that
/// each thread writes counters of its own; counters() shows them as of the last payload taken.
struct AccumulationCounters {
  std::uint64_t scans = 0;
  std::uint64_t scans_skipped_resumed = 0;
  std::uint64_t voxel_dropped = 0;
  std::uint64_t voxels_thinned = 0;
};

/// A completed payload handed from the accumulating side to the processing side, in buffers of
/// its own (Mission::allocate_payload sizes them once): the runtime's payload queue.
struct CompletedPayload {
  StampNs stamp_ns = 0;  ///< centre of the payload's path
  StampNs last_scan_ns = 0;
  Pose odom_pose{};
  FixedVector<Point3f> points;  ///< voxelised, cropped, sensor frame
  FixedVector<Point3f> path;    ///< sensor positions along the path, sensor frame
  AccumulationCounters counters{};
};

struct MissionOptions {
  /// Reconstruct every tree at the end even without coverage (static scans have no path).
  bool reconstruct_all_at_end = false;
  /// Disable the Tree Manager's realignment on pose-graph updates (the paper's Table 3 ablation).
  bool realign_on_pose_graph = true;
  /// Ignore pose-graph updates altogether: poses are the drifting odometry (the odometry-only
  /// case of the loop-closure study).
  bool use_pose_graph = true;
  /// Payload points may lie anywhere (a static scan processed as one payload), not only within
  /// payload.range_crop_m of the sensor: the cloth is sized by terrain.max_cloth_cells.
  bool uncropped_payloads = false;
  /// Every payload is taken into a slot from allocate_payload() (the daemon's payload slots):
  /// the accumulator keeps no payload buffer of its own (payload.max_points fewer points
  /// reserved, and none made resident by memory.lock_memory's mlockall).
  bool payloads_into_slots = false;
};

/// Work the runtime's scheduler may shed (rt/degradation_ladder.hpp). The default sheds nothing,
/// so `sylva process` is unaffected.
struct MissionDegradation {
  bool defer_reconstructions = false;  ///< no reconstructions after a payload (finish() does them)
  bool fewer_rht_iterations = false;   ///< scheduler.degraded_rht_iterations triplets per circle
  bool skip_canopy_hulls = false;      ///< no crown points collected, crown traits stay empty
  /// Reconstructions after a payload stop once they have taken this long (at least one is done);
  /// the trees left wait for the next payload or finish(). 0 = no limit.
  double reconstruction_budget_s = 0.0;
  /// A realignment that moves a reconstructed tree's clusters all by one translation moves its
  /// result with them instead of reconstructing it (TreeManager::realign, follow_rigid_moves).
  bool follow_rigid_moves = false;
  /// With a reconstruction budget: the pass after a payload also stops (after at least one tree)
  /// while this counter is non-zero — the runtime's payloads being assembled or queued behind
  /// it — so a waiting payload waits for one tree, not for the whole budget. Null: never.
  const std::atomic<std::size_t>* yield_while_nonzero = nullptr;
};

/// One processed payload as the Tree Manager received it: what the tree store keeps
/// (rt/pipeline/store_replay.hpp). The spans live until the observer returns.
struct PayloadObservation {
  StampNs stamp_ns = 0;
  Pose map_from_sensor{};
  std::span<const Point3f> path_sensor;
  std::span<const SegmentedCluster> clusters;
  std::span<const Point3f> cluster_points;  ///< of every cluster, concatenated (SegmentedCluster)
  const TerrainGrid* local_terrain = nullptr;
  StampNs last_scan_ns = 0;  ///< the newest scan in the payload (a resumed mission skips up to it)
};
using PayloadObserver = std::function<void(const PayloadObservation&)>;

class Mission {
 public:
  Mission();
  ~Mission();
  Mission(const Mission&) = delete;
  Mission& operator=(const Mission&) = delete;

  Status configure(const SylvaConfig& config, const MissionOptions& options = {});

  void add_odometry(const StampedPose& pose);
  void add_pose_graph(std::uint64_t version, std::span<const StampedPose> keyframes);
  /// A deskew-ready revolution; payloads complete and are processed inside this call.
  void add_scan(const ScanHeader& header, std::span<const LidarPoint> points);
  /// A payload that is already registered (`sylva process --cloud`): its points in the frame of
  /// `map_from_sensor`, with its sensor path (sensor frame) for coverage.
  void add_registered_payload(StampNs stamp_ns, const Pose& map_from_sensor,
                              std::span<const Point3f> points, std::span<const Point3f> path);
  /// Mission end: the last partial payload, held payloads, final reconstructions.
  void finish();

  // The same work split in two for the runtime's accumulator and mission threads (add_odometry
  // = accumulate_odometry + add_pose_odometry; add_scan = accumulate_scan, then take_payload +
  // add_completed_payload when it completes one). The accumulating side touches only the
  // accumulator, the voxel filter and its AccumulationCounters; the processing side everything
  // else. Called in the order of the single-thread calls, the results are the same.
  /// Accumulating side: odometry for deskewing and the payload's path.
  void accumulate_odometry(const StampedPose& pose);
  /// Accumulating side: true when this scan completed a payload (take it with take_payload()).
  [[nodiscard]] bool accumulate_scan(const ScanHeader& header, std::span<const LidarPoint> points);
  /// Accumulating side: completes the current payload into `out` (its buffers from
  /// allocate_payload(); the points are handed over, not copied). False when there was none to
  /// complete (no scan since the last, or no odometry at its centre); `out.counters` is set
  /// either way. Never allocates.
  bool take_payload(CompletedPayload& out);
  /// Start-up: sizes `out`'s buffers for take_payload() (configure() first).
  void allocate_payload(CompletedPayload& out) const;
  /// Processing side: odometry for the poses (and a held payload waiting for one).
  void add_pose_odometry(const StampedPose& pose);
  /// Processing side: a payload from take_payload(), processed at once when its pose is known
  /// (else held, as add_scan would).
  void add_completed_payload(const CompletedPayload& payload);
  /// Idle-time work for a live mission (the runtime calls it while no message waits): reconstructs
  /// the first trees that are ready (covered, and not reconstructed since it gained data or
  /// moved), one per reconstruction lane at once, and returns how many it attempted; 0 when none
  /// is ready (or the degradation defers reconstructions).
  /// Trees left by the reconstruction budget or marked by a realignment are then done between
  /// payloads instead of piling up for the next payload or for finish(). A tree that gains data
  /// or moves afterwards is reconstructed again, as without it.
  std::uint32_t reconstruct_next();

  /// Continues the mission a tree store holds (a daemon restarted after a crash), before any
  /// input: every stored payload's clusters and local terrain go back into the Tree Manager and
  /// the global terrain as they were processed, the poses become the stored pose graph extended by
  /// the stored payload poses, and the trees that meet the coverage criteria are reconstructed.
  /// Scans up to `resume_after_ns` (the newest scan of a stored payload) are then skipped, so a
  /// replay fed again from its start, or a live stream, goes on where the store ends. Odometry
  /// before the stored poses' end is only used to tie the odometry frame to them.
  Status resume(const store::StoreContents& contents, StampNs resume_after_ns);
  /// The stamp resume() skips scans up to: `resume_after_ns`, or the newest stored payload's
  /// centre stamp when that is later (a bound that lags the payloads).
  [[nodiscard]] StampNs resumed_after_ns() const { return resume_after_ns_; }

  [[nodiscard]] const TreeManager& trees() const { return tree_manager_; }
  [[nodiscard]] const std::vector<TreeResult>& results() const { return results_; }
  [[nodiscard]] const GlobalTerrain& terrain() const { return terrain_; }
  [[nodiscard]] const PoseGraphView& poses() const { return poses_; }
  [[nodiscard]] const MissionCounters& counters() const { return counters_; }
  [[nodiscard]] const std::vector<PayloadTiming>& timings() const { return timings_; }
  [[nodiscard]] AccumulatorStats accumulator_stats() const { return accumulator_.stats(); }

  /// One buffer that configure() sized, for the memory budget (rt/memory_budget.hpp).
  struct BufferSize {
    std::string name;
    std::uint64_t bytes = 0;
  };
  /// What configure() sized, by stage: every fixed buffer at its capacity (with mlockall all of
  /// it is resident; without, the pages a mission touches). Not in the list: the circle fitters
  /// and the stem reconstructors' scratch (a few MB), and what grows with the map (the global
  /// terrain's local models and grid, the tree results).
  [[nodiscard]] std::vector<BufferSize> buffer_sizes() const;
  /// Warnings for the operator (held/skipped payloads, errors), oldest first.
  [[nodiscard]] const std::vector<std::string>& warnings() const { return warnings_; }
  /// Heap allocations of the segmentation pool's helper threads (steady-state from their start).
  [[nodiscard]] std::uint64_t helper_allocations() const noexcept;
  /// Whether the tree goes into the tree list, and if not why (tree_listing's rules).
  [[nodiscard]] TreeListing listing(const TreeRecord& tree) const;
  [[nodiscard]] bool listed(const TreeRecord& tree) const {
    return listing(tree) == TreeListing::kListed;
  }
  /// Coverage of a tree under the current poses (for exports).
  [[nodiscard]] Coverage coverage(std::uint32_t tree_id) {
    return tree_manager_.coverage(tree_id, poses_);
  }

  /// Set by the runtime's scheduler between calls; takes effect with the next payload.
  void set_degradation(const MissionDegradation& degradation) { degradation_ = degradation; }
  /// Called after each payload's clusters and local terrain are in, before reconstruction.
  void set_payload_observer(PayloadObserver observer) { payload_observer_ = std::move(observer); }

  /// Writes timings.json (per-payload stage times and the counters) into `directory`; the tree
  /// list and the other outputs are the marteloscope exports (rt/pipeline/marteloscope_adapter).
  Status write_timings(const std::string& directory) const;

 private:
  class VoxelSink;
  struct HeldPayload {
    StampNs stamp_ns = 0;
    Pose odom_pose{};
    std::vector<Point3f> points;
    std::vector<Point3f> path;
    StampNs last_scan_ns = 0;
  };
  void rebuild_pose_view();
  void complete_payload();
  /// A completed payload (processing side): processed when its pose is known, else held.
  void dispatch_payload(StampNs stamp_ns, const Pose& odom_pose, std::span<const Point3f> points,
                        std::span<const Point3f> path, StampNs last_scan_ns);
  void merge_accumulation_counters(const AccumulationCounters& c);
  void process_payload(StampNs stamp_ns, const Pose& map_from_sensor,
                       std::span<const Point3f> points, std::span<const Point3f> path,
                       StampNs last_scan_ns);
  void retry_held_payloads(bool final_attempt);
  std::uint32_t reconstruct_ready(bool all);
  bool reconstruct_tree(std::uint32_t tree_id);
  /// Trees whose current fitted stems coincide merge (TreeManager::merge_coinciding_stems); the
  /// kept one is reconstructed by the next pass. Returns the number of merges.
  std::uint32_t merge_coinciding_stems();
  void realign();
  void warn(std::string message);

  SylvaConfig config_{};
  MissionOptions options_{};
  PayloadAccumulator accumulator_;
  std::unique_ptr<VoxelSink> voxel_sink_;
  PayloadSegmenter segmenter_;
  /// Helper threads for the segmenter's independent work (scheduler.segmentation_threads).
  std::unique_ptr<rt::TaskPool> segmentation_pool_;
  TreeManager tree_manager_;
  GlobalTerrain terrain_;
  // Reconstruction, one lane per segmentation lane: reconstruct_ready() without a time budget
  // (`sylva process`, finish()) spreads the ready trees over the pool; lane 0 serves the rest.
  struct ReconstructionLane {
    std::unique_ptr<CircleFitter> fitter;
    std::unique_ptr<StemReconstructor> reconstructor;
    // The runtime's degraded variants (MissionDegradation): fewer RHT triplets, no canopy.
    std::unique_ptr<CircleFitter> degraded_fitter;
    std::unique_ptr<StemReconstructor> no_canopy_reconstructor;
    FixedVector<Point3f> points;  // one tree's clusters in the map frame
    FixedVector<std::span<const Point3f>> spans;
    std::uint64_t clusters_left_out = 0;  // since the last collect_left_out_clusters()
    std::uint32_t left_out_tree = 0;      // the last tree that had clusters left out
  };
  /// One tree on `lane`: its points, the reconstruction, results_[tree_id] (its curve slot must
  /// exist). Touches nothing another lane's tree uses. True when it succeeded.
  bool reconstruct_on_lane(std::uint32_t tree_id, ReconstructionLane& lane);
  /// After reconstruct_on_lane(), on the mission thread: marks and counts.
  bool finish_reconstruction(std::uint32_t tree_id, bool ok);
  /// The lanes' left-out clusters into the counters (and the warning, once per mission).
  void collect_left_out_clusters();
  /// Trees a parallel pass attempted, and those that succeeded.
  struct PassCount {
    std::uint32_t attempted = 0;
    std::uint32_t done = 0;
  };
  /// The first max_trees ready trees (all trees with `all`) over the lanes, within budget_s
  /// (0 = no limit) and yielding to a waiting payload when there is a budget.
  PassCount reconstruct_ready_in_parallel(bool all, std::size_t max_trees, double budget_s);
  /// A parallel pass's budget, read by every lane before it takes a tree.
  struct ParallelPass {
    std::chrono::steady_clock::time_point start{};
    double budget_s = 0.0;  ///< 0 = no limit
    const std::atomic<std::size_t>* yield_while_nonzero = nullptr;
    std::atomic<bool> stopped{false};  ///< the budget is spent (or a payload waits)
    std::atomic<bool> yielded{false};  ///< ... because a payload waits
    /// Whether task `task` (not the first) must be left for a later pass; sticky once true.
    bool should_stop(std::size_t task) noexcept;
  };
  // A reconstruction pass (one lane or all): the budget's clock starts, then the counters
  // record whether the budget or a waiting payload cut it short.
  void begin_pass(double budget_s) noexcept;
  void count_pass_cut() noexcept;
  static constexpr std::uint8_t kFailed = 0, kSucceeded = 1, kNotAttempted = 2;
  std::vector<ReconstructionLane> lanes_;
  FixedVector<std::uint32_t> ready_trees_;  // a parallel pass's trees
  FixedVector<std::uint8_t> ready_ok_;      // per ready tree: kFailed, kSucceeded, kNotAttempted
  ParallelPass pass_;
  FixedVector<FittedStem> fitted_stems_;  // merge_coinciding_stems()'s view of the results
  MissionDegradation degradation_{};
  // Poses: the SLAM keyframes of the latest update, extended by corrected odometry after them.
  std::vector<StampedPose> odometry_;
  std::vector<StampedPose> keyframes_;
  std::uint64_t graph_version_ = 0;
  Eigen::Isometry3d correction_ = Eigen::Isometry3d::Identity();  // map <- odometry, last keyframe
  PoseGraphView poses_;
  // A resumed mission: scans up to this stamp are skipped; the odometry frame is tied to the
  // restored poses once odometry reaches their end.
  StampNs resume_after_ns_ = std::numeric_limits<StampNs>::min();
  bool correction_pending_ = false;
  std::vector<HeldPayload> held_;
  std::vector<TreeResult> results_;
  std::vector<PayloadTiming> timings_;
  std::vector<std::string> warnings_;
  MissionCounters counters_{};
  AccumulationCounters accumulation_{};  ///< the accumulating side's own (see the split above)
  PayloadObserver payload_observer_;
  StemCurveSlots curves_;
  // Pose-view scratch (rebuild_pose_view), reserved at configure().
  std::vector<StampedPose> corrections_;
  std::vector<StampedPose> view_;
  bool capacity_warned_ = false;  ///< the tree database's capacity warning was given
  bool tree_points_warned_ = false;
  bool reconstruction_backlog_ = false;  ///< a tree may be ready: reconstruct_next() looks
};

}  // namespace sylva
