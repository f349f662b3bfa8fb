// TreeManager: the database of trees, built from per-payload stem clusters and kept consistent
// with the SLAM pose graph (paper Sec. III-D, "spatio-temporal aggregation").
//
// Every cluster is stored in the sensor frame of its payload (the payload's centre stamp is its
// key in the pose graph), compactly: int16 offsets of `cluster_quantum_m` from a per-cluster
// anchor. Association, coverage and reconstruction work in the map frame through the current
// PoseGraphView, so when a loop closure moves the keyframes, realign() re-poses every cluster,
// re-associates the ones that no longer fit their tree, merges trees that now coincide, and marks
// the trees it touched for reconstruction again.
// Memory: all pools are sized by configure(); adding clusters and realigning allocate nothing.
// Not thread-safe: owned by one pipeline stage.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "core/base/buffer_bytes.hpp"
#include "core/base/fixed_vector.hpp"
#include "core/base/result.hpp"
#include "core/base/types.hpp"
#include "core/config.hpp"
#include "core/mapping/pose_graph_view.hpp"

namespace sylva {

inline constexpr std::uint32_t kNoIndex = 0xFFFFFFFFu;

/// A stem cluster from one payload, as the segmentation delivers it (payload sensor frame).
struct ClusterInput {
  StampNs payload_stamp_ns = 0;
  std::span<const Point3f> points_sensor;  ///< the cluster's points
  Point3f axis_point_sensor{};             ///< a point on its stem axis near breast height
  float radius_m = 0.0f;                   ///< the segmentation's cylinder radius
  float fitness = 0.0f;
};

/// A tree of the database. Ids are stable for the whole mission (a merged tree keeps the
/// smaller id; the other is marked not alive).
struct TreeRecord {
  std::uint32_t id = 0;
  bool alive = false;
  Point3d position_map{};      ///< mean axis point of its clusters, map frame
  double mean_radius_m = 0.0;  ///< mean of its clusters' segmentation radii
  std::uint32_t cluster_count = 0;
  std::uint32_t payload_count = 0;         ///< distinct payloads among its clusters
  std::uint32_t first_cluster = kNoIndex;  ///< head of its cluster list
  std::uint32_t last_cluster = kNoIndex;
  std::uint32_t clusters_at_reconstruction = 0;  ///< cluster_count when last reconstructed
  std::uint64_t pose_version_at_reconstruction = 0;
  bool reconstructed = false;
  /// Rigid follows (realign, follow_rigid_moves) since the last reconstruction: each may leave up
  /// to half the tolerance of error, so after kMaxRigidFollows the tree is reconstructed.
  std::uint8_t follows_since_reconstruction = 0;
};

/// How well the sensor has seen a tree (paper: reconstruct when max distance >= 10 m and the
/// coverage angle >= pi).
struct Coverage {
  double angle_rad = 0.0;  ///< 2 pi minus the largest gap between sensor bearings
  double max_sensor_distance_m = 0.0;
  double min_sensor_distance_m = 0.0;
  std::uint32_t samples = 0;
};

/// Capacities of the database; they bound its memory.
struct TreeManagerCapacity {
  std::uint32_t max_trees = 20'000;
  std::uint32_t max_clusters = 200'000;
  std::uint32_t max_cluster_points = 40'000'000;
  std::uint32_t max_payloads = 10'000;
  std::uint32_t max_path_samples = 1'000'000;
};

struct TreeManagerStats {
  std::uint64_t clusters_added = 0;
  std::uint64_t clusters_rejected_no_pose = 0;
  std::uint64_t clusters_rejected_capacity = 0;
  std::uint64_t points_clipped = 0;  ///< farther than the int16 range from their anchor
  std::uint64_t realignments = 0;
  std::uint64_t reassociations = 0;  ///< clusters moved to another tree by a realignment
  std::uint64_t merges = 0;
  std::uint64_t stem_merges = 0;  ///< of those, by merge_coinciding_stems()
};

/// A tree's fitted stem at breast height (map frame), as merge_coinciding_stems() reads it.
struct FittedStem {
  bool valid = false;  ///< reconstructed, with a DBH
  double x_m = 0.0, y_m = 0.0;
  double dbh_m = 0.0;
};

class TreeManager {
 public:
  /// Sizes every pool. Start-up only: this allocates.
  Status configure(const TreeManagerConfig& config, const ReconstructionConfig& reconstruction,
                   double range_crop_m, const TreeManagerCapacity& capacity);

  /// Registers a payload and its sensor path (positions in the payload's sensor frame, e.g. one
  /// per metre), used for coverage. Call before adding the payload's clusters.
  Status add_payload(StampNs payload_stamp_ns, std::span<const Point3f> path_sensor);

  /// Stores a cluster and associates it with the nearest tree (or a new one). Returns the tree id.
  Result<std::uint32_t> add_cluster(const ClusterInput& cluster, const PoseGraphView& poses);

  /// Re-poses every cluster with `poses`, re-associates, merges duplicates (trees within
  /// merge_distance_m whose mean radii agree as association requires). Returns the number of
  /// trees whose clusters changed (they need reconstruction again).
  /// follow_rigid_moves: a reconstructed tree that kept its clusters and whose clusters all moved
  /// by one translation (the shifts of their axis points and of points 10 m above them along the
  /// map's vertical within rigid_follow_tolerance_m of each other; every cluster re-posed) stays
  /// reconstructed, at most kMaxRigidFollows times in a row; its translation is listed in
  /// rigid_moves() for the owner of its result to apply. With
  /// reconstruction.align_clusters_on_axis the stem never sees a cluster's own horizontal shift
  /// (each cluster is moved onto the tree's axis point), so only the vertical shifts and the
  /// upper points' shifts relative to their axis points must agree, and the translation is the
  /// tree position's (the mean of the clusters' shifts; vertically the middle of theirs). A loop
  /// closure moves most trees that way (docs/RUNTIME.md "Realigned trees"); only the relative
  /// motion of a tree's clusters changes its stem.
  std::uint32_t realign(const PoseGraphView& poses, bool follow_rigid_moves = false);
  struct RigidMove {
    std::uint32_t tree_id = 0;
    Point3d shift_m{};  ///< map frame, added to the tree's result
  };
  /// Merges trees whose fitted stems are one stem: breast-height centres within
  /// association_radius_m, DBH within stem_merge_dbh_tolerance_fraction of the larger, and no
  /// payload that gave clusters to both (one payload saw them apart in one consistent cloud, so
  /// they are two stems however close the map puts them). `stems` is indexed by tree id (shorter
  /// is fine; trees beyond it have none). The smaller id stays and needs reconstruction again;
  /// the other dies. Returns the number of merges. A pair realign() cannot see: the mean of each
  /// tree's cluster axes, placed by payloads whose poses disagree by decimetres, lies farther
  /// apart than merge_distance_m while the fitted stems (each slice aligned on its clusters'
  /// circles) land within a few decimetres. Allocates nothing.
  std::uint32_t merge_coinciding_stems(std::span<const FittedStem> stems);
  /// Whether one payload gave clusters to both trees.
  [[nodiscard]] bool share_payload(std::uint32_t a, std::uint32_t b) const;

  /// The trees the last realign() moved rigidly (follow_rigid_moves), ascending id.
  [[nodiscard]] std::span<const RigidMove> rigid_moves() const { return rigid_moves_.span(); }

  [[nodiscard]] std::span<const TreeRecord> trees() const { return trees_.span(); }
  /// Payloads add_payload() registered.
  [[nodiscard]] std::uint32_t payload_count() const {
    return static_cast<std::uint32_t>(payloads_.size());
  }
  [[nodiscard]] const TreeRecord* tree(std::uint32_t id) const;
  [[nodiscard]] std::uint32_t alive_tree_count() const;
  [[nodiscard]] const TreeManagerStats& stats() const { return stats_; }
  /// The bytes configure() sized (for the memory budget): every pool at its capacity.
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept {
    return sylva::buffer_bytes_of(trees_, clusters_, points_, payloads_, path_samples_,
                                  bearing_scratch_, tree_touched_, shift_low_, shift_high_,
                                  shift_sum_, rigid_moves_);
  }
  /// Cluster points stored so far, and the pool's capacity (tree_manager.max_cluster_points).
  [[nodiscard]] std::size_t stored_points() const noexcept { return points_.size(); }
  [[nodiscard]] std::size_t point_capacity() const noexcept { return points_.capacity(); }

  /// Coverage of a tree from the sensor paths of the payloads its clusters came from.
  [[nodiscard]] Coverage coverage(std::uint32_t tree_id, const PoseGraphView& poses);
  /// Whether the tree meets the coverage criteria and has gained data since its last
  /// reconstruction (or the pose graph moved its clusters).
  [[nodiscard]] bool needs_reconstruction(std::uint32_t tree_id, const PoseGraphView& poses);
  void mark_reconstructed(std::uint32_t tree_id, std::uint64_t pose_version);
  /// The tree needs a reconstruction again (e.g. a rigid move of a tree whose attempt failed).
  void mark_for_reconstruction(std::uint32_t tree_id);

  /// Visits the tree's clusters: fn(cluster_index, payload_stamp_ns, point_count).
  template <typename Fn>
  void for_each_cluster(std::uint32_t tree_id, Fn&& fn) const {
    const TreeRecord* t = tree(tree_id);
    if (t == nullptr) return;
    for (std::uint32_t c = t->first_cluster; c != kNoIndex; c = clusters_[c].next_in_tree) {
      fn(c, clusters_[c].payload_stamp_ns, clusters_[c].point_count);
    }
  }
  /// The XY move that puts a stored cluster's axis point (breast height, from its payload's
  /// segmentation) on its tree's position: the correction of its payload's placement relative
  /// to the tree's other payloads, under the last realign(). Zero for an unknown index.
  [[nodiscard]] Point3d cluster_alignment_shift(std::uint32_t cluster_index) const;
  /// A stored cluster's points in the map frame (dequantised and posed), written to `out`
  /// (resized to the cluster's point count; `out` must have the capacity). False without a pose.
  /// `shift` (map frame) is added to every point (cluster_alignment_shift()).
  bool cluster_points_map(std::uint32_t cluster_index, const PoseGraphView& poses,
                          FixedVector<Point3d>& out, const Point3d& shift = {}) const;
  /// The same points rounded to float, appended to `out`; false (and `out` as it was) without a
  /// pose or when they do not fit in its capacity.
  bool append_cluster_points_map(std::uint32_t cluster_index, const PoseGraphView& poses,
                                 FixedVector<Point3f>& out, const Point3d& shift = {}) const;

 private:
  /// The one dequantise-and-pose loop of cluster_points_map and append_cluster_points_map:
  /// push(map point + shift) per point; false from push stops it.
  template <typename Push>
  bool map_cluster_points(std::uint32_t cluster_index, const PoseGraphView& poses,
                          const Point3d& shift, Push&& push) const;
  struct StoredCluster {
    StampNs payload_stamp_ns = 0;
    std::uint32_t payload_index = 0;
    std::uint32_t tree_id = 0;
    std::uint32_t next_in_tree = kNoIndex;
    std::uint32_t first_point = 0;
    std::uint32_t point_count = 0;
    Point3f anchor_sensor{};
    Point3f axis_point_sensor{};
    float radius_m = 0.0f;
    /// The point kTiltLever above the axis point along the map's vertical under the pose the
    /// cluster was added with (not the sensor's z: a mount pitched 20 deg would turn every yaw
    /// correction into an apparent tilt of the stem).
    Point3f tilt_point_sensor{};
    Point3d axis_map{};  ///< axis point in the map frame under the last pose graph
    Point3d tilt_map{};  ///< tilt_point_sensor in the map frame, likewise
  };
  struct QuantisedPoint {
    std::int16_t x = 0, y = 0, z = 0;
  };
  struct PayloadRecord {
    StampNs stamp_ns = 0;
    std::uint32_t first_sample = 0;
    std::uint32_t sample_count = 0;
  };

  /// The nearest alive tree (not `exclude`) within reach of p: radius_m, or the probe's radius
  /// plus the tree's mean radius when larger; and whose mean radius agrees with the probe's
  /// (radii_agree).
  std::optional<std::uint32_t> nearest_tree(const Point3d& p, double radius_m,
                                            double probe_radius_m, std::uint32_t exclude) const;
  /// Whether two segmentation radii may belong to one stem (association_max_radius_ratio).
  [[nodiscard]] bool radii_agree(double a_m, double b_m) const;
  std::uint32_t new_tree();
  void attach(std::uint32_t cluster, std::uint32_t tree_id);
  void rebuild_lists();
  void update_position(std::uint32_t tree_id);
  /// Tree `drop`'s clusters join tree `keep`; `drop` dies (counted in stats_.merges).
  void merge_into(std::uint32_t keep, std::uint32_t drop);
  std::optional<std::uint32_t> payload_index(StampNs stamp_ns) const;

  TreeManagerConfig config_{};
  ReconstructionConfig reconstruction_{};
  double range_crop_m_ = 20.0;
  FixedVector<TreeRecord> trees_;
  FixedVector<StoredCluster> clusters_;
  FixedVector<QuantisedPoint> points_;
  FixedVector<PayloadRecord> payloads_;
  FixedVector<Point3f> path_samples_;
  FixedVector<double> bearing_scratch_;
  FixedVector<std::uint8_t> tree_touched_;
  FixedVector<Point3d> shift_low_, shift_high_;  // per tree, realign()'s cluster shifts' box
  FixedVector<Point3d> shift_sum_;  // per tree, the sum of its clusters' axis-point shifts
  FixedVector<RigidMove> rigid_moves_;
  static constexpr float kTiltLever = 10.0f;  // m: a 5 mm tolerance is a 0.03 deg tilt
  static constexpr std::uint8_t kMaxRigidFollows = 4;
  TreeManagerStats stats_{};
};

}  // namespace sylva
