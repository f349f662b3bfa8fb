// PayloadSegmenter: the per-payload segmentation stage (Freißmuth et al. 2024, Sec. III-B/C) that
// turns one payload into stem clusters for the tree manager.
//
// Steps, all in the payload's gravity-aligned frame G (origin = sensor, z up, heading kept):
// rotate the payload into G; CSF -> ground labels and the cloth (the local terrain); height-
// normalise every finite non-ground point (h = z - cloth(x, y); points where the cloth is unknown
// are counted and skipped); cut the three height bands; DBSCAN each band in 3-D; fit a band
// cylinder (two circles, the configured circle fitter) to every cluster of at least
// min_cluster_points; keep the candidates that candidates of min_supporting_bands bands agree
// with; non-maximum suppression over the candidates of all bands at dbh_height_m;
// assign every normalised non-ground point to its nearest kept axis within
// assignment_max_distance_m; emit one cluster per kept axis with its points in the sensor frame
// (the input points themselves, so no rounding is added) and its axis point at dbh_height_m above
// the terrain (the centre of a windowed circle fit to the cluster's slice there, else the band
// cylinder's axis extrapolated).
//
// configure() sizes every buffer (about 40 bytes per point of payload capacity, and DBSCAN with
// the band buffers, about 100 bytes per point, by segmentation.max_band_points);
// process() allocates nothing for inputs within capacity (error messages aside). Deterministic:
// the circle fitter is reseeded with rht.seed before every cluster. Not thread-safe itself, but
// the band-cylinder fits of a band's clusters and the nearest-axis assignment are independent
// tasks: process() hands them to a TaskRunner when given one (rt/ runs them on worker threads,
// one circle fitter and band fitter per lane, sized at configure), and the result is identical
// to the sequential one whatever the lanes (tested).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "core/algo/circle_fit.hpp"
#include "core/algo/dbscan.hpp"
#include "core/base/fixed_vector.hpp"
#include "core/base/result.hpp"
#include "core/base/task_runner.hpp"
#include "core/base/types.hpp"
#include "core/config.hpp"
#include "core/segmentation/band_cylinder.hpp"
#include "core/segmentation/voronoi_assignment.hpp"
#include "core/terrain/csf.hpp"
#include "core/terrain/terrain_grid.hpp"

namespace sylva {

/// One stem cluster of a payload; its points are cluster_points()[first_point, +point_count).
struct SegmentedCluster {
  std::uint32_t first_point = 0;
  std::uint32_t point_count = 0;
  Point3f axis_point_sensor{};  ///< the axis at dbh_height_m above the local terrain, sensor frame
  float radius_m = 0.0f;        ///< the band cylinder's radius
  float fitness = 0.0f;  ///< the band cylinder's score; Eq. 1 is +inf when no point is inside 0.5 r
};

struct SegmentationStats {
  std::uint64_t points = 0;             ///< input points
  std::uint64_t ground_points = 0;      ///< CSF ground (finite)
  std::uint64_t no_terrain_points = 0;  ///< non-ground, finite, but no cloth height at (x, y)
  std::uint64_t band_points[3] = {0, 0, 0};
  std::uint64_t band_clusters[3] = {0, 0, 0};  ///< DBSCAN clusters per band (all sizes)
  std::uint64_t candidates = 0;                ///< band cylinders that passed every check
  std::uint64_t rejected_candidates = 0;       ///< clusters >= min_cluster_points that gave none
  std::uint64_t kept_axes = 0;                 ///< after NMS: the clusters emitted
  std::uint64_t assigned_points = 0;           ///< normalised points given to a kept axis
  std::uint64_t unassigned_points = 0;         ///< normalised points farther than the max distance
  bool csf_stopped_early = false;              ///< should_stop ended the cloth simulation
  std::uint32_t csf_iterations = 0;
  // Beyond the API the pipeline was written against (appended, so aggregates stay compatible):
  std::uint64_t non_finite_points = 0;    ///< NaN/inf input points, skipped
  std::uint64_t small_clusters = 0;       ///< DBSCAN clusters below min_cluster_points, not fitted
  std::uint64_t truncated_slices = 0;     ///< cylinder slices cut to kMaxSlicePoints
  std::uint64_t rejected_by_fitness = 0;  ///< of rejected_candidates: the fitness threshold
  std::uint64_t suppressed_candidates = 0;   ///< candidates removed by NMS
  std::uint64_t refined_axis_points = 0;     ///< axis points from a circle fit at dbh_height_m
  std::uint64_t unsupported_candidates = 0;  ///< candidates seen in too few bands (not NMS'd)
  std::uint64_t axis_points_from_breast_band = 0;  ///< started from the breast-height band's axis
  /// Band points left out because a band held more than segmentation.max_band_points (the band is
  /// thinned evenly: every s-th point kept, s the smallest stride that fits).
  std::uint64_t thinned_band_points = 0;
};

class PayloadSegmenter {
 public:
  /// A cylinder slice keeps at most this many points (the first ones; counted when cut).
  static constexpr std::size_t kMaxSlicePoints = 20'000;
  /// The most lanes configure() accepts, and the assignment's chunks per lane (for balance).
  static constexpr std::size_t kMaxLanes = 64;
  static constexpr std::size_t kAssignChunksPerLane = 4;

  /// Sizes everything for payloads of up to `max_points` points and for runners of up to `lanes`
  /// lanes (allocates). `max_extent_m` > 0: every payload point lies within this horizontal
  /// distance of the sensor (the payload's range crop), so the cloth is sized for a square of
  /// twice that side instead of terrain.max_cloth_cells (a payload beyond it is a kCapacity error
  /// naming its box). kInvalidArgument for parameters out of their domain (the message names the
  /// field).
  Status configure(const MethodConfig& config, std::size_t max_points, std::size_t lanes = 1,
                   double max_extent_m = 0.0);

  /// points: the payload in its sensor frame; map_from_sensor: the payload pose (only its roll and
  /// pitch are used, for gravity alignment). should_stop: polled by CSF (deadline). runner: runs
  /// the independent fits and the assignment (nullptr, or more lanes than configured: in order on
  /// this thread). kCapacity for more points than configured or a cloth larger than
  /// terrain.max_cloth_cells; kInvalidArgument before configure().
  Result<SegmentationStats> process(std::span<const Point3f> points, const Pose& map_from_sensor,
                                    const std::function<bool()>& should_stop = {},
                                    TaskRunner* runner = nullptr);

  /// The bytes configure() sized (for the memory budget): the per-point buffers, CSF, DBSCAN
  /// (both by their own capacities), the bounded candidate lists and every lane's slice buffer.
  /// The circle and band fitters (a few MB per lane) are not counted.
  [[nodiscard]] std::uint64_t buffer_bytes() const noexcept;

  /// Nodes of the largest cloth (local terrain) configure() sized for.
  [[nodiscard]] std::size_t max_cloth_nodes() const noexcept { return csf_.max_cells(); }

  /// The clusters of the last process(), fittest first.
  [[nodiscard]] std::span<const SegmentedCluster> clusters() const { return clusters_.span(); }
  /// Their points, sensor frame, concatenated in cluster order.
  [[nodiscard]] std::span<const Point3f> cluster_points() const {
    return {cluster_points_.data(), cluster_point_count_};
  }
  /// For each of cluster_points(), its index in the input of the last process().
  [[nodiscard]] std::span<const std::uint32_t> cluster_point_indices() const {
    return {cluster_indices_.data(), cluster_point_count_};
  }
  /// The kept band cylinders of the last process() in G (height-normalised z), cluster order.
  [[nodiscard]] std::span<const BandCylinder> axes() const { return kept_.span(); }
  /// CSF cloth in the payload's gravity-aligned frame (origin = sensor, z up, heading kept); empty
  /// before the first process() and for payloads without a finite point.
  [[nodiscard]] const TerrainGrid& local_terrain() const {
    return terrain_ != nullptr ? *terrain_ : empty_terrain_;
  }

 private:
  MethodConfig config_{};
  std::size_t max_points_ = 0;
  std::size_t band_capacity_ = 0;  ///< min(max_points_, segmentation.max_band_points)
  bool configured_ = false;
  Csf csf_;
  std::unique_ptr<Dbscan> dbscan_;
  std::unique_ptr<BandCylinderFitter> band_fitter_;
  std::unique_ptr<CircleFitter> fitter_;
  // Per point of capacity. work_ holds the payload in G, then (compacted in place) the
  // height-normalised non-ground points; source_ maps those back to input indices.
  FixedVector<Point3f> work_;
  FixedVector<std::uint32_t> source_;
  std::vector<Point3f> band_;            ///< one band's points (band capacity)
  FixedVector<std::int32_t> labels_;     ///< DBSCAN labels of a band, then axis labels
  std::vector<std::uint32_t> offsets_;   ///< cluster sizes -> ends (counting sort; band capacity)
  FixedVector<Point3f> cluster_points_;  ///< a band's points sorted by cluster, then the output
  FixedVector<std::uint32_t> cluster_indices_;
  FixedVector<std::uint32_t> normalised_of_;  ///< per output point: its index in work_
  FixedVector<Point2f> slice_;                ///< the breast-height slice of one cluster (lane 0)
  std::size_t cluster_point_count_ = 0;
  FixedVector<CylinderCandidate> candidates_;
  FixedVector<std::uint8_t> support_;          ///< per candidate: bit b set when band b agrees
  FixedVector<std::uint32_t> kept_candidate_;  ///< per kept axis: its index in candidates_
  FixedVector<BandCylinder> kept_;
  FixedVector<float> kept_fitness_;
  FixedVector<SegmentedCluster> clusters_;
  // Parallel tasks: one fitter pair per lane beyond the first (lane 0 uses fitter_ and
  // band_fitter_); the band's clusters to fit and their results; the assignment's chunks.
  struct FitTask {
    std::uint32_t begin = 0;  ///< in cluster_points_
    std::uint32_t count = 0;
    std::uint32_t cluster = 0;  ///< index of the cluster in its band
    CylinderFit fit{};
    std::uint64_t truncated_slices = 0;
  };
  struct AssignTask {  ///< a chunk of points (step 7; step 1 reuses the chunks)
    std::size_t begin = 0, end = 0;
    AssignmentStats stats{};
  };
  /// One kept axis's axis point (process() step 8); its two counters for the stats.
  struct AxisTask {
    bool from_breast_band = false;
    bool refined = false;
  };
  struct AxisContext {
    PayloadSegmenter* self;
    const TerrainGrid* terrain;
    Eigen::Matrix3f r_gs, r_sg;  ///< sensor -> G and back
    double dbh_m;
  };
  /// Step 1 on the chunks of assign_tasks_: the payload into G.
  struct RotateContext {
    PayloadSegmenter* self;
    std::span<const Point3f> points;
    Eigen::Matrix3f r_gs;
  };
  static void rotate_task(void* context, std::size_t task, std::size_t lane);
  static void fit_task(void* self, std::size_t task, std::size_t lane);
  static void axis_task(void* context, std::size_t axis, std::size_t lane);
  static void assign_task(void* self, std::size_t task, std::size_t lane);
  std::vector<std::unique_ptr<BandCylinderFitter>> lane_band_fitters_;
  std::vector<std::unique_ptr<CircleFitter>> lane_fitters_;
  FixedVector<FitTask> fit_tasks_;
  FixedVector<AxisTask> axis_tasks_;
  std::vector<FixedVector<Point2f>> lane_slices_;  ///< slice_ of each lane beyond the first
  FixedVector<AssignTask> assign_tasks_;
  AxisIndex axis_index_;  ///< the kept axes by grid cell, for the assignment
  std::span<const Point3f> assign_points_;
  std::span<std::int32_t> assign_labels_;
  std::size_t lanes_ = 1;
  const TerrainGrid* terrain_ = nullptr;
  TerrainGrid empty_terrain_;
};

}  // namespace sylva
