// Single-tree stem reconstruction (Freißmuth et al. 2024, Sec. III-E): circles in horizontal
// slices of a tree's clusters, robustly initialised by NMS over the first three slices (the
// candidate the others agree with), then constrained slice by slice by a window around the
// previous circle moved along the stem's axis, each slice taken perpendicular to that axis
// (reconstruction.max_lean_deg; 0 = the paper's vertical windows); per slice the clusters are
// aligned on their circle centres (Hyyppä et al. 2020), merged, and fitted by Bullock's least
// squares after iterative trimming. The circles become a FrustumStem, from which the traits are
// read (position, DBH, stem curve, stem height, lean, volume, canopy hull, tree height, quality).
//
// Everything is sized at construction (StemCapacity); reconstruct() allocates nothing except the
// message string of an Error. Deterministic for a deterministic CircleFitter (the caller reseeds
// it per tree).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>

#include "core/algo/circle_fit.hpp"
#include "core/base/fixed_vector.hpp"
#include "core/base/result.hpp"
#include "core/base/types.hpp"
#include "core/config.hpp"
#include "core/stem/canopy_hull.hpp"
#include "core/stem/frustum_stem.hpp"

namespace sylva {

/// Buffer sizes of a StemReconstructor, fixed at construction.
struct StemCapacity {
  std::size_t max_clusters = 64;            ///< clusters per tree
  std::size_t max_slice_points = 200'000;   ///< points of one slice, all clusters together
  std::size_t max_slices = 128;             ///< slices per tree (128 m at 1 m spacing)
  std::size_t max_canopy_points = 200'000;  ///< canopy points per tree (the rest are counted)
};

/// One row of the stem curve: height above the stem base, centre and diameter.
struct StemCurveRow {
  double h_m = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
  double diameter_m = 0.0;
};

/// Why a reconstruction failed (StemReconstructor::attempt); kNone = it succeeded.
enum class StemFailure : std::uint8_t {
  kNone,
  kNoClusters,
  kTooManyClusters,
  kNoFinitePoints,
  kNoTerrain,
  kNoCircle,
  kInternal,
  kCanopy,
};

/// The traits of one reconstructed tree.
struct TreeTraits {
  double x_m = 0.0;  ///< stem centre where it meets the terrain
  double y_m = 0.0;
  double terrain_z_m = 0.0;
  bool has_dbh = false;  ///< false when the stack does not reach dbh_height_m
  double dbh_m = 0.0;
  double stem_height_m = 0.0;  ///< top circle above the base
  double lean_deg = 0.0;
  double stem_volume_m3 = 0.0;
  double tree_height_m = 0.0;  ///< highest point of the tree above the base
  CanopyMetrics canopy{};
  std::uint32_t canopy_points_dropped = 0;  ///< canopy points beyond max_canopy_points
  std::uint32_t clusters = 0;
  std::uint32_t slices_attempted = 0;  ///< distinct slices tried (0 up to the highest tried)
  std::uint32_t slices_fitted = 0;
  std::uint32_t slices_from_previous = 0;  ///< fitted slices whose fitter failed (see .cpp)
  double fitted_fraction = 0.0;            ///< slices_fitted / slices_attempted: the quality flag
  double residual_rms_m = 0.0;             ///< RMS of |d - r| of the final inliers over all slices
  std::uint32_t initial_slice = 0;         ///< index of the slice that won the NMS initialisation
  /// The grid was unknown under the tree; the nearest known node (within 3 m) stood in.
  bool terrain_from_nearest = false;
  /// The DBH comes from a slice fitted exactly at dbh_height_m (else interpolated in the stack).
  bool dbh_from_own_slice = false;
  /// Slice fits where the least-squares refinement left the robust circle and was undone.
  std::uint32_t refinements_rejected = 0;
  /// Circles dropped for lying off the stem's axis line (core/stem/stem_reconstruction.cpp).
  std::uint32_t circles_off_axis = 0;
};

/// The stem axis's slope: metres of XY per metre of height.
struct StemAxisSlope {
  double tx = 0.0;
  double ty = 0.0;
};
/// A slice's own plane. Each point moves along the stem axis (slope t) to the slice's centre
/// height and is squeezed by cos(lean) along the lean direction about the origin (a point of
/// the axis at z_m): a leaning stem's horizontal section, an ellipse smeared by the slice's
/// thickness, becomes the circle perpendicular to its axis. The identity for slope 0.
struct StemSliceFrame {
  double z_m = 0.0;
  double ox_m = 0.0;
  double oy_m = 0.0;
  StemAxisSlope slope{};
  double ux = 1.0;  ///< unit lean direction
  double uy = 0.0;
  double squeeze = 1.0;  ///< cos(lean)
};

class StemReconstructor {
 public:
  /// `segmentation` gives the admissible radius range [min_radius_m, max_radius_m].
  StemReconstructor(const ReconstructionConfig& config, const SegmentationConfig& segmentation,
                    const StemCapacity& capacity = {});

  /// Reconstructs the stem of one tree from its clusters (map frame, gravity-aligned z) over
  /// `terrain`, with `fitter` for the per-cluster circles. kNotFound when no slice yields a circle;
  /// kInvalidArgument for no clusters or too many; kNotFound when the terrain is unknown at the
  /// tree. On success stem(), curve() and traits() hold the result until the next call.
  Status reconstruct(std::span<const std::span<const Point3f>> clusters, const TerrainRef& terrain,
                     CircleFitter& fitter);
  /// The same with a prior on where the stem is: the segmentation's axis point and radius (a
  /// Tree Manager tree's mean). The initial slices then look for the stem only near it, so a
  /// cluster's other points (Voronoi assignment reaches metres from the axis: logs, saplings,
  /// neighbours' branches) cannot capture the initialisation.
  Status reconstruct(std::span<const std::span<const Point3f>> clusters, const TerrainRef& terrain,
                     CircleFitter& fitter, const Circle& prior);
  /// reconstruct() without building an error message: the live mission's path, where a tree that
  /// cannot be reconstructed is an expected outcome and must not allocate.
  StemFailure attempt(std::span<const std::span<const Point3f>> clusters, const TerrainRef& terrain,
                      CircleFitter& fitter);
  StemFailure attempt(std::span<const std::span<const Point3f>> clusters, const TerrainRef& terrain,
                      CircleFitter& fitter, const Circle& prior);

  [[nodiscard]] const FrustumStem& stem() const { return stem_; }
  [[nodiscard]] std::span<const StemCurveRow> curve() const { return curve_.span(); }
  [[nodiscard]] const TreeTraits& traits() const { return traits_; }

 private:
  Status to_status(StemFailure failure, std::size_t clusters);
  std::optional<Error> canopy_error_;  ///< of the last attempt that failed with kCanopy
  /// One slice's per-cluster points, in slice_points_ between [begin, end).
  struct ClusterSlice {
    std::uint32_t begin = 0;
    std::uint32_t end = 0;
    bool found = false;
    Circle circle{};
  };
  struct SliceFit {
    bool found = false;
    Circle circle{};
    double score = 0.0;  ///< share of the slice's points within 0.1 r of the circle
    double sum_sq_residual_m2 = 0.0;
    std::uint32_t inliers = 0;
    bool from_previous = false;  ///< trimmed from the previous circle: the fitter found none
    double z_m = 0.0;            ///< the slice's centre height
  };

  void collect_slice(std::span<const std::span<const Point3f>> clusters,
                     const StemSliceFrame& frame, const CircleWindow& window);
  /// Fits the collected slice; the circle is returned in the map frame.
  SliceFit fit_slice(const StemSliceFrame& frame, const CircleWindow& window, CircleFitter& fitter);
  /// The axis slope from up to kAxisCircles fitted slices nearest to `k` on one side (below it
  /// when `below`), clamped to reconstruction.max_lean_deg; nullopt if fewer than two.
  std::optional<StemAxisSlope> slope_near(std::size_t k, bool below) const;
  /// Collects and fits slice k (centre height z_m) in the window that follows the axis from the
  /// fitted slice `last` (below k when going up, above it when going down).
  SliceFit track_slice(std::span<const std::span<const Point3f>> clusters, std::size_t k,
                       std::size_t last, double z_m,
                       const std::optional<StemAxisSlope>& first_slope, CircleFitter& fitter);
  /// Whether two slice circles can be the same stem (see .cpp).
  bool same_stem(const SliceFit& a, const SliceFit& b) const;
  /// The slope over the initial candidates that agree with the anchor (same stem); nullopt if
  /// fewer than two.
  std::optional<StemAxisSlope> initial_slope(std::size_t anchor, std::size_t highest_tried) const;
  /// Whether `points` span reconstruction.min_silhouette_fraction of `circle`'s diameter.
  bool wide_enough(std::span<const Point2f> points, const Circle& circle);
  SliceFit trimmed_bullock(const Circle& initial);
  /// Fits a slice centred at z_m inside the window of the stack's circle there and puts it into
  /// circles_ (replacing a regular slice that overlaps it). False when no circle fits.
  /// Drops the circles off the line most circles agree on; returns how many.
  std::uint32_t drop_circles_off_axis();
  bool fit_breast_height_slice(std::span<const std::span<const Point3f>> clusters, double z_m,
                               CircleFitter& fitter);

  ReconstructionConfig config_;
  double min_radius_m_;
  double max_lean_tan_;  ///< tan(reconstruction.max_lean_deg)
  double max_radius_m_;
  StemCapacity capacity_;

  FixedVector<Point2f> slice_points_;
  FixedVector<Point2f> inliers_;
  FixedVector<float> projections_;  ///< silhouette test scratch
  FixedVector<ClusterSlice> cluster_slices_;
  FixedVector<SliceFit> fits_;       // per slice index
  FixedVector<StemCircle> circles_;  // accepted, in slice order
  FrustumStem stem_;
  FixedVector<StemCurveRow> curve_;
  CanopyHull canopy_;
  TreeTraits traits_{};
  std::uint32_t slice_points_dropped_ = 0;
  std::uint32_t refinements_rejected_ = 0;
  double breast_height_radius_m_ = 0.0;  ///< of the breast-height slice, when it fitted
  Circle prior_{};
  bool has_prior_ = false;
};

}  // namespace sylva
